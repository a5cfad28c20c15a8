"""Sweeps: many cases that differ in numbers, in chunks of one compiled, vmapped solve each,
here or on a dask.distributed cluster; one row of metrics per case."""

from .grid import GridError, cases_from_specs, parse_grid
from .keys import SWEEPABLE
from .run import Sweep, run_sweep

__all__ = ["SWEEPABLE", "GridError", "Sweep", "cases_from_specs", "parse_grid", "run_sweep"]
