"""Writing results: trajectories, summaries, reports - atomically."""

from .parquet import TrajectoryWriter, write_parquet
from .report import write_report
from .summary import summarize, time_to_tolerance, versions
from .write import staged, write_csv, write_json, write_run

__all__ = ["TrajectoryWriter", "write_parquet", "staged", "summarize", "time_to_tolerance", "versions", "write_csv", "write_json", "write_report", "write_run"]
