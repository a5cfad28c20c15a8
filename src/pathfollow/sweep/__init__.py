"""Sweeps: many cases that differ in numbers, in chunks of one compiled, vmapped solve each,
here or on a dask.distributed cluster; one row of metrics per case."""

from ._grid import GridError, GridSpec, cases_from_specs, parse_grid
from ._keys import KEY_HELP, Key, case_overrides, sweepable_keys
from ._run import TRAJECTORY_SIGNALS, Sweep, Template, apply_case, case_start, make_template, prepare, run_chunk, run_sweep

__all__ = ["KEY_HELP", "TRAJECTORY_SIGNALS", "GridError", "GridSpec", "Key", "Sweep", "Template", "apply_case",
           "case_overrides", "case_start", "cases_from_specs", "make_template", "parse_grid", "prepare", "run_chunk",
           "run_sweep", "sweepable_keys"]
