"""Parquet tables (pyarrow): sweep metrics, and trajectories streamed chunk by chunk."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ._columns import ERRORS, POSITION


def _table(columns: dict[str, np.ndarray]) -> pa.Table:
    return pa.table({k: pa.array(np.asarray(v).tolist() if np.asarray(v).dtype == object else np.asarray(v))
                     for k, v in columns.items()})


def write_parquet(path: Path, columns: dict[str, np.ndarray]) -> None:
    pq.write_table(_table(columns), path)


class TrajectoryWriter:
    """trajectories.parquet in long form: one row per (case, t), appended chunk by chunk so
    memory stays bounded."""

    def __init__(self, path: Path):
        self.path, self.writer = Path(path), None

    def append(self, case_ids: np.ndarray, ts: np.ndarray, kept: dict[str, np.ndarray]) -> None:
        n, m = len(case_ids), len(ts)
        cols = {"case": np.repeat(case_ids, m), "t": np.tile(ts, n)}
        n_joints = kept["torque"].shape[2]
        for name, sub in (("e", ERRORS), ("p", POSITION), ("torque", tuple(f"u{i + 1}" for i in range(n_joints)))):
            for j, col in enumerate(sub):
                cols[col] = kept[name][:, :, j].reshape(-1)
        table = _table(cols)
        if self.writer is None:
            self.writer = pq.ParquetWriter(self.path, table.schema)
        self.writer.write_table(table)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
