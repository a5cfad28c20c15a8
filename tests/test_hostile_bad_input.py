"""Issue 25, class 3: inputs that were internal failures (exit 1) are bad input - exit 2, one
`error:` line naming the file or key, nothing written, no traceback: an arm file with a DTD or
entities, a locked joint at 1e300, an enormous seed, `adapt = []`, one --grid key under two
spellings, a malformed --scheduler (an unreachable one: exit 4, the environment's fault),
corrupted or truncated sweep files under --resume, parts/ removed while a sweep runs, `view` of
a folder whose files are damaged. Two waypoints are a line (they were an internal failure too)."""

import json
import shutil
from importlib import resources

import numpy as np
import pytest
from hostile import one_line
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.geometry import Waypoints
from pathfollow.simulation import EXIT_ENVIRONMENT
from pathfollow.sweep import Parts, fingerprint, parse_grid, prepare

runner = CliRunner()
INERTIAL = ('<inertial><origin xyz="0 0 0.05"/><mass value="1"/>'
            '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>')


def joint(name, parent, child, kind="revolute", axis="0 1 0", limit='<limit lower="-1" upper="1" effort="5" velocity="2"/>'):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="{axis}"/>{limit}</joint>')


def arm_urdf(prolog="", finger_limit='<limit lower="0" upper="0.04" effort="5" velocity="2"/>', finger="prismatic",
             velocity="2", lower="-3", upper="3") -> str:
    """A 3-joint arm (tip l3) with a finger l4 off the chain: one argument away from each bad case."""
    links = '<link name="base"/>' + "".join(f'<link name="l{i}">{INERTIAL}</link>' for i in range(1, 5))
    lim = f'<limit lower="{lower}" upper="{upper}" effort="50" velocity="{velocity}"/>'
    joints = (joint("j1", "base", "l1", axis="0 0 1", limit=lim) + joint("j2", "l1", "l2", limit=lim)
              + joint("j3", "l2", "l3", limit=lim) + joint("finger", "l3", "l4", kind=finger, limit=finger_limit))
    return f'{prolog}<robot name="arm">{links}{joints}</robot>'


def urdf_args(path, *extra):
    return ["--set", 'robot.model="urdf"', "--set", f'robot.file="{path}"', "--set", 'robot.end_effector="l3"', *extra]


def invoke(args, out):
    return runner.invoke(app, [*args, "--out", str(out)])


# -- scenario and arm inputs -------------------------------------------------------------------

DTD = '<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY len "0.1">]>'
EXTERNAL = '<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY secret SYSTEM "file:///etc/hostname">]>'


def scenario_cases(tmp):
    (tmp / "dtd.urdf").write_text(arm_urdf(DTD))
    (tmp / "external.urdf").write_text(arm_urdf(EXTERNAL))
    (tmp / "doctype.urdf").write_text(arm_urdf('<!DOCTYPE robot SYSTEM "robot.dtd">'))
    (tmp / "spin.urdf").write_text(arm_urdf(finger="continuous", finger_limit=""))
    noisy = ["--set", "plant.noise_theta=0.001", "--set", "control.period=0.01"]
    return {
        "a DTD with an entity": (["run", "paper-linear", *urdf_args(tmp / "dtd.urdf")], ["dtd.urdf", "<!DOCTYPE>"]),
        "an external entity": (["run", "paper-linear", *urdf_args(tmp / "external.urdf")],
                               ["external.urdf", "<!DOCTYPE>"]),
        "an external DTD": (["run", "paper-linear", *urdf_args(tmp / "doctype.urdf")], ["doctype.urdf", "DTD"]),
        "a locked joint at 1e300": (["run", "paper-linear", *urdf_args(tmp / "spin.urdf", "--set", "robot.locked={finger=1e300}")],
                                    ["[robot] locked", "finger", "MAX_LOCKED"]),
        "an enormous seed": (["run", "paper-linear", *noisy, "--set", "plant.seed=1000000000000000000000000000"],
                             ["[plant] seed", "4294967295"]),
        "adapt = []": (["run", "paper-linear", "--set", 'controller.law="adaptive"', "--set", "controller.adapt=[]"],
                       ["[controller] adapt"]),
        "kp and kp[0]": (["sweep", "paper-linear", "--grid", "controller.kp=0.02,0.05", "--grid", "controller.kp[0]=0.1"],
                         ["--grid controller.kp[0]", "controller.kp"]),
        "kd[1] and kd": (["sweep", "paper-linear", "--grid", "controller.kd[1]=20,30", "--grid", "controller.kd=40"],
                         ["--grid controller.kd[1]", "every entry"]),
        "mass_scale and mass_scale[2]": (["sweep", "paper-linear", "--grid", "plant.mass_scale=1,1.2",
                                          "--grid", "plant.mass_scale[2]=1.1"], ["--grid plant.mass_scale[2]"]),
        "a malformed --scheduler": (["sweep", "paper-linear", "--grid", "controller.kp=0.02", "--scheduler", "nonsense"],
                                    ["--scheduler nonsense", "tcp://HOST:PORT"]),
        "a --scheduler port that is not a number": (["sweep", "paper-linear", "--grid", "controller.kp=0.02",
                                                      "--scheduler", "tcp://10.0.0.5:port"], ["--scheduler"]),
    }


