"""The controller step's latency, one version against another, interleaved: a ratio that a
loaded machine does not bias (bench/RESULTS-controller.md, "Levers").

    .venv/bin/python bench/controller_ab.py [--before REF] [--scenario panda-helix] [--rounds 20]

Two child processes, each with its own pathfollow (`--before`: the src/ of a git commit, by
`git archive`; the other: this worktree's src/), each building the scenario's controller and
then waiting on its stdin. The parent, pinned with them to one core, asks them in turn for a
batch of steps: only one runs at a time, and both see the same machine, batch after batch.
Each step is timed as a robot's loop calls it (`ctrl.step` on NumPy measurements, the torque
read back as NumPy; JAX's CPU dispatch synchronous). A variant may add an in-process setting
(`--after-env KEY=VALUE`, e.g. XLA_FLAGS). Prints p50 / p99 of each and their ratios, the
torques' difference at the start, and the load average."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BASE = "f16b1cd"  # the step before issue 26's latency work (bench/RESULTS-controller.md)

CHILD = r"""
import os, sys, json, time
os.environ.setdefault("EQX_ON_ERROR", "nan")
import numpy as np
import jax
jax.config.update("jax_cpu_enable_async_dispatch", False)
import pathfollow
name, batch = sys.argv[1], int(sys.argv[2])
ctrl = pathfollow.controller(name, ["control.period=1e-3", "simulation.t_end=2.0"])
b = ctrl.built
plant = b.loop.plant
hold = jax.jit(lambda t, s, u: plant.step(t, s, u, 1e-3, 4))
ps = b.state0.plant
th, dth = (np.asarray(x) for x in plant.measure(ps))
state = ctrl.init(0.0, th, dth)
tq0 = np.asarray(ctrl.step(state, 0.0, th, dth)[0])
# a recorded stretch of the loop: the measurements the step sees, replayed in every batch
seen = []
st = state
for k in range(batch):
    t = k * 1e-3
    th, dth = (np.asarray(x) for x in plant.measure(ps))
    seen.append((t, th, dth))
    tq, st, sig = ctrl.step(st, t, th, dth)
    ps = hold(t, ps, np.asarray(tq))
print(json.dumps({"torque0": tq0.tolist()}), flush=True)
for line in sys.stdin:
    lat = np.empty(batch)
    st = state
    for k, (t, th, dth) in enumerate(seen):
        t0 = time.perf_counter()
        tq, st, sig = ctrl.step(st, t, th, dth)
        tq = np.asarray(tq)
        lat[k] = time.perf_counter() - t0
    print(json.dumps(lat.tolist()), flush=True)
"""


def child(src: Path, scenario: str, batch: int, env_extra: dict) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(src), **env_extra}
    return subprocess.Popen([sys.executable, "-c", CHILD, scenario, str(batch)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env, text=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default=BASE, help=f"git commit of the 'before' src/ (default {BASE})")
    parser.add_argument("--scenario", default="panda-helix")
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--batch", type=int, default=500)
    parser.add_argument("--before-env", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--after-env", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # the children inherit the core
    except (AttributeError, OSError):
        pass
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.before, "src"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        envs = [dict(kv.split("=", 1) for kv in e) for e in (args.before_env, args.after_env)]
        procs = {"before": child(Path(tmp) / "src", args.scenario, args.batch, envs[0]),
                 "after": child(ROOT / "src", args.scenario, args.batch, envs[1])}
        torque0 = {k: np.array(json.loads(p.stdout.readline())["torque0"]) for k, p in procs.items()}
        lat = {k: [] for k in procs}
        for _ in range(args.rounds):
            for k, p in procs.items():
                p.stdin.write("run\n")
                p.stdin.flush()
                lat[k].append(np.array(json.loads(p.stdout.readline())))
        for p in procs.values():
            p.stdin.close()
            p.wait()
    s = {k: np.concatenate(v) * 1e6 for k, v in lat.items()}
    stats = {k: (np.percentile(v, 50), np.percentile(v, 99), np.max(v)) for k, v in s.items()}
    for k, (p50, p99, mx) in stats.items():
        print(f"{k:7s} p50 {p50:7.1f} us  p99 {p99:7.1f} us  max {mx:8.1f} us  ({len(s[k])} steps)")
    # the ratio of medians of each round's p50: robust to a round that the machine's load spoiled
    r50 = np.median([np.percentile(a, 50) / np.percentile(b, 50) for a, b in zip(lat["after"], lat["before"])])
    print(f"after / before: p50 {stats['after'][0] / stats['before'][0]:.3f} (median of rounds {r50:.3f}), "
          f"p99 {stats['after'][1] / stats['before'][1]:.3f}; torque at the start: max |delta| "
          f"{np.max(np.abs(torque0['after'] - torque0['before'])):.1e} N m; scenario {args.scenario}; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at {time.strftime('%H:%M UTC', time.gmtime())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
