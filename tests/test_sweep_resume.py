"""Interrupted sweeps and runs: a real sweep stopped by SIGTERM after some chunks resumes to the
uninterrupted sweep's files row for row; SIGINT exits 130; a resumed sweep must be the same
sweep; nothing half-written or staged survives an interruption, of a sweep or of a run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.cli._interrupt import Interrupted, check, interruptible
from pathfollow.io import staged
from pathfollow.sweep import MANIFEST, PARTS, Parts, fingerprint, parse_grid, prepare, run_sweep

pytestmark = pytest.mark.slow  # whole sweeps, in subprocesses

runner = CliRunner()
GRID = "controller.kp=0.02:0.1:12"


def sweep(grid: str = GRID, chunk_size: int = 2, sets=("simulation.output_dt=1",)) -> list[str]:
    """The arguments of the sweep these tests interrupt: 12 cases in 6 chunks."""
    return ["sweep", "paper-linear", "--grid", grid, "--chunk-size", str(chunk_size),
            *(w for s in sets for w in ("--set", s)), "--save-trajectories"]


SWEEP = sweep()


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """The subprocesses share one compilation cache (the test session's, where it has one)."""
    cache = os.environ.get("JAX_COMPILATION_CACHE_DIR") or str(tmp_path_factory.mktemp("jax-cache"))
    return {**os.environ, "PATHFOLLOW_CACHE_DIR": cache}


def cli(args, env, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pathfollow.cli", *args], capture_output=True, text=True, env=env,
                          timeout=300, **kw)


def start(args, env) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pathfollow.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def wait_for(condition, proc: subprocess.Popen, what: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, f"the command ended (exit {proc.returncode}) before {what}: {proc.stderr.read()}"
        assert time.monotonic() < deadline, f"no {what} after {timeout:.0f} s"
        time.sleep(0.02)


def catches(pid: int, signum: int) -> bool:
    """Whether the process has a handler for the signal (Linux: SigCgt in /proc/PID/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signum - 1) & 1)
    return False


def last_line(text: str) -> str:
    return text.replace("\r", "\n").strip().splitlines()[-1]


def staging_dirs(root: Path) -> list[Path]:
    """Staging folders and temporary files (of io.staged, of parts/ and its chunks)."""
    return [p for p in root.rglob("*") if p.name.startswith((".pathfollow-", ".parts-", ".part-"))]


def test_a_sweep_stopped_by_sigterm_resumes_to_the_uninterrupted_sweep(tmp_path, env):
    ref, out = tmp_path / "ref", tmp_path / "runs" / "sw"
    done = cli([*SWEEP, "--out", str(ref)], env)
    assert done.returncode == 0, done.stderr
    proc = start([*SWEEP, "--out", str(out)], env)
    wait_for(lambda: any((out / PARTS).glob("chunk-*.npz")), proc, "a finished chunk")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    line = last_line(err)
    assert line.startswith("interrupted: ") and " of 12 cases done; resume with: pathfollow sweep paper-linear " in line
    assert line.endswith(f"--out {out} --resume"), line
    assert staging_dirs(tmp_path) == [] and (out / PARTS / MANIFEST).exists() and not (out / "metrics.parquet").exists()
    left = 12 - Parts(out).cases_done()

    again = runner.invoke(app, [*SWEEP, "--out", str(out)])  # not without --resume
    assert again.exit_code == 2 and again.stderr.count("\n") == 1 and "add --resume" in again.stderr, again.stderr

    resumed = cli(line.split("resume with: ")[1].split()[1:], env)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{12 - left} of 12 cases done, {left} left" in resumed.stderr
    assert not (out / PARTS).exists() and staging_dirs(tmp_path) == []
    for name in ("metrics.parquet", "trajectories.parquet"):
        a, b = pq.read_table(ref / name), pq.read_table(out / name)
        assert a.column_names == b.column_names and a.num_rows == b.num_rows, name
        assert a.equals(b), f"{name} differs from the uninterrupted sweep's"
    assert (out / "report.html").exists() and (out / "sweep.json").exists()

    finished = runner.invoke(app, [*SWEEP, "--out", str(out), "--resume"])  # a finished sweep: nothing to do
    assert finished.exit_code == 0 and "nothing to resume" in finished.stdout, finished.output


def test_ctrl_c_stops_a_sweep_with_130_and_leaves_its_chunks(tmp_path, env):
    out = tmp_path / "sw"
    proc = start([*SWEEP, "--out", str(out)], env)
    wait_for(lambda: (out / PARTS / MANIFEST).exists(), proc, "the sweep's manifest")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert last_line(err).startswith("interrupted: ") and "--resume" in last_line(err)
    assert "Traceback" not in err and staging_dirs(tmp_path) == [] and (out / PARTS / MANIFEST).exists()


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads the signal handlers from /proc")
def test_a_run_stopped_by_sigterm_leaves_nothing(tmp_path, env):
    parent = tmp_path / "parent"
    parent.mkdir()
    proc = start(["run", "paper-linear", "--out", str(parent / "run"), "--set", "simulation.t_end=3000",
                  "--set", "simulation.output_dt=10"], env)
    wait_for(lambda: catches(proc.pid, signal.SIGTERM), proc, "a SIGTERM handler")
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert last_line(err) == "interrupted: nothing written" and list(parent.iterdir()) == []


def unfinished(out: Path) -> Parts:
    """The parts folder (its manifest only) of SWEEP, as an interrupted sweep leaves it."""
    parts = Parts(out)
    parts.start(fingerprint(prepare("paper-linear", [parse_grid(GRID)], ["simulation.output_dt=1"], chunk_size=2),
                            keep_trajectories=True))
    return parts


@pytest.mark.parametrize("args, words", [
    (sweep(grid="controller.kp=0.02:0.1:13"), "the cases (--grid, --samples, --seed: 12 cases there, 13 here)"),
    (sweep(sets=("simulation.output_dt=1", "simulation.t_end=200")), "the base scenario"),
    (sweep(chunk_size=3), "--chunk-size (2 there, 3 here)"),
])
def test_resuming_another_sweep_is_bad_input(tmp_path, args, words):
    out = tmp_path / "sw"
    unfinished(out)
    res = runner.invoke(app, [*args, "--out", str(out), "--resume"])
    assert res.exit_code == 2 and res.stderr.count("\n") == 1, res.stderr
    assert res.stderr.startswith(f"error: --resume: {out} holds another unfinished sweep") and words in res.stderr
    assert (out / PARTS / MANIFEST).exists()


def test_a_parts_folder_that_is_not_a_sweeps_is_left_alone(tmp_path):
    out = tmp_path / "sw"
    (out / PARTS).mkdir(parents=True)
    (out / PARTS / "mine.txt").write_text("x")
    res = runner.invoke(app, [*SWEEP, "--out", str(out), "--resume"])
    assert res.exit_code == 2 and "no readable manifest.json" in res.stderr and (out / PARTS / "mine.txt").exists()


def test_parts_are_whole_or_absent(tmp_path):
    parts = unfinished(tmp_path / "sw")
    m, kept = {"final_e_s": np.arange(2.0), "outcome": np.array([0, 3])}, {"e": np.ones((2, 5, 3))}
    parts.write(4, m, kept, np.linspace(0, 1, 5))
    got, got_kept, ts = parts.read(4)
    assert parts.done() == [4] and parts.cases_done() == 2 and ts.shape == (5,)
    assert all(np.array_equal(got[k], m[k]) and got[k].dtype == m[k].dtype for k in m)
    assert np.array_equal(got_kept["e"], kept["e"])

    def interrupted(f):
        f.write(b"half a chunk")
        raise Interrupted(signal.SIGTERM)

    from pathfollow.sweep._store import _replace

    with pytest.raises(Interrupted):
        _replace(parts.path / "chunk-000005.npz", interrupted)
    assert parts.done() == [4] and sorted(p.name for p in parts.path.iterdir()) == ["chunk-000004.npz", MANIFEST]
    parts.remove()
    assert not parts.path.exists() and (tmp_path / "sw").exists()


def test_an_interrupted_staging_leaves_nothing(tmp_path):
    out = tmp_path / "a" / "b"
    with pytest.raises(Interrupted), staged(out) as stage:
        (stage / "summary.json").write_text("{}")
        raise Interrupted(signal.SIGINT)
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "kept").mkdir()
    with pytest.raises(Interrupted), staged(tmp_path / "kept") as stage:
        raise Interrupted(signal.SIGTERM)
    assert list(tmp_path.iterdir()) == [tmp_path / "kept"] and list((tmp_path / "kept").iterdir()) == []


@pytest.mark.long  # starts a local dask.distributed cluster
def test_a_sweep_interrupted_here_resumes_on_a_dask_cluster(tmp_path):
    from dask.distributed import LocalCluster

    sw = prepare("paper-linear", [parse_grid("controller.kp=0.02:0.1:6")],
                 ["simulation.t_end=30", "simulation.output_dt=0.5"], chunk_size=2)
    whole = run_sweep(sw)
    parts = Parts(tmp_path / "sw")
    parts.start(fingerprint(sw, keep_trajectories=False))

    def stop(done, *_):
        raise Interrupted(signal.SIGTERM)

    with pytest.raises(Interrupted):
        run_sweep(sw, parts=parts, on_chunk=stop)
    assert parts.done() == [0]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        resumed = run_sweep(sw, parts=parts, scheduler=cluster.scheduler_address)
    assert parts.done() == [0, 1, 2]
    for k, v in whole.items():
        if v.dtype == object:
            assert list(v) == list(resumed[k]), k
        else:
            np.testing.assert_array_equal(v, resumed[k], err_msg=k)


def test_a_signal_that_would_be_swallowed_is_raised_at_the_next_check(monkeypatch):
    reached, ignored = [], []
    monkeypatch.setattr(sys, "unraisablehook", ignored.append)

    class Late:
        def __del__(self):  # Python ignores what a __del__ raises: the handler must not raise here
            signal.raise_signal(signal.SIGTERM)
            sum(range(100))

    with pytest.raises(Interrupted) as err, interruptible():
        Late()
        reached.append("after")
        check()
    assert reached == ["after"] and err.value.exit_code == 143 and ignored == []
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
