"""Sweeps: many cases that differ in numbers, in chunks of one compiled, vmapped solve each,
here or on a dask.distributed cluster; one row of metrics per case; an unfinished sweep's chunks
on disk, to resume it."""

from ._columns import INVALID_DOC, METRIC_DOCS, TRAJECTORIES_DOCS
from ._grid import GridError, GridSpec, cases_from_specs, parse_grid
from ._keys import KEY_HELP, NEEDS, SWEEPABLE, Key, Sweepable, case_overrides, key_names, sweepable_keys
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

__all__ = ["INVALID_DOC", "KEY_HELP", "MANIFEST", "METRIC_DOCS", "NEEDS", "PARTS", "SWEEPABLE", "TRAJECTORIES_DOCS",
           "TRAJECTORY_SIGNALS", "GridError", "GridSpec", "Key", "Parts", "ResumeError", "SchedulerError", "Sweep",
           "Sweepable", "Template", "apply_case", "case_overrides", "case_start", "cases_from_specs", "check_scheduler",
           "chunk_bounds", "connect", "differences", "fingerprint", "key_names", "make_template", "parse_grid",
           "prepare", "run_chunk", "run_sweep", "solve_chunks", "sweepable_keys"]
