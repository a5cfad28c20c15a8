"""Atomic output: files are written into a staging folder inside the target directory and then
moved into place one by one (os.replace), so a reader never sees half a file, a failure (or an
interruption: SIGINT, SIGTERM) leaves nothing behind, and other files in the directory are left alone."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..simulation import Result
from ._columns import trajectory_columns


@contextlib.contextmanager
def staged(out: Path):
    """Yields a folder to write into; on success its files replace those of the same names in `out`.
    On a failure or an interruption (any exception) the staging folder goes, and so do the folders
    it created for `out`, if still empty."""
    out = Path(out)
    created = [p for p in (out, *out.parents) if not p.exists()]
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".pathfollow-", dir=out))
    written = False
    try:
        yield stage
        umask = os.umask(0)
        os.umask(umask)
        for f in sorted(stage.iterdir()):
            os.chmod(f, 0o666 & ~umask)
            os.replace(f, out / f.name)
        written = True
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        for p in created if not written else ():
            try:
                p.rmdir()
            except OSError:
                break


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    """A header row, then one row per sample; every number in the shortest form that reads back
    as the same double (Python's repr), so no digit is lost or invented."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[k], dtype=float) for k in names])
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(names) + "\n")
        f.writelines(",".join(map(repr, row)) + "\n" for row in data.tolist())


def write_json(path: Path, data: dict) -> None:
    Path(path).write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")


def write_run(out: Path, result: Result, summary: dict, scenario_toml: str, extra=None,
              parameters: dict | None = None) -> list[Path]:
    """trajectory.csv (contract columns first), summary.json and scenario.toml (the resolved
    scenario) into `out`, and parameters.csv where given (an adaptive law's estimate,
    `parameter_columns`); `extra(stage, columns)` may write more files (figures) into the same
    staging folder, so that they appear together or not at all."""
    columns = trajectory_columns(result)
    with staged(out) as stage:
        write_csv(stage / "trajectory.csv", columns)
        if parameters is not None:
            write_csv(stage / "parameters.csv", parameters)
        (stage / "scenario.toml").write_text(scenario_toml, encoding="utf-8")
        write_json(stage / "summary.json", summary)
        if extra is not None:
            extra(stage, columns)
        names = sorted(f.name for f in stage.iterdir())
    return [Path(out) / n for n in names]
