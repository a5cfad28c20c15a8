"""Issue 25, class 2: every size a user controls is bounded before the work starts, and the one
`error:` line says the limit (pathfollow/_limits.py). Each input runs in a subprocess limited in
time and memory: one that reads or allocates without bound fails here instead of hanging."""

import os

import pytest
from hostile import cli_bounded, one_line

from pathfollow import _limits

INERTIAL = ('<inertial><origin xyz="0 0 0.05"/><mass value="1"/>'
            '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>')


def chain_urdf(n: int) -> str:
    """A URDF chain of n revolute joints (l0 the base, l<n> the tip)."""
    links = "".join(f'<link name="l{i}">{INERTIAL if i else ""}</link>' for i in range(n + 1))
    joints = "".join(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
                     f'<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="5" velocity="2"/>'
                     "</joint>" for i in range(1, n + 1))
    return f'<robot name="chain">{links}{joints}</robot>'


def dh_toml(n: int) -> str:
    return '[robot]\nmodel = "dh"\n' + '[[robot.joints]]\na = 0.1\n' * n


def cases(tmp):
    """name -> (arguments before --out, words of the error line)."""
    big = tmp / "big.csv"
    with open(big, "wb") as f:  # sparse: no disk used
        f.write(b"x,y,z\n")
        f.truncate(_limits.MAX_FILE_BYTES + 1)
    (tmp / "chain.urdf").write_text(chain_urdf(_limits.MAX_JOINTS + 8))
    (tmp / "dh.toml").write_text(dh_toml(_limits.MAX_JOINTS + 1))
    points = ",".join(f"[{i}.0, 0.0, 0.0]" for i in range(_limits.MAX_PATH_POINTS + 1))
    (tmp / "many.toml").write_text(f'[path]\ntype = "waypoints"\npoints = [{points}]\n')
    urdf = ["--set", 'robot.model="urdf"', "--set", f'robot.file="{tmp / "chain.urdf"}"',
            "--set", f'robot.end_effector="l{_limits.MAX_JOINTS + 8}"']
    grid = ["--grid", "controller.kp=0.02,0.05"]
    return {
        "points file /dev/zero": (["run", "paper-linear", "--set", 'path.type="points"', "--set", 'path.file="/dev/zero"'],
                                  ["[path] file", "/dev/zero", "not a regular file"]),
        "points file a folder": (["run", "paper-linear", "--set", 'path.type="points"', "--set", f'path.file="{tmp}"'],
                                 ["[path] file", "directory"]),
        "points file too large": (["run", "paper-linear", "--set", 'path.type="points"', "--set", f'path.file="{big}"'],
                                  ["[path] file", "MAX_FILE_BYTES"]),
        "scenario /dev/zero": (["run", "/dev/zero"], ["/dev/zero", "not a regular file"]),
        "scenario too large": (["run", str(big)], ["big.csv", "MAX_FILE_BYTES"]),
        "tiny control period": (["run", "paper-linear", "--set", "control.period=1e-9"], ["[control] period", "MAX_PERIODS"]),
        "periods x substeps": (["run", "paper-linear", "--set", "control.period=1e-4", "--set", "control.substeps=10000"],
                               ["[control] substeps", "MAX_RK4_STEPS"]),
        "too many waypoints": (["run", str(tmp / "many.toml")], ["[path] points", "MAX_PATH_POINTS"]),
        "URDF chain of 40 joints": (["run", "paper-linear", *urdf], ["[robot]", "chain.urdf", "MAX_JOINTS"]),
        "DH table of 33 rows": (["run", str(tmp / "dh.toml")], ["[robot] joints", "MAX_JOINTS"]),
        "sweep --samples 1e9": (["sweep", "paper-linear", *grid, "--samples", "1000000000"], ["--samples", "MAX_CASES"]),
        "sweep --chunk-size 1e8": (["sweep", "paper-linear", *grid, "--chunk-size", "100000000"],
                                   ["--chunk-size", "MAX_CHUNK_SIZE"]),
        "sweep chunk x rows": (["sweep", "paper-linear", *grid, "--chunk-size", "65536"], ["--chunk-size", "MAX_CHUNK_ROWS"]),
        "sweep range of 1e8 points": (["sweep", "paper-linear", "--grid", "controller.kp=0.01:0.1:100000000"],
                                      ["--grid", "MAX_CASES"]),
        "sweep product of 25e6": (["sweep", "paper-linear", "--grid", "controller.kp=0.01:0.1:5000",
                                   "--grid", "controller.kd=10:50:5000"], ["--grid", "MAX_CASES"]),
        "tune --iterations 1e6": (["tune", "paper-linear", "--param", "controller.kp", "--iterations", "1000000"],
                                  ["--iterations", "MAX_ITERATIONS"]),
    }



@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("limits")
    table = cases(tmp)
    runs = cli_bounded([[*args, "--out", str(tmp / "out" / str(i))] for i, (args, _) in enumerate(table.values())],
                       timeout=300)
    return tmp, {name: (i, words, res) for i, ((name, (_, words)), res) in enumerate(zip(table.items(), runs))}


CASE_NAMES = [
    "points file /dev/zero", "points file a folder", "points file too large", "scenario /dev/zero", "scenario too large",
    "tiny control period", "periods x substeps", "too many waypoints", "URDF chain of 40 joints", "DH table of 33 rows",
    "sweep --samples 1e9", "sweep --chunk-size 1e8", "sweep chunk x rows", "sweep range of 1e8 points",
    "sweep product of 25e6", "tune --iterations 1e6",
]


@pytest.mark.parametrize("name", CASE_NAMES)
def test_a_size_past_its_limit_is_one_line_before_any_work(results, name):
    tmp, table = results
    i, words, res = table[name]
    one_line(res, *words)
    assert not (tmp / "out").exists(), os.listdir(tmp / "out")  # nothing written, no folder made


def test_the_case_names_are_the_cases(tmp_path):
    assert list(cases(tmp_path)) == CASE_NAMES


def test_the_limits_are_named_constants():
    """One place each: the module's constants, positive numbers."""
    names = [n for n in dir(_limits) if n.startswith("MAX_") or n.endswith("_TIMEOUT_S")]
    assert {"MAX_FILE_BYTES", "MAX_PERIODS", "MAX_CASES", "MAX_CHUNK_SIZE", "MAX_JOINTS"} <= set(names)
    assert all(getattr(_limits, n) > 0 for n in names)
