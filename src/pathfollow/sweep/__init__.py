"""Sweeps: many cases that differ in numbers, in chunks of one compiled, vmapped solve each,
here or on a dask.distributed cluster; one row of metrics per case; an unfinished sweep's chunks
on disk, to resume it."""

from typing import TYPE_CHECKING

from ..scenario import KEY_HELP, NUMBERS, key_names, sweepable_keys  # the numbers a sweep varies: their one list
from ._columns import INVALID_DOC, METRIC_DOCS, TRAJECTORIES_DOCS

if TYPE_CHECKING:
    from ._grid import GridError, GridSpec, cases_from_specs, parse_grid
    from ._run import (
        TRAJECTORY_SIGNALS,
        SchedulerError,
        Sweep,
        Template,
        apply_case,
        case_start,
        check_scheduler,
        chunk_bounds,
        connect,
        make_template,
        prepare,
        run_chunk,
        run_sweep,
        solve_chunks,
    )
    from ._store import MANIFEST, PARTS, Parts, ResumeError, differences, fingerprint


def __getattr__(name: str):
    # the rest on first use: the grid (NumPy), the store (the scenario layer) and the solves (_run.py,
    # JAX, with 64-bit floats first): the list of sweepable keys needs none of them (the command
    # line's --help, issue 21)
    if name in __all__:
        from importlib import import_module

        for module in ("._grid", "._store", "._run"):
            if module == "._run":
                from .. import _jax  # noqa: F401
            if hasattr(found := import_module(module, __name__), name):
                return getattr(found, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["INVALID_DOC", "KEY_HELP", "MANIFEST", "METRIC_DOCS", "NUMBERS", "PARTS", "TRAJECTORIES_DOCS",
           "TRAJECTORY_SIGNALS", "GridError", "GridSpec", "Parts", "ResumeError", "SchedulerError", "Sweep",
           "Template", "apply_case", "case_start", "cases_from_specs", "check_scheduler",
           "chunk_bounds", "connect", "differences", "fingerprint", "key_names", "make_template", "parse_grid",
           "prepare", "run_chunk", "run_sweep", "solve_chunks", "sweepable_keys"]
