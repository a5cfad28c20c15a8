"""The command line contract (docs/design.md): files written, exit codes, one-line errors,
nothing written on bad input, other files in --out left alone."""

import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.io import contract_columns
from pathfollow.scenario import load_scenario

from support import one_error_line

pytestmark = pytest.mark.slow  # whole closed-loop runs (left out by `make test-fast`)

runner = CliRunner()
SHORT = ["--set", "simulation.t_end=20", "--set", "simulation.output_dt=0.5"]


def test_run_writes_the_trajectory_contract(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    res = runner.invoke(app, ["run", "paper-linear", "--out", str(out), *SHORT])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt", "scenario.toml", "summary.json", "trajectory.csv",
                                                      "view.html"]
    assert (out / "keep.txt").read_text() == "mine"
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[: len(contract_columns(3))] == contract_columns(3)
    data = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    np.testing.assert_allclose(data["t"], np.arange(41) * 0.5)
    np.testing.assert_allclose(data["e_s"], data["s"] - data["s_d"], atol=1e-15)
    np.testing.assert_allclose(data["s_d"], 0.1 * data["t"], atol=1e-15)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "done" and summary["reason"] is None and summary["t_final"] == 20
    assert summary["reference"] == {"s_d": "linear", "rate": 0.1}  # as the scenario writes it (issue 21)
    assert summary["final"]["e_2"] == pytest.approx(data["e_2"][-1], rel=1e-15)
    assert summary["solver"]["num_steps"] > 0 and "jax" in summary["versions"]
    resolved, _ = load_scenario(str(out / "scenario.toml"))
    assert resolved.simulation.t_end == 20 and resolved.controller.kd == [50.0] * 3


def test_stopped_run_writes_results_and_exits_3(tmp_path):
    out = tmp_path / "stop"
    res = runner.invoke(app, ["run", "paper-linear", "--out", str(out), "--set", "simulation.tube=0.1",
                              "--set", "initial.dtheta=[2, 0, 0]", "--set", "simulation.output_dt=0.5"])
    assert res.exit_code == 3, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "stopped" and summary["event"] == "tube" and "tube" in summary["reason"]
    assert "stopped at t =" in res.stderr


@pytest.mark.parametrize(
    "args, words",
    [
        (["run", "paper-linear", "--set", "controller.kd=-1"], ["[controller] kd", "paper-linear"]),
        (["run", "paper-linear", "--set", "reference.s_d=__import__('os')"], ["[reference] s_d", "not allowed"]),
        (["run", "paper-linear", "--set", "simulation.t_end=nan"], ["[simulation] t_end", "finite"]),
        (["run", "paper-linear", "--set", "initial.offset=[2.5, 0]"], ["[initial] offset", "tube"]),
        (["run", "nowhere/missing.toml"], ["nowhere/missing.toml", "no such"]),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, words):
    out = tmp_path / "never"
    res = runner.invoke(app, [*args, "--out", str(out)])
    one_error_line(res, *words)
    assert not out.exists()


def test_bad_input_leaves_an_existing_out_untouched(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "trajectory.csv").write_text("old")
    res = runner.invoke(app, ["run", "paper-linear", "--out", str(out), "--set", "controller.kp=0"])
    assert res.exit_code == 2
    assert [p.name for p in out.iterdir()] == ["trajectory.csv"] and (out / "trajectory.csv").read_text() == "old"


def test_out_that_is_a_file_is_bad_input(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    res = runner.invoke(app, ["run", "paper-linear", "--out", str(f)])
    assert res.exit_code == 2 and "not a directory" in res.stderr


def test_scenarios_lists_and_prints_bundled():
    res = runner.invoke(app, ["scenarios"])
    assert res.exit_code == 0 and "paper-linear" in res.stdout and "paper-quadratic" in res.stdout
    res = runner.invoke(app, ["scenarios", "paper-quadratic"])
    assert res.exit_code == 0 and 's_d = "quadratic"' in res.stdout


def test_a_real_process_gives_one_error_line_and_no_traceback(tmp_path):
    """Outside the test runner: the installed entry point, real stderr and exit status."""
    proc = subprocess.run(
        [sys.executable, "-m", "pathfollow.cli", "run", str(tmp_path / "x.toml"), "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: ") and "Traceback" not in proc.stderr
    help_ = subprocess.run([sys.executable, "-m", "pathfollow.cli", "run", "--help"], capture_output=True, text=True, timeout=120)
    assert help_.returncode == 0 and "--set" in help_.stdout and "paper-linear" in help_.stdout


def test_pathfollow_sets_its_xla_cpu_flags_only_where_safe(monkeypatch):
    """pathfollow/_xla.py: `import pathfollow` adds its flags on a checked jaxlib, never on an
    unchecked one (XLA would abort on an unknown flag), and keeps a user's own setting of one."""
    from importlib import metadata

    from pathfollow import _xla

    assert _xla.jaxlib_version() == tuple(int(x) for x in metadata.version("jaxlib").split(".")[:2])
    env = {k: v for k, v in __import__("os").environ.items() if k != "XLA_FLAGS"}
    code = "import os, pathfollow; print(os.environ.get('XLA_FLAGS'))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    checked = tuple(int(x) for x in metadata.version("jaxlib").split(".")[:2]) in _xla.CHECKED
    every = " ".join(f"{k}={v}" for k, v in _xla.FLAGS.items())
    assert out.stdout.strip() == (every if checked else "None")
    fusion, scheduler = _xla.FLAGS
    monkeypatch.setenv("XLA_FLAGS", f"{fusion}=true --other")
    monkeypatch.setattr(_xla, "jaxlib_version", lambda: _xla.CHECKED[0])
    assert _xla.set_cpu_flags() == {fusion: False, scheduler: True}
    assert _xla.os.environ["XLA_FLAGS"] == f"{fusion}=true --other {scheduler}=false"
    monkeypatch.setenv("XLA_FLAGS", "--other")
    monkeypatch.setattr(_xla, "jaxlib_version", lambda: (0, 99))
    assert _xla.set_cpu_flags() == {fusion: False, scheduler: False} and _xla.os.environ["XLA_FLAGS"] == "--other"
    monkeypatch.setattr(_xla, "jaxlib_version", lambda: _xla.CHECKED[0])
    assert all(_xla.set_cpu_flags().values()) and _xla.os.environ["XLA_FLAGS"] == f"--other {every}"
