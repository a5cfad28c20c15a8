"""Writing results: column names, trajectories, summaries, Parquet tables - atomically."""

from ._columns import (
    CONTRACT_DOCS,
    MORE_DOCS,
    PARAMETERS_DOC,
    ColumnDoc,
    contract_columns,
    more_columns,
    parameter_columns,
    time_to_tolerance,
    trajectory_columns,
)
from ._parquet import TrajectoryWriter, write_parquet
from ._summary import SUMMARY_DOCS, joint_accelerations, limit_fractions, summarize, versions
from ._write import staged, write_csv, write_json, write_run

__all__ = [
    "CONTRACT_DOCS",
    "MORE_DOCS",
    "PARAMETERS_DOC",
    "SUMMARY_DOCS",
    "ColumnDoc",
    "TrajectoryWriter",
    "contract_columns",
    "joint_accelerations",
    "limit_fractions",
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
