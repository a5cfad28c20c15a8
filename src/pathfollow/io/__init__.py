"""Writing results: column names, trajectories, summaries, Parquet tables - atomically."""

from ._columns import contract_columns, more_columns, parameter_columns, time_to_tolerance, trajectory_columns
from ._parquet import TrajectoryWriter, write_parquet
from ._summary import summarize, versions
from ._write import staged, write_csv, write_json, write_run

__all__ = [
    "TrajectoryWriter",
    "contract_columns",
    "more_columns",
    "parameter_columns",
    "staged",
    "summarize",
    "time_to_tolerance",
    "trajectory_columns",
    "versions",
    "write_csv",
    "write_json",
    "write_parquet",
    "write_run",
]
