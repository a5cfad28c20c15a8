"""--out checked before the work: a command that would simulate everything and then fail to write
its files (--out below a file, in a folder it may not write) is bad input at once."""

from __future__ import annotations

import os
from pathlib import Path


def out_problem(out: Path, option: str = "--out") -> str | None:
    """Why the folder `out` cannot be created or written (None: it can), as one line naming it."""
    out = Path(out)
    if out.exists():
        if not out.is_dir():
            return f"{option} {out}: exists and is not a directory"
        if not os.access(out, os.W_OK | os.X_OK):
            return f"{option} {out}: not writable (no permission to write in it)"
        return None
    parent = out.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        return f"{option} {out}: cannot be created, {parent} is a file, not a directory"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"{option} {out}: cannot be created, {parent} is not writable"
    return None
