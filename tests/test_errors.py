"""One base for every error pathfollow raises on bad input (issue 20, item 6): each error class of
the package is a `pathfollow.PathfollowError`, says its exit code, and the command line prints
any of them that a command did not word itself as its one `error:` line, in one place."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest
from typer.testing import CliRunner

import pathfollow
from pathfollow import PathfollowError
from pathfollow.cli import app

SRC = Path(pathfollow.__file__).resolve().parent


def _error_classes() -> list[tuple[str, str]]:
    """(module, class) of every class named *Error or *Fault defined in the package."""
    found = []
    for f in sorted(SRC.rglob("*.py")):
        module = "pathfollow." + ".".join(f.relative_to(SRC).with_suffix("").parts).removesuffix(".__init__")
        for node in ast.parse(f.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.ClassDef) and node.name.endswith(("Error", "Fault")):
                found.append((module, node.name))
    return found


def test_there_are_error_classes_to_check():
    names = {c for _, c in _error_classes()}
    assert {"ScenarioError", "ArmFileError", "GridError", "TuneError", "ViewError", "ResumeError", "SchedulerError",
            "ExpressionError", "InitialStateError", "InputFileError"} <= names


@pytest.mark.parametrize("module, name", _error_classes())
def test_every_error_of_the_package_is_a_pathfollow_error(module, name):
    cls = getattr(importlib.import_module(module), name)
    assert issubclass(cls, PathfollowError), f"{module}.{name} is not a pathfollow.PathfollowError"
    assert cls.exit_code in (2, 4)


def test_the_environments_fault_has_its_own_exit_code():
    from pathfollow.simulation import EXIT_BAD_INPUT, EXIT_ENVIRONMENT
    from pathfollow.sweep import GridError, SchedulerError

    assert SchedulerError.exit_code == EXIT_ENVIRONMENT and GridError.exit_code == EXIT_BAD_INPUT


def test_errors_carry_the_key_or_file_they_are_about():
    from pathfollow.robots import ArmFileError
    from pathfollow.scenario import ScenarioError

    err = ScenarioError("s.toml", "[robot] file", "no such file")
    assert (err.file, err.key, str(err)) == ("s.toml", "[robot] file", "s.toml: [robot] file: no such file")
    arm = ArmFileError("arm.urdf", "end_effector", "no link 'x'")
    assert (arm.file, arm.key) == ("arm.urdf", "end_effector")


def test_the_command_line_prints_any_pathfollow_error_as_one_line_in_one_place(tmp_path, monkeypatch):
    """A PathfollowError that escapes a command (here a GridError from inside `run`) is its one
    `error:` line with its exit code, not an internal failure."""
    import pathfollow.scenario as scenario
    from pathfollow.sweep import GridError, SchedulerError

    runner = CliRunner()
    for error, code in ((GridError("--grid x: a made-up error"), 2), (SchedulerError("--scheduler y: gone"), 4)):
        def boom(*a, error=error, **k):
            raise error
        monkeypatch.setattr(scenario, "load_scenario", boom)
        res = runner.invoke(app, ["run", "paper-linear", "--out", str(tmp_path / "o")])
        assert res.exit_code == code, res.output
        lines = res.stderr.strip().splitlines()
        assert lines == [f"error: {error}"], res.stderr
        assert not (tmp_path / "o").exists()
