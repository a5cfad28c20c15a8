"""Atomic output: each file is written under a temporary name in the target directory and then
moved into place, so a reader never sees half a file and other files there are left alone."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from ..simulation import Result


def _atomic_write(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            write(f)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_trajectory_csv(f, result: Result) -> None:
    """One row per output time; contract columns first; every number in the shortest form that
    reads back as the same double (Python's repr), so no digit is lost or invented."""
    names = list(result.columns)
    data = np.column_stack([result.columns[k] for k in names]).astype(float)
    f.write(",".join(names) + "\n")
    f.writelines(",".join(map(repr, row)) + "\n" for row in data.tolist())


def write_run(out: Path, result: Result, summary: dict, scenario_toml: str) -> list[Path]:
    """trajectory.csv, summary.json and scenario.toml (the resolved scenario) into `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "trajectory.csv": lambda f: write_trajectory_csv(f, result),
        "scenario.toml": lambda f: f.write(scenario_toml),
        "summary.json": lambda f: f.write(json.dumps(summary, indent=2) + "\n"),
    }
    written = []
    for name, write in files.items():
        _atomic_write(out / name, write)
        written.append(out / name)
    return written
