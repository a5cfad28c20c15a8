"""The controller's step as a robot's loop calls it (`pathfollow.controller`, docs/controller.md): its
latency per call on one CPU core, for the RTR (paper-linear), the Panda with a 3-D task (panda-helix)
and a 6-D task (weld-seam: the torch's orientation held), the UR5 (ur5-circle), against the same
controller for the Panda written by hand with Pinocchio's C++ from Python (bench/pinocchio_closed_loop.py:
(36) with the complex-step theta''_ref, (37) by crba / Coriolis / gravity - the anchor a robotics user
would write), and the share of a 1 ms period the step uses.

    .venv/bin/python bench/controller_step.py [--steps 100000] [--out bench/RESULTS-controller.md]

Each scenario: its controller at a 1 ms period, driven by its JAX plant (the step, then the plant's
held-torque step, the plant's time not counted); the step's wall time per call (`time.perf_counter`
around the call, the torque read back as NumPy, as a robot's loop needs it), with JAX's CPU dispatch
synchronous (`jax_cpu_enable_async_dispatch = False`, as `pathfollow realtime` and the file's loader set it). The Pinocchio step is
timed on the same measurements (panda-helix) and its torque compared with ours at the start.
Target: p99 <= 100 us for the Panda; no step above 1 ms over the run."""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

# as the command line runs (cli/_main.py): equinox's runtime checks as NaN, not host callbacks
os.environ.setdefault("EQX_ON_ERROR", "nan")

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

CASES = [("RTR", "paper-linear"), ("Panda, 3-D task", "panda-helix"), ("Panda, 6-D task", "weld-seam"),
         ("UR5", "ur5-circle")]
PERIOD = 1e-3


def one_core() -> str:
    """Pin this process to one CPU core where the OS allows it (the target is for one core)."""
    try:
        core = sorted(os.sched_getaffinity(0))[0]
        os.sched_setaffinity(0, {core})
        return f"pinned to core {core}"
    except (AttributeError, OSError):
        return "not pinned"


def drive(name: str, steps: int):
    """(the step's latencies [s], the measurements (t, theta, dtheta) it saw, the controller)."""
    import jax

    import pathfollow

    ctrl = pathfollow.controller(name, [f"control.period={PERIOD}", f"simulation.t_end={max(steps * PERIOD, 1.0)}"])
    b = ctrl.built
    plant = b.loop.plant
    hold = jax.jit(lambda t, s, u: plant.step(t, s, u, PERIOD, 4))
    ps = b.state0.plant
    theta, dtheta = (np.asarray(x) for x in plant.measure(ps))
    state = ctrl.init(0.0, theta, dtheta)
    np.asarray(ctrl.step(state, 0.0, theta, dtheta)[0])  # the first call's buffers
    lat, seen = np.empty(steps), []
    for k in range(steps):
        t = k * PERIOD
        theta, dtheta = (np.asarray(x) for x in plant.measure(ps))
        if k < 2000:
            seen.append((t, theta, dtheta, float(np.asarray(ctrl.state_of(state).s)),
                         float(np.asarray(ctrl.state_of(state).u))))
        t0 = time.perf_counter()
        torque, state, signals = ctrl.step(state, t, theta, dtheta)
        torque = np.asarray(torque)
        lat[k] = time.perf_counter() - t0
        if bool(signals["stopped"]):
            lat = lat[:k + 1]
            break
        ps = hold(t, ps, torque)
    return lat, seen, ctrl


