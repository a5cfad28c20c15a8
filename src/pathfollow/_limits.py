"""Every size a user controls, bounded before the work starts (docs/design.md, "Limits"): each
limit is one named constant here, quoted by the one-line error that refuses an input past it.
Files a user names are read only when they are regular files (a FIFO, /dev/zero or a folder
would be read forever or not at all) no larger than their limit (`regular_file`, `read_limited`).
This module sits outside the layers (as `_xla.py`): any layer may import it."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ._errors import PathfollowError

#: bytes of a file the package reads as input: a scenario, a points CSV, a URDF or MJCF file
MAX_FILE_BYTES = 64 * 2**20
#: bytes of a run's trajectory.csv or summary.json read back by `pathfollow view`
MAX_RUN_FILE_BYTES = 1024 * 2**20
#: |value| of a run's numbers that `pathfollow view` shows (rows beyond it are left out, as non-finite ones)
MAX_VIEW_VALUE = 1e9
#: points of a path: waypoints, rows of a points file, moves of a segments program
MAX_PATH_POINTS = 10_000
#: control periods of a sampled run (t_end / period)
MAX_PERIODS = 10_000_000
#: RK4 steps of a sampled run (periods x substeps)
MAX_RK4_STEPS = 100_000_000
#: grid points of a time-optimal s_d (`[reference] grid`: TOPP-RA's stages, each a step point of the solver)
MAX_TOPP_GRID = 20_000
#: cases of a sweep (the product of the grids, or --samples)
MAX_CASES = 10_000_000
#: cases per compiled, vmapped solve (--chunk-size)
MAX_CHUNK_SIZE = 65_536
#: a chunk's stored samples: --chunk-size x output rows (each case keeps its signals at every row)
MAX_CHUNK_ROWS = 20_000_000
#: optimizer steps of `pathfollow tune` (--iterations; each a run with its gradient)
MAX_ITERATIONS = 10_000
#: moving joints of an arm (the chain from the base to the end effector; a DH table's rows)
MAX_JOINTS = 32
#: |position| of a joint locked off the chain without limits (rad or m)
MAX_LOCKED = 1e4
#: a seed (the noise's plant.seed, sweep --seed): the seed is a 32-bit key
MAX_SEED = 2**32 - 1
#: seconds to wait for a dask.distributed scheduler (--scheduler) to answer
SCHEDULER_TIMEOUT_S = 10


def _mib(n: int) -> str:
    return f"{n / 2**20:g} MiB"


def regular_file(path, limit: int = MAX_FILE_BYTES, name: str = "MAX_FILE_BYTES") -> str | None:
    """Why `path` cannot be read as an input file (None: it can): missing, not a regular file,
    or larger than `limit` bytes (the message names the limit's constant)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "no such file"
    except OSError as err:
        return f"cannot read it ({err.strerror or err})"
    if not stat.S_ISREG(st.st_mode):
        return "is a directory, not a file" if stat.S_ISDIR(st.st_mode) else "is not a regular file"
    if st.st_size > limit:
        return f"is {_mib(st.st_size)}, larger than the limit of {_mib(limit)} ({name})"
    return None


class InputFileError(PathfollowError, ValueError):
    """A file that `read_limited` refuses: `str(err)` says why in words (no path)."""


def read_limited(path, limit: int = MAX_FILE_BYTES, name: str = "MAX_FILE_BYTES") -> bytes:
    """The bytes of a regular file of at most `limit` bytes (InputFileError otherwise; never reads
    more than limit + 1 bytes, so a file that grows while read is refused too)."""
    problem = regular_file(path, limit, name)
    if problem is not None:
        raise InputFileError(problem)
    try:
        with open(Path(path), "rb") as f:
            data = f.read(limit + 1)
    except OSError as err:
        raise InputFileError(f"cannot read it ({err.strerror or err})") from None
    if len(data) > limit:
        raise InputFileError(f"is larger than the limit of {_mib(limit)} ({name})")
    return data
