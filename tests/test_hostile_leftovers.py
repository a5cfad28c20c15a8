"""Issue 25, class 6: what a failure leaves behind. --out is checked before the work (below a
file, every command: nothing simulated, nothing made); a sweep that fails while it runs (out of
memory, a scheduler lost) leaves --out as it was when no chunk had finished - so the next sweep
finds no "unfinished sweep" - or its finished chunks, resumable, and its one error line says which."""

import numpy as np
import pytest
from hostile import one_line
from test_hostile_bad_input import SWEEP, chunk
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.simulation import EXIT_ENVIRONMENT, EXIT_INTERNAL
from pathfollow.sweep import SchedulerError

runner = CliRunner()

COMMANDS = {
    "run": ["run", "paper-linear"],
    "sweep": ["sweep", "paper-linear", "--grid", "controller.kp=0.02,0.05"],
    "tune": ["tune", "paper-linear", "--param", "controller.kp"],
    "reproduce": ["reproduce"],
    "study": ["study", "robustness"],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_out_below_a_file_is_bad_input_before_any_work(tmp_path, command):
    blocker = tmp_path / "file"
    blocker.write_text("mine")
    out = blocker / "sub" / "out"
    one_line(runner.invoke(app, [*COMMANDS[command], "--out", str(out)]), f"--out {out}", "is a file, not a directory")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"] and blocker.read_text() == "mine"


def failing(monkeypatch, error, finished: int):
    """solve_chunks yields `finished` chunks, then raises `error` (as an exhausted memory or a lost
    scheduler would)."""
    import pathfollow.sweep._run as sweep_run

    def solve(sweep, indices, keep=(), scheduler=None, exported=None):
        for i in list(indices)[:finished]:
            yield i, chunk(2 if i == 0 else 1), {}, np.arange(3.0)
        raise error

    monkeypatch.setattr(sweep_run, "solve_chunks", solve)


@pytest.mark.parametrize("error, code", [(MemoryError("cannot allocate 8 GiB"), EXIT_INTERNAL),
                                         (SchedulerError("--scheduler tcp://x:1: lost while the sweep ran"),
                                          EXIT_ENVIRONMENT)])
def test_a_sweep_failing_before_any_chunk_leaves_out_as_it_was(tmp_path, monkeypatch, error, code):
    out = tmp_path / "new" / "out"
    failing(monkeypatch, error, finished=0)
    one_line(runner.invoke(app, [*SWEEP, "--out", str(out)]), f"{out} left as it was", code=code, after_progress=True)
    assert not (tmp_path / "new").exists()  # the folders made for --out went with parts/
    existing = tmp_path / "mine"
    existing.mkdir()
    (existing / "keep.txt").write_text("x")
    one_line(runner.invoke(app, [*SWEEP, "--out", str(existing)]), "left as it was", code=code, after_progress=True)
    assert sorted(p.name for p in existing.iterdir()) == ["keep.txt"]


@pytest.mark.parametrize("error, code", [(MemoryError("cannot allocate 8 GiB"), EXIT_INTERNAL),
                                         (SchedulerError("--scheduler tcp://x:1: lost while the sweep ran"),
                                          EXIT_ENVIRONMENT)])
def test_a_sweep_failing_after_a_chunk_is_resumable_and_says_so(tmp_path, monkeypatch, error, code):
    out = tmp_path / "out"
    failing(monkeypatch, error, finished=1)
    line = one_line(runner.invoke(app, [*SWEEP, "--out", str(out)]), "2 of 3 cases kept in", "resume with: pathfollow sweep",
                    "--resume", code=code, after_progress=True)
    assert sorted(p.name for p in (out / "parts").iterdir()) == ["chunk-000000.npz", "manifest.json"]
    assert "--chunk-size 2" in line and not (out / "metrics.parquet").exists()
    res = runner.invoke(app, [*SWEEP, "--out", str(out)])  # the next sweep is told to resume it
    one_line(res, "holds an unfinished sweep (2 of 3 cases done)", "--resume")