def pinocchio_step_latency(seen, ctrl):
    """The hand-written Panda controller's step (Pinocchio + NumPy) on the measurements our step saw:
    its latencies and its torque at the start against ours."""
    import pinocchio_closed_loop as pcl

    loop = pcl.Loop(pcl.numbers())
    n = loop.n

    def step(t, th, dth, s, u):
        """(37) at the measurement, and the foot point advanced one period (Euler on s', u')."""
        m, data = loop.model, loop.data
        p, J, dJ = loop.kinematics(th, dth)
        r, T, N, B, kappa, _, speed = loop.frame(u)
        Jdth = J @ dth
        ds = (T @ Jdth) / (1.0 - kappa * (N @ (p - r)))
        du = ds / speed
        H = pcl.H
        z = loop.theta_dot_ref(t + 1j * H, th + 1j * H * dth, s + 1j * H * ds, u + 1j * H * du, p + 1j * H * Jdth,
                               J + 1j * H * dJ)
        ref, dref = z.real, z.imag / H
        M = pin.crba(m, data, th).copy()
        M[loop.lower] = M.T[loop.lower]
        C = pin.computeCoriolisMatrix(m, data, th, dth)
        D = pin.computeGeneralizedGravity(m, data, th)
        return M @ dref + C @ ref + D - n.kd * (dth - ref), s + PERIOD * ds, u + PERIOD * du

    import pinocchio as pin

    lat = np.empty(len(seen))
    for i, (t, th, dth, s, u) in enumerate(seen):
        t0 = time.perf_counter()
        step(t, th, dth, s, u)
        lat[i] = time.perf_counter() - t0
    t, th, dth, s, u = seen[0]
    theirs = step(t, th, dth, s, u)[0]
    ours = np.asarray(ctrl.step(ctrl.init(0.0, th, dth), 0.0, th, dth)[0])
    return lat, float(np.max(np.abs(theirs - ours)))


def stats(lat) -> dict:
    us = np.asarray(lat) * 1e6
    return {"p50": float(np.percentile(us, 50)), "p99": float(np.percentile(us, 99)), "max": float(np.max(us)),
            "over_1ms": int(np.sum(us > 1000.0)), "n": int(len(us))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--out", type=Path, default=HERE / "RESULTS-controller.md")
    parser.add_argument("--only", action="append", default=None, help="scenario names (default: all four)")
    args = parser.parse_args(argv)
    import jax

    # as a robot's loop runs it (docs/controller.md, "Timing"): before JAX starts its CPU backend
    jax.config.update("jax_cpu_enable_async_dispatch", False)
    pinned = one_core()
    rows, anchor = [], None
    for label, name in CASES:
        if args.only and name not in args.only:
            continue
        lat, seen, ctrl = drive(name, args.steps)
        s = stats(lat)
        rows.append((label, name, s))
        print(f"{label:16s} {name:13s} p50 {s['p50']:7.1f} us  p99 {s['p99']:7.1f} us  max {s['max']:8.1f} us  "
              f"> 1 ms: {s['over_1ms']} of {s['n']}", flush=True)
        if name == "panda-helix":
            plat, delta = pinocchio_step_latency(seen, ctrl)
            anchor = (stats(plat), delta)
            print(f"{'Pinocchio step':16s} {name:13s} p50 {anchor[0]['p50']:7.1f} us  p99 {anchor[0]['p99']:7.1f} us  "
                  f"max {anchor[0]['max']:8.1f} us  (torque at the start: max |delta| {delta:.1e} N m)", flush=True)
    import pinocchio

    lines = ["# The controller's step, timed (bench/controller_step.py)", "",
             f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs ({pinned}); Python "
             f"{platform.python_version()}, JAX {jax.__version__}, Pinocchio {pinocchio.__version__}; "
             f"{args.steps} steps a scenario at a {PERIOD * 1e3:g} ms period (fewer where a scenario stops first).", "",
             "| arm | scenario | p50 [µs] | p99 [µs] | max [µs] | steps > 1 ms | p99 share of 1 ms |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for label, name, s in rows:
        lines.append(f"| {label} | {name} | {s['p50']:.1f} | {s['p99']:.1f} | {s['max']:.1f} | {s['over_1ms']} of "
                     f"{s['n']} | {s['p99'] / 10:.1f} % |")
    if anchor is not None:
        s, delta = anchor
        lines.append(f"| Panda, 3-D task, Pinocchio + NumPy by hand | panda-helix | {s['p50']:.1f} | {s['p99']:.1f} | "
                     f"{s['max']:.1f} | {s['over_1ms']} of {s['n']} | {s['p99'] / 10:.1f} % |")
        ours = next(r[2] for r in rows if r[1] == "panda-helix")
        lines += ["", f"Ratio, the Pinocchio step's p50 to ours on the Panda (3-D task): "
                      f"{s['p50'] / ours['p50']:.2f}; the two torques at the start differ by {delta:.1e} N m "
                      "(the anchor computes the same law)."]
    panda = [r[2] for r in rows if r[1] in ("panda-helix", "weld-seam")]
    if panda:
        worst = max(p["p99"] for p in panda)
        lines += ["", f"Target p99 <= 100 µs for the Panda: {'met' if worst <= 100 else 'NOT met'} "
                      f"(worst p99 {worst:.1f} µs)."]
    args.out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
