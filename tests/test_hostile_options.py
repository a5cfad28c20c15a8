"""Issue 25, class 7: option errors of every command (`--samples many`, `--iterations 1.5`, an
unknown or missing option, an unknown command) are one `error:` line naming the command and the
option, exit 2 - never click's usage box; --help and no arguments still print the help."""

import subprocess
import sys

import pytest
from hostile import one_line
from typer.testing import CliRunner

from pathfollow.cli import app

runner = CliRunner()

CASES = {
    "sweep --samples many": (["sweep", "paper-linear", "--grid", "controller.kp=0.1", "--samples", "many", "--out", "o"],
                             ["pathfollow sweep", "'--samples'", "integer"]),
    "sweep --chunk-size 1.5": (["sweep", "paper-linear", "--grid", "controller.kp=0.1", "--chunk-size", "1.5", "--out", "o"],
                               ["'--chunk-size'"]),
    "sweep --tol abc": (["sweep", "paper-linear", "--grid", "controller.kp=0.1", "--tol", "abc", "--out", "o"], ["'--tol'"]),
    "sweep --seed x": (["sweep", "paper-linear", "--grid", "controller.kp=0.1", "--seed", "x", "--out", "o"], ["'--seed'"]),
    "tune --iterations 1.5": (["tune", "paper-linear", "--iterations", "1.5", "--out", "o"],
                              ["pathfollow tune", "'--iterations'"]),
    "tune --penalty heavy": (["tune", "paper-linear", "--penalty", "heavy", "--out", "o"], ["'--penalty'"]),
    "tune --max-error x": (["tune", "paper-linear", "--max-error", "x", "--out", "o"], ["'--max-error'"]),
    "study --t-end soon": (["study", "robustness", "--t-end", "soon", "--out", "o"], ["pathfollow study", "'--t-end'"]),
    "run --bogus": (["run", "paper-linear", "--bogus", "--out", "o"], ["pathfollow run", "--bogus"]),
    "run without --out": (["run", "paper-linear"], ["pathfollow run", "'--out'"]),
    "run --out without a value": (["run", "paper-linear", "--out"], ["pathfollow run", "--out"]),
    "view without a folder": (["view"], ["pathfollow view", "OUT_DIR"]),
    "reproduce --beyond=3": (["reproduce", "--out", "o", "--frobnicate"], ["pathfollow reproduce", "--frobnicate"]),
    "scenarios with two names": (["scenarios", "a", "b"], ["pathfollow scenarios"]),
    "an unknown command": (["simulate", "paper-linear"], ["pathfollow", "'simulate'"]),
    "an unknown top-level option": (["--verbose", "run"], ["pathfollow", "--verbose"]),
}


@pytest.mark.parametrize("name", list(CASES))
def test_an_option_error_is_one_line(tmp_path, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    args, words = CASES[name]
    res = runner.invoke(app, args)
    line = one_line(res, *words)
    assert "╭" not in res.output and "--help" in line
    assert not (tmp_path / "o").exists()


def test_help_and_no_arguments_still_print_the_help():
    res = runner.invoke(app, ["sweep", "--help"])
    assert res.exit_code == 0 and "--samples" in res.stdout
    res = runner.invoke(app, [])
    assert "run" in res.output and "error:" not in res.output


def test_a_real_process_prints_the_one_line():
    proc = subprocess.run([sys.executable, "-m", "pathfollow.cli", "sweep", "paper-linear", "--samples", "many"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: ")
    assert "sweep: " in proc.stderr and "'--samples'" in proc.stderr and "Traceback" not in proc.stderr
