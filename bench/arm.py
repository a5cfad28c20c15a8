"""A 7-joint arm per state: our JAX dynamics (vmapped, jit) against Pinocchio's C++ on the same URDF.

    .venv/bin/python bench/arm.py            # writes bench/RESULTS-arms.md

Measured in one process: M (CRBA), the bias C(theta, theta') theta' + D (RNEA), the position
Jacobian J, the whole set M + bias + J, C itself, and the whole closed-loop right-hand side of
panda-helix (law (36) with redundancy, its jvp for theta''_ref, law (37), forward dynamics), per
state over a batch of states. Pinocchio is called from Python state by state (pin.crba,
pin.rnea with zero acceleration, pin.computeFrameJacobian), so its times include the Python
binding's overhead; we report that as it is. Agreement of ours with Pinocchio is checked first.
"""

from __future__ import annotations

import os

os.environ.setdefault("EQX_ON_ERROR", "nan")  # as the command line: no host callbacks in compiled code

import platform
import sys
import time
from pathlib import Path

import jax  # noqa: E402
import jax.numpy as jnp
import numpy as np
import pinocchio as pin

import pathfollow
from pathfollow.robots import example_robot_data_file, panda
from pathfollow.scenario import build, load_scenario

BENCH = Path(__file__).resolve().parent
N = 4096