SCENARIO_CASES = ["a DTD with an entity", "an external entity", "an external DTD", "a locked joint at 1e300",
                  "an enormous seed", "adapt = []", "kp and kp[0]", "kd[1] and kd", "mass_scale and mass_scale[2]",
                  "a malformed --scheduler", "a --scheduler port that is not a number"]


def test_the_case_names_are_the_cases(tmp_path):
    assert list(scenario_cases(tmp_path)) == SCENARIO_CASES


@pytest.mark.parametrize("name", SCENARIO_CASES)
def test_bad_input_that_was_an_internal_failure(tmp_path, name):
    args, words = scenario_cases(tmp_path)[name]
    out = tmp_path / "out"
    one_line(invoke(args, out), *words)
    assert not out.exists()


def test_the_arm_without_its_flaw_reads(tmp_path):
    """The fixtures are one change away from good: the arm reads, the finger locked in its limits."""
    from pathfollow.robots import from_urdf

    (tmp_path / "arm.urdf").write_text(arm_urdf())
    arm = from_urdf(tmp_path / "arm.urdf", "l3", locked={"finger": 0.02})
    assert arm.joint_names == ("j1", "j2", "j3")


def test_two_waypoints_are_a_line():
    line = Waypoints([[1.0, 0.0, 0.0], [1.0, 0.0, 2.0]])
    assert line.length() == pytest.approx(2.0, rel=1e-12)
    np.testing.assert_allclose(line.piece_lengths(), [2.0], rtol=1e-12)


def test_an_unreachable_scheduler_is_the_environments_fault(tmp_path, monkeypatch):
    """exit 4 (EXIT_ENVIRONMENT), one line, nothing left: the connection is tried before parts/ exists."""
    import pathfollow.sweep._run as sweep_run

    monkeypatch.setattr(sweep_run, "SCHEDULER_TIMEOUT_S", 1)
    out = tmp_path / "out"
    res = invoke(["sweep", "paper-linear", "--grid", "controller.kp=0.02", "--scheduler", "tcp://127.0.0.1:1"], out)
    one_line(res, "--scheduler tcp://127.0.0.1:1", "no scheduler answers", "left as it was", code=EXIT_ENVIRONMENT)
    assert not out.exists()


# -- a sweep's files under --resume --------------------------------------------------------------

GRID = "controller.kp=0.02,0.05,0.08"  # 3 cases in chunks of 2: chunks 0 (2 cases) and 1 (1 case)
SWEEP = ["sweep", "paper-linear", "--grid", GRID, "--chunk-size", "2"]


def chunk(n: int) -> dict:
    return {"outcome": np.zeros(n, dtype=np.int64), "final_e_s": np.zeros(n)}


def started(out):
    """`out/parts/` started for SWEEP, as an interrupted run of it leaves it."""
    sweep = prepare("paper-linear", [parse_grid(GRID)], [], None, 0, 2, 1e-3)
    parts = Parts(out)
    parts.start(fingerprint(sweep, False))
    return parts


def manifest_list(out):
    (started(out).path / "manifest.json").write_text("[1, 2, 3]\n")


def manifest_strings(out):
    path = started(out).path / "manifest.json"
    m = json.loads(path.read_text())
    path.write_text(json.dumps(m | {"n_cases": "3"}))


def truncated_chunk(out):
    parts = started(out)
    parts.write(0, chunk(2), {}, np.arange(3.0))
    f = parts.path / "chunk-000000.npz"
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])


def wrong_length(out):
    started(out).write(0, chunk(5), {}, np.arange(3.0))


def not_a_chunk(out):
    (started(out).path / "chunk-000001.npz").write_bytes(b"not a zip file")


def no_metrics(out):
    parts = started(out)
    np.savez(parts.path / "chunk-000000.npz", ts=np.arange(3.0), other=np.zeros(2))


def finished_list(out):
    out.mkdir()
    (out / "sweep.json").write_text("[1, 2]\n")


def finished_truncated(out):
    out.mkdir()
    (out / "sweep.json").write_text('{"fingerprint": {"scen')


RESUME_CASES = {
    "manifest of the wrong type": (manifest_list, ["no readable manifest.json", "not an unfinished sweep's"]),
    "manifest with mistyped counts": (manifest_strings, ["manifest.json", "n_cases"]),
    "truncated chunk file": (truncated_chunk, ["chunk-000000.npz", "not a readable chunk"]),
    "chunk of the wrong length": (wrong_length, ["chunk-000000.npz", "chunk 0 has 2 cases"]),
    "chunk that is no zip": (not_a_chunk, ["chunk-000001.npz", "not a readable chunk"]),
    "chunk without metrics": (no_metrics, ["chunk-000000.npz", "no metrics"]),
    "finished sweep.json not an object": (finished_list, ["sweep.json", "not a finished sweep's"]),
    "finished sweep.json truncated": (finished_truncated, ["sweep.json", "not a finished sweep's"]),
}


