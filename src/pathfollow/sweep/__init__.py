"""Sweeps: many cases that differ in numbers, in chunks of one compiled, vmapped solve each,
here or on a dask.distributed cluster; one row of metrics per case; an unfinished sweep's chunks
on disk, to resume it."""

from ._grid import GridError, GridSpec, cases_from_specs, parse_grid
from ._keys import KEY_HELP, Key, case_overrides, sweepable_keys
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

__all__ = ["KEY_HELP", "MANIFEST", "PARTS", "TRAJECTORY_SIGNALS", "GridError", "GridSpec", "Key", "Parts", "ResumeError",
           "SchedulerError", "Sweep", "Template", "apply_case", "case_overrides", "case_start", "cases_from_specs",
           "check_scheduler", "chunk_bounds", "connect",
           "differences", "fingerprint", "make_template", "parse_grid", "prepare", "run_chunk", "run_sweep",
           "solve_chunks", "sweepable_keys"]