def best_of(f, repeats=20):
    f()  # warm
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    arm = panda()
    rng = np.random.default_rng(0)
    lo, hi = (np.asarray(x) for x in arm.joint_limits())
    q = rng.uniform(lo, hi, size=(N, 7))
    v = rng.normal(size=(N, 7))
    qj, vj = jnp.asarray(q), jnp.asarray(v)

    # Pinocchio on the same URDF, fingers locked at 0 as ours
    model = pin.buildModelFromUrdf(str(example_robot_data_file("panda_description/urdf/panda.urdf")))
    fingers = [model.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(model, fingers, pin.neutral(model))
    data = model.createData()
    hand = model.getFrameId("panda_hand")
    offset = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.1034]))
    tcp = model.addFrame(pin.Frame("tcp", model.frames[hand].parentJoint, hand,
                                   model.frames[hand].placement * offset, pin.FrameType.OP_FRAME))
    data = model.createData()
    zero = np.zeros(7)

    def pin_all(i):
        M = pin.crba(model, data, q[i])
        b = pin.rnea(model, data, q[i], v[i], zero)
        J = pin.computeFrameJacobian(model, data, q[i], tcp, pin.LOCAL_WORLD_ALIGNED)[:3]
        return np.triu(M) + np.triu(M, 1).T, b, J

    # agreement first
    ours = jax.jit(jax.vmap(lambda a, b: (arm.mass_matrix(a), arm.bias(a, b), arm.jacobian(a))))
    M, b, J = (np.asarray(x) for x in ours(qj[:100], vj[:100]))
    worst = 0.0
    for i in range(100):
        Mp, bp, Jp = pin_all(i)
        worst = max(worst, np.abs(M[i] - Mp).max() / np.abs(Mp).max(), np.abs(b[i] - bp).max() / np.abs(bp).max(),
                    np.abs(J[i] - Jp).max() / np.abs(Jp).max())

    rows = []

    def ours_per_state(fn):
        f = jax.jit(jax.vmap(fn))
        run = lambda: jax.block_until_ready(f(qj, vj))  # noqa: E731
        return best_of(run, 10) / N

    def pin_per_state(fn, n=2000):
        def run():
            for i in range(n):
                fn(i)
        return best_of(run, 5) / n

    pin_M = lambda i: pin.crba(model, data, q[i])  # noqa: E731
    pin_b = lambda i: pin.rnea(model, data, q[i], v[i], zero)  # noqa: E731
    pin_J = lambda i: pin.computeFrameJacobian(model, data, q[i], tcp, pin.LOCAL_WORLD_ALIGNED)  # noqa: E731
    pin_C = lambda i: pin.computeCoriolisMatrix(model, data, q[i], v[i])  # noqa: E731
    rows.append(("M (CRBA)", ours_per_state(lambda a, b: arm.mass_matrix(a)), pin_per_state(pin_M)))
    rows.append(("C θ̇ + D (RNEA)", ours_per_state(lambda a, b: arm.bias(a, b)), pin_per_state(pin_b)))
    rows.append(("J (tool position)", ours_per_state(lambda a, b: arm.jacobian(a)), pin_per_state(pin_J)))
    pin_three = lambda i: (pin_M(i), pin_b(i), pin_J(i))  # noqa: E731
    rows.append(("M + bias + J", ours_per_state(lambda a, b: (arm.mass_matrix(a), arm.bias(a, b), arm.jacobian(a))),
                 pin_per_state(pin_three)))
    rows.append(("C (the matrix)", ours_per_state(lambda a, b: arm.coriolis(a, b)), pin_per_state(pin_C)))
    pin_Cv = lambda i: pin.computeCoriolisMatrix(model, data, q[i], v[i]) @ v[i]  # noqa: E731
    rows.append(("C v (what (37) uses)", ours_per_state(lambda a, b: arm.coriolis_times(a, b, b)), pin_per_state(pin_Cv)))

    # the whole closed-loop right-hand side of panda-helix at states near its start
    built = build(*load_scenario("panda-helix"))
    loop, s0 = built.loop, built.state0
    states = jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x), (N, *jnp.shape(x))), s0)
    states = jax.tree.map(lambda x: x, states)
    states = type(s0)(plant=type(s0.plant)(theta=states.plant.theta + 0.01 * qj / np.pi, dtheta=0.1 * vj),
                      s=states.s, u=states.u, frame=None, controller=None)
    rhs = jax.jit(jax.vmap(lambda y: loop(jnp.asarray(1.0), y)))
    run = lambda: jax.block_until_ready(rhs(states))  # noqa: E731
    rows.append(("closed-loop RHS of panda-helix (36) + jvp + (37) + forward dynamics", best_of(run, 10) / N, None))

    lines = [
        "# pathfollow benchmark: a 7-joint arm (Panda) per state",
        "",
        f"Written by `bench/arm.py` ({platform.processor() or platform.machine()}, {jax.devices()[0].platform}, "
        f"pathfollow {pathfollow.__version__}, jax {jax.__version__}, pin {pin.__version__}). Ours: one `jax.jit` of "
        f"`jax.vmap` over {N} states, best of 10. Pinocchio: its C++ called from Python state by state, best of 5 "
        "loops of 2000 (binding overhead included).",
        "",
        f"Agreement first: ours vs Pinocchio at 100 random states within the limits, max relative error of M, bias, J = "
        f"{worst:.1e}.",
        "",
        "| per state | ours, vmapped [µs] | Pinocchio from Python [µs] | ours / Pinocchio |",
        "|---|---:|---:|---:|",
    ]
    for name, a, b in rows:
        ratio = "" if b is None else f"{a / b:.2f}"
        lines.append(f"| {name} | {a * 1e6:.2f} | {'—' if b is None else f'{b * 1e6:.2f}'} | {ratio} |")
    lines += ["", "C is the Christoffel C(θ, θ̇). Its bilinear form B(a, b) = C(θ, a) b is symmetric (Γ_ijk = Γ_ikj), "
              "so C(θ, θ̇) v = (h(θ̇ + v) − h(θ̇ − v)) / 4 with h(x) = C(θ, x) x, the RNEA without gravity: C v "
              "(what (37) needs: C θ̇_ref) is two RNEA passes, the matrix 2n of them (`TreeArm._polarized`); "
              "Pinocchio computes C by its own recursion, in one pass. The closed-loop RHS has no Pinocchio "
              "counterpart here (it is ours end to end: the redundancy resolution and its jvp for θ̈_ref "
              "dominate it).", ""]
    (BENCH / "RESULTS-arms.md").write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
    # the interpreter's shutdown sometimes hangs here (XLA's and Pinocchio's threads at exit), after
    # the results are written: leave at once
    sys.stdout.flush()
    os._exit(0)
