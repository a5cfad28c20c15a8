"""`pathfollow study robustness`: the four runs, their files, the figure and the report, and the
finding the study exists for - the computed-torque law's steady error with an unknown payload,
removed by the adaptive law - on the JAX plant (the MuJoCo plant is tested in test_mujoco_plant.py)."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.studies import ROBUSTNESS_CASES, robustness_study

runner = CliRunner()


@pytest.mark.slow
@pytest.mark.long  # four sampled runs with noise and limits, two compilations
def test_robustness_study_writes_its_files_and_shows_the_adaptive_law_removing_the_error(tmp_path):
    paths = robustness_study(tmp_path, engine="jax", t_end=12.0)
    names = {p.name for p in paths}
    for case in ROBUSTNESS_CASES:
        assert {f"{case.name}.csv", f"{case.name}.summary.json"} <= names
        assert (f"{case.name}.parameters.csv" in names) == (case.law == "adaptive")
    assert {"robustness.png", "robustness.svg", "robustness.md"} <= names
    final = {}
    for case in ROBUSTNESS_CASES:
        summary = json.loads((tmp_path / f"{case.name}.summary.json").read_text())
        assert summary["status"] == "done" and summary["law"] == case.law
        final[case.name] = np.linalg.norm([summary["final"][k] for k in ("e_s", "e_2", "e_3")])
    assert final["computed-1ms"] > 0.5  # ~0.2 m3 g / (K_d K_p) = 0.78 m
    assert final["adaptive-1ms"] < 1e-3 * final["computed-1ms"]
    assert final["adaptive-10ms"] < 0.1 * final["computed-10ms"]
    report = (tmp_path / "robustness.md").read_text()
    assert "| adaptive-1ms | completed |" in report
    assert not list(tmp_path.glob(".pathfollow-*"))  # the staging folder is gone


@pytest.mark.parametrize(("args", "words"), [
    (["study", "nothing", "--out", "x"], "no such study"),
    (["study", "robustness", "--out", "x", "--engine", "bullet"], "--engine bullet"),
    (["study", "robustness", "--out", "x", "--t-end", "-1"], "--t-end"),
])
def test_study_bad_input_is_one_line(tmp_path, args, words):
    args = [a if a != "x" else str(tmp_path / "out") for a in args]
    r = runner.invoke(app, args)
    assert r.exit_code == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("error:") and words in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
