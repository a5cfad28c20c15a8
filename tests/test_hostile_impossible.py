"""Issue 25, class 4: impossible values are refused with the reason, not accepted silently - URDF
velocity limits negative or NaN, lower above upper limits, a DH inertia that violates the
triangle inequality (URDF refuses it already), a locked joint outside its limits, sweep --tol <= 0
or NaN, a negative or NaN tune --penalty, a chunk file whose index is outside its sweep."""

import numpy as np
import pytest
from hostile import one_line
from test_hostile_bad_input import SWEEP, arm_urdf, chunk, listing, started, urdf_args
from typer.testing import CliRunner

from pathfollow.cli import app

runner = CliRunner()
TRIANGLE = "[[1.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]"  # 1 > 0.1 + 0.1: no rigid body


def dh(inertia: str) -> str:
    usual = "[[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]"
    rows = "".join(f"[[robot.joints]]\na = 0.3\nalpha = 1.5707963\ninertia = {inertia if i == 1 else usual}\n" for i in range(3))
    return '[robot]\nmodel = "dh"\n' + rows


def cases(tmp):
    files = {"negative.urdf": arm_urdf(velocity="-2"), "nan.urdf": arm_urdf(velocity="nan"),
             "text.urdf": arm_urdf(velocity="fast"), "reversed.urdf": arm_urdf(lower="1", upper="-1"),
             "finger.urdf": arm_urdf()}
    for name, text in files.items():
        (tmp / name).write_text(text)
    (tmp / "triangle.toml").write_text(dh(TRIANGLE))
    grid = ["sweep", "paper-linear", "--grid", "controller.kp=0.02,0.05"]
    tune = ["tune", "paper-linear", "--param", "controller.kp"]
    return {
        "URDF velocity limit negative": (["run", "paper-linear", *urdf_args(tmp / "negative.urdf")],
                                         ["[robot] file", "joint 'j1'", "velocity limit '-2'", ">= 0"]),
        "URDF velocity limit NaN": (["run", "paper-linear", *urdf_args(tmp / "nan.urdf")], ["velocity limit 'nan'"]),
        "URDF velocity limit not a number": (["run", "paper-linear", *urdf_args(tmp / "text.urdf")],
                                             ["velocity limit 'fast'"]),
        "URDF lower above upper": (["run", "paper-linear", *urdf_args(tmp / "reversed.urdf")],
                                   ["reversed.urdf", "j1", "lower limit"]),
        "DH inertia against the triangle inequality": (["run", str(tmp / "triangle.toml")],
                                                       ["[robot] joints", "row 1", "triangle inequality"]),
        "locked joint outside its limits": (["run", "paper-linear", *urdf_args(tmp / "finger.urdf", "--set",
                                                                            "robot.locked={finger=0.5}")],
                                            ["[robot] locked", "finger", "outside its limits [0.0, 0.04]"]),
        "sweep --tol 0": ([*grid, "--tol", "0"], ["--tol 0", "> 0"]),
        "sweep --tol -1": ([*grid, "--tol", "-1"], ["--tol -1"]),
        "sweep --tol nan": ([*grid, "--tol", "nan"], ["--tol nan"]),
        "tune --penalty -1": ([*tune, "--penalty", "-1"], ["--penalty -1", ">= 0"]),
        "tune --penalty nan": ([*tune, "--penalty", "nan"], ["--penalty nan"]),
    }


NAMES = ["URDF velocity limit negative", "URDF velocity limit NaN", "URDF velocity limit not a number",
         "URDF lower above upper", "DH inertia against the triangle inequality", "locked joint outside its limits",
         "sweep --tol 0", "sweep --tol -1", "sweep --tol nan", "tune --penalty -1", "tune --penalty nan"]


def test_the_case_names_are_the_cases(tmp_path):
    assert list(cases(tmp_path)) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_an_impossible_value_is_refused_with_the_reason(tmp_path, name):
    args, words = cases(tmp_path)[name]
    out = tmp_path / "out"
    one_line(runner.invoke(app, [*args, "--out", str(out)]), *words)
    assert not out.exists()


def test_the_dh_table_with_a_possible_inertia_builds(tmp_path):
    from pathfollow.scenario import build_loop, load_scenario

    (tmp_path / "ok.toml").write_text(dh("[[0.2, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]]"))  # 0.2 = 0.1 + 0.1: a thin disc
    _, loop = build_loop(*load_scenario(str(tmp_path / "ok.toml")))
    assert loop.n == 3


def test_a_chunk_outside_the_sweep(tmp_path):
    out = tmp_path / "out"
    parts = started(out)
    parts.write(7, chunk(2), {}, np.arange(3.0))
    before = listing(out)
    one_line(runner.invoke(app, [*SWEEP, "--resume", "--out", str(out)]), "chunk-000007.npz", "outside this sweep",
             "chunks 0 to 1")
    assert listing(out) == before
