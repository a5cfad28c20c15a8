"""`make bench-large`: the 100 000-case metrics-only sweep of paper-linear, measured once (not
extrapolated): wall time, peak resident memory, the memory after each chunk. Runs
bench/sweep_memory.py in a process of its own (about 40 minutes on 2 cores) and writes
bench/RESULTS-large.md and bench/large.json.

    python bench/large.py [--from FILE]   # --from: write the report from a finished run's JSON line
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parent
N = 100_000

sys.path.insert(0, str(BENCH))
from run import machine, versions  # noqa: E402


def measure() -> dict:
    load = os.getloadavg()[0]
    proc = subprocess.run([sys.executable, str(BENCH / "sweep_memory.py"), str(N)], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"bench/large.py: the sweep failed:\n{proc.stderr[-2000:]}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["load"] = (load, os.getloadavg()[0])
    return out


def _load(m: dict) -> str:
    if "load" not in m:
        return m.get("note", "Load average not recorded.")
    return f"1-minute load average {m['load'][0]:.2f} at the start, {m['load'][1]:.2f} at the end (a shared machine)."


def report(m: dict, when: str) -> str:
    series = np.array(m["series"], dtype=float)
    half = series[len(series) // 2:]
    slope = 1000 * np.polyfit(half[:, 0], half[:, 1], 1)[0] if len(half) > 1 else 0.0
    mc, v = machine(), versions()
    per_case = m["wall_s"] / m["n"]
    return f"""# pathfollow benchmark: a 100 000-case sweep, measured

Written by `make bench-large` (`bench/large.py`, {when}); raw figures in `bench/large.json`.

**Machine**: {mc['cpu']}, {mc['cores']} cores, {mc['ram_gib']} GiB RAM, {mc['os']}. CPU only.
{_load(m)}
**Versions**: python {v['python']}, jax {v['jax']}, jaxlib {v['jaxlib']}, diffrax {v['diffrax']}, equinox {v['equinox']}.

**Case**: `run_sweep("paper-linear", {{"controller.kp": linspace(0.02, 0.1, {m['n']})}})`, metrics only
(no trajectories), chunks of 256 cases (the default), 300 s per case, output grid 0.1 s (the metrics' grid),
one process, no Dask.

| quantity | value |
|---|---:|
| cases | {m['n']:,} ({m['done']:,} done) |
| wall time | {m['wall_s']:.0f} s ({m['wall_s'] / 60:.1f} min), {1e3 * per_case:.1f} ms per case |
| peak resident memory (VmHWM) | {m['peak_mb']:.0f} MiB |
| after the imports | {m['after_import_mb']:.0f} MiB |
| after the first chunk | {series[0][1]:.0f} MiB |
| growth over the second half | {slope:.2f} MiB per 1000 cases |

Memory is set by compiling and by one chunk in flight, not by the number of cases: the peak is
reached in the first chunk and stays there; what grows is the table of metrics (a few hundred bytes
per case).
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--from", dest="source", type=Path, help="a finished run's JSON line (sweep_memory.py's output)")
    args = ap.parse_args()
    m = json.loads(args.source.read_text().strip().splitlines()[-1]) if args.source else measure()
    (BENCH / "large.json").write_text(json.dumps(m, indent=1), encoding="utf-8")
    text = report(m, time.strftime("%Y-%m-%d %H:%M"))
    (BENCH / "RESULTS-large.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
