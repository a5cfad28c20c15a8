"""What `pathfollow view OUT_DIR` needs of a run's folder, checked without JAX (a bad folder is
one line in a fraction of a second): the files a run writes, and `ViewError`."""

from __future__ import annotations

from pathlib import Path

from .._errors import PathfollowError

#: what `pathfollow view` reads from a run's folder
RUN_FILES = ("trajectory.csv", "scenario.toml", "summary.json")


class ViewError(PathfollowError, ValueError):
    """A folder that holds no run to view: one line naming it and the missing file."""


def check_folder(out) -> Path:
    """`out` as a Path, where it is a folder holding a run's files (`RUN_FILES`); a ViewError
    naming what is missing otherwise."""
    out = Path(out)
    if not out.is_dir():
        raise ViewError(f"{out}: no such directory")
    missing = [f for f in RUN_FILES if not (out / f).is_file()]
    if missing:
        raise ViewError(f"{out}: no run here (missing {', '.join(missing)}; `pathfollow run SCENARIO --out {out}` writes them)")
    return out
