"""Writing results: trajectory.csv, summary.json and the resolved scenario, atomically."""

from .summary import summarize
from .write import write_run

__all__ = ["summarize", "write_run"]
