"""Peak memory of a metrics-only sweep of paper-linear over N values of controller.kp, in a
process of its own: `python bench/sweep_memory.py N` prints one JSON line with the wall time, the
peak resident set size (VmHWM) and the peak after each chunk, so that growth can be extrapolated."""

from __future__ import annotations

import json
import sys
import time

import numpy as np


def peak_mb() -> float:
    """VmHWM of this process (peak resident set size) in MiB."""
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmHWM")) / 1024


def main(n: int, chunk_size: int = 256):
    import pathfollow  # noqa: F401
    from pathfollow.sweep import run_sweep

    after_import = peak_mb()
    series = []
    start = time.perf_counter()
    table = run_sweep("paper-linear", {"controller.kp": np.linspace(0.02, 0.1, n)}, chunk_size=chunk_size,
                      on_chunk=lambda done, *rest: series.append((done, peak_mb())))
    wall = time.perf_counter() - start
    print(json.dumps(dict(n=n, wall_s=wall, peak_mb=peak_mb(), after_import_mb=after_import, series=series,
                          done=int(np.sum(table["status"] == "done")))))


if __name__ == "__main__":
    main(int(sys.argv[1]))