def listing(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("name", list(RESUME_CASES))
def test_damaged_sweep_files_under_resume(tmp_path, name):
    make, words = RESUME_CASES[name]
    out = tmp_path / "out"
    make(out)
    before = listing(out)
    one_line(invoke([*SWEEP, "--resume"], out), *words)
    assert listing(out) == before  # left as it was: no metrics.parquet, the damaged files for the user to see


def test_parts_removed_while_the_sweep_runs(tmp_path, monkeypatch):
    import pathfollow.sweep._run as sweep_run

    out = tmp_path / "out"

    def solve(sweep, indices, keep=(), scheduler=None, exported=None):
        for i in indices:
            shutil.rmtree(out / "parts")
            yield i, chunk(2 if i == 0 else 1), {}, np.arange(3.0)

    monkeypatch.setattr(sweep_run, "solve_chunks", solve)
    one_line(invoke(SWEEP, out), f"{out / 'parts'}", "removed while the sweep ran", "run the sweep again",
             after_progress=True)
    assert not (out / "parts").exists() and not (out / "metrics.parquet").exists()


# -- `pathfollow view` of a damaged run's folder ----------------------------------------------

COLUMNS = ["t", "theta1", "theta2", "theta3", "u_path", "q2", "q3", "x", "y", "z", "e_s", "e_2", "e_3"]


def run_folder(out, rows=None, header=None, summary=None):
    """A run's folder as `pathfollow run` writes it (the paper's RTR), with these rows and summary."""
    out.mkdir()
    shutil.copy(str(resources.files("pathfollow.scenario") / "bundled" / "paper-linear.toml"), out / "scenario.toml")
    if rows is None:
        rows = [[0.1 * k, 0.1, 0.2 + 0.01 * k, 0.3, 0.1 * k, 0.1, 0.1, 0.9, 0.1, 0.1 * k, 0.0, 0.1, 0.1] for k in range(5)]
    body = "".join(",".join(map(str, r)) + "\n" for r in rows) if not isinstance(rows, str) else rows
    (out / "trajectory.csv").write_text(",".join(header or COLUMNS) + "\n" + body)
    (out / "summary.json").write_text(summary if summary is not None else '{"scenario": "x", "status": "done", "reason": null}')
    return out


def view_cases():
    good = [[0.1 * k, 0.1, 0.2, 0.3, 0.1 * k, 0.1, 0.1, 0.9, 0.1, 0.1 * k, 0.0, 0.1, 0.1] for k in range(5)]
    nan = [[float("nan")] * len(COLUMNS) for _ in range(3)]
    extreme = [[1e300] * len(COLUMNS) for _ in range(3)]
    return {
        "trajectory.csv truncated mid-row": (dict(rows="0.0,0.1,0.2,0.3,0.0,0.1\n"), ["trajectory.csv"]),
        "trajectory.csv truncated in its header": (dict(header=COLUMNS[:5]), ["trajectory.csv"]),
        "trajectory.csv header only": (dict(rows=""), ["trajectory.csv", "no rows"]),
        "trajectory.csv mistyped": (dict(rows="0.0," + ",".join(["abc"] * (len(COLUMNS) - 1)) + "\n"), ["trajectory.csv"]),
        "trajectory.csv all NaN": (dict(rows=nan), ["trajectory.csv", "finite"]),
        "trajectory.csv extreme": (dict(rows=extreme), ["trajectory.csv", "MAX_VIEW_VALUE"]),
        "summary.json truncated": (dict(rows=good, summary='{"scenario": "x", "sta'), ["summary.json"]),
        "summary.json a list": (dict(rows=good, summary="[1, 2]"), ["summary.json", "not a JSON object"]),
        "summary.json status a number": (dict(rows=good, summary='{"status": 3}'), ["summary.json", "status"]),
        "summary.json reason NaN": (dict(rows=good, summary='{"reason": NaN}'), ["summary.json", "reason"]),
    }


@pytest.mark.parametrize("name", list(view_cases()))
def test_view_of_damaged_run_files(tmp_path, name):
    kwargs, words = view_cases()[name]
    out = run_folder(tmp_path / "run", **kwargs)
    before = listing(out)
    one_line(runner.invoke(app, ["view", str(out), "--no-open"]), *words)
    assert listing(out) == before


def test_view_html_that_is_a_directory(tmp_path):
    out = run_folder(tmp_path / "run")
    (out / "view.html").mkdir()
    one_line(runner.invoke(app, ["view", str(out), "--no-open"]), "view.html", "not a file")
    assert (out / "view.html").is_dir() and not any((out / "view.html").iterdir())


@pytest.mark.slow
def test_view_of_the_undamaged_folder_writes_the_page(tmp_path):
    """The view fixtures are one change away from good (draws the RTR's page: a few seconds)."""
    out = run_folder(tmp_path / "run")
    res = runner.invoke(app, ["view", str(out), "--no-open"])
    assert res.exit_code == 0, res.output
    assert (out / "view.html").is_file()
