"""A 7-joint arm: our JAX dynamics per state (vmapped, jit) against Pinocchio's C++ on the same URDF,
and panda-helix's whole closed loop against a native floor in C.

    .venv/bin/python bench/arm.py            # writes bench/RESULTS-arms.md
    .venv/bin/python bench/arm.py --suite-from /tmp/clone   # the test tiers' last runs read from that checkout

Measured in one process: M (CRBA), the bias C(theta, theta') theta' + D (RNEA), the position
Jacobian J, the whole set M + bias + J, C itself, and the whole closed-loop right-hand side of
panda-helix (law (36) with redundancy, its jvp for theta''_ref, law (37), forward dynamics), per
state over a batch of states. Pinocchio is called from Python state by state (pin.crba,
pin.rnea with zero acceleration, pin.computeFrameJacobian), so its times include the Python
binding's overhead; we report that as it is. Agreement of ours with Pinocchio is checked first.

Then, in the same run, the native floor of panda-helix (as bench/run.py's for paper-linear): its
whole closed-loop right-hand side in C99 (bench/native/panda_closed_loop.c, compiled now with gcc,
every number exported from the built scenario by bench/native_tree.py), checked against the JAX
vector field `ClosedLoop.__call__` at 10 states (5 along a run, 5 perturbed off it) to 1e-10, then
timed per call. Floor of a run = (13 num_steps + 3) RHS evaluations x the C cost of one. Measured
against it: a warm single run (`simulate`) and a warm batched sweep (`run_sweep`, the second call
of the same 16-case sweep; its first call's extra time is the compilation), per case.

Then issue 21's anchors and targets, in the same run: the program a user would write instead,
panda-helix's loop by hand in Python + NumPy + Pinocchio + SciPy DOP853
(bench/pinocchio_closed_loop.py), checked against the single run above (theta(t) and e(t) on its
output grid to 1e-8) and timed (its solve_ivp call alone, best of 3); `pathfollow run panda-helix`
as a user types it, in a new process (PATHFOLLOW_CACHE_DIR a fresh temporary folder: the empty
cache, twice, each fresh; then with the cache those runs filled: warm caches, twice), interleaved
with the Pinocchio solves; ratios to the Pinocchio + SciPy run and to the C floor, with the targets.

Last, how the compile grows with the joints and with the 6-D task: paper-linear (3), ur5-circle (6)
and weld-seam (7, tool orientation) built, simulated (first call and warm) and run as commands the
same way (`other_arms`).
"""

from __future__ import annotations

import os

os.environ.setdefault("EQX_ON_ERROR", "nan")  # as the command line: no host callbacks in compiled code

import sys
import tempfile
import time
from pathlib import Path

import jax  # noqa: E402
import jax.numpy as jnp
import numpy as np
import pinocchio as pin

import pathfollow
from pathfollow.robots import example_robot_data_file, panda
from pathfollow.scenario import build, load_scenario
from pathfollow.simulation import simulate
from pathfollow.sweep import run_sweep

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))
import native_tree  # noqa: E402
import pinocchio_closed_loop as by_hand  # noqa: E402
from run import (  # noqa: E402
    check_vector_fields,
    flat_state_at,
    flat_vector_field,
    flat_y0,
    machine,
    native_cost,
    native_library,
    native_params,
    rhs_count,
)

N = 4096
#: said in the header: BENCH_LOADED="..." (e.g. what else ran on the machine) is appended to "a shared machine"
LOADED = f": {os.environ['BENCH_LOADED']}" if os.environ.get("BENCH_LOADED") else ""
SCENARIO = "panda-helix"
#: the sweep: K_p (all three) x the start's offset along N(0) [m], 16 cases in one chunk
GRID = {"controller.kp": np.array([0.25, 0.5, 1.0, 2.0]), "initial.offset[0]": np.array([0.01, 0.02, 0.03, 0.04])}


def interleaved(fns: dict, rounds=10) -> dict:
    """Best time of each zero-argument callable over `rounds` rounds that call each once in turn
    (after one warm call each): the callables see the same load."""
    for f in fns.values():
        f()
    best = dict.fromkeys(fns, np.inf)
    for _ in range(rounds):
        for k, f in fns.items():
            t0 = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


def best_of(f, repeats=20):
    f()  # warm
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None):
    import argparse

    parser = argparse.ArgumentParser(description="The 7-joint benchmark; writes bench/RESULTS-arms.md.")
    parser.add_argument("--suite-from", type=Path, default=BENCH.parent, metavar="DIR",
                        help="the checkout whose last `make test` / `make test-long` runs are reported (default: this "
                             "one; a fresh clone's first run is issue 21's cold-cache measure)")
    args = parser.parse_args(argv)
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

    # the whole closed-loop right-hand side of panda-helix at states near its start, and its two halves
    started, load_before = time.perf_counter(), os.getloadavg()[0]
    built = build(*load_scenario(SCENARIO))
    loop, s0 = built.loop, built.state0
    states = jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x), (N, *jnp.shape(x))), s0)
    states = type(s0)(plant=type(s0.plant)(theta=states.plant.theta + 0.01 * qj / np.pi, dtheta=0.1 * vj),
                      s=states.s, u=states.u, frame=None, controller=None)
    t1 = jnp.asarray(1.0)

    def refs(y):
        k = loop.kinematics(y)
        return loop.controller.reference(t1, k.theta, k.dtheta, y.s, y.u, y.frame, loop.velocities(k, y))

    arm_c, zero6 = loop.controller.model, jnp.zeros(6)

    def polarized_pair(y, ref):  # as TreeArm.reference_torque: the two RNEA passes as one vmap over 2
        th, dth = y.plant.theta, y.plant.dtheta
        S, I = arm_c._spatial(th)
        h = jax.vmap(lambda x: arm_c._rnea_at(S, I, x, zero6))(jnp.stack([dth + ref, dth - ref]))
        return 0.25 * (h[0] - h[1])

    def polarized_two(y, ref):  # the same passes as two calls
        th, dth = y.plant.theta, y.plant.dtheta
        S, I = arm_c._spatial(th)
        return 0.25 * (arm_c._rnea_at(S, I, dth + ref, zero6) - arm_c._rnea_at(S, I, dth - ref, zero6))

    ref_batch = jax.jit(jax.vmap(refs))(states)
    law = jax.vmap(lambda y, r, d: loop.controller.law(y.plant.theta, y.plant.dtheta, r, d))
    tau_batch = jax.jit(law)(states, *ref_batch)
    parts = {  # jitted, vmapped over the N states; timed interleaved (best of 20 rounds), so under the same load
        "whole": (jax.jit(jax.vmap(lambda y: loop(t1, y))), (states,)),
        "refs": (jax.jit(jax.vmap(refs)), (states,)),
        "law": (jax.jit(law), (states, *ref_batch)),
        "plant": (jax.jit(jax.vmap(lambda y, u: loop.plant.vector_field(t1, y.plant, u))), (states, tau_batch)),
        "pair": (jax.jit(jax.vmap(polarized_pair)), (states, ref_batch[0])),
        "two": (jax.jit(jax.vmap(polarized_two)), (states, ref_batch[0])),
    }
    per = interleaved({k: (lambda f=f, a=a: jax.block_until_ready(f(*a))) for k, (f, a) in parts.items()}, rounds=20)
    per = {k: v / N for k, v in per.items()}
    rhs_jax = per["whole"]
    rows.append(("closed-loop RHS of panda-helix (36) + jvp + (37) + forward dynamics", rhs_jax, None))
    rows.append(("… stages 1–2 and θ̇_ref, θ̈_ref: FK, J, frame, s′, (36) with the pseudo-inverse, its jvp", per["refs"], None))
    rows.append(("… law (37) given θ̇_ref, θ̈_ref: M θ̈_ref (CRBA) + C θ̇_ref (2 RNEA) + D (RNEA)", per["law"], None))
    rows.append(("… the plant given the torque: M⁻¹ (u − C θ̇ − D) (CRBA, RNEA, solve)", per["plant"], None))
    rows.append(("… diagnostic: C θ̇_ref's two RNEA passes as one vmap over 2 (as `reference_torque`)", per["pair"], None))
    rows.append(("… diagnostic: the same two passes as two calls", per["two"], None))

    native = native_floor(built)
    native["user"] = user_anchor(native.pop("run"))
    others = other_arms()
    say("the light commands and the paper's sweep as commands ...")
    native["light"] = light_commands()
    native["help_imports"] = command_imports(["--help"])
    native["bad_input_imports"] = command_imports(BAD_INPUT)
    native["suite"] = suite_records(args.suite_from)
    native["suite_from"] = "this checkout" if args.suite_from.resolve() == BENCH.parent else f"`{args.suite_from}`"
    native["sweep"] = sweep_command()
    native["bench_wall"] = time.perf_counter() - started
    native["load"] = (load_before, os.getloadavg()[0])

    lines = [
        "# pathfollow benchmark: a 7-joint arm (Panda)",
        "",
        f"Written by `bench/arm.py` ({time.strftime('%Y-%m-%d %H:%M')}); every number below is from that one run. "
        f"Machine: {native['machine']['cpu']}, {native['machine']['cores']} cores, JAX on "
        f"{jax.devices()[0].platform}; 1-minute load average {native['load'][0]:.2f} at the start of the closed-loop "
        f"part, {native['load'][1]:.2f} at its end (a shared machine{LOADED}). pathfollow {pathfollow.__version__}, "
        f"jax {jax.__version__}, pin {pin.__version__}, gcc {native['gcc']}.",
        "",
        "## Dynamics per state, against Pinocchio",
        "",
        f"Ours: one `jax.jit` of `jax.vmap` over {N} states, best of 10. Pinocchio: its C++ called from Python "
        "state by state, best of 5 loops of 2000 (binding overhead included).",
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
              f"counterpart (its native counterpart is below). Its parts, each jitted and vmapped alone and timed "
              f"interleaved with the whole (best of 20 rounds): θ̇_ref and θ̈_ref {per['refs'] * 1e6:.1f} µs, "
              f"law (37) {per['law'] * 1e6:.1f} µs, "
              f"the plant {per['plant'] * 1e6:.1f} µs, together {(per['refs'] + per['law'] + per['plant']) * 1e6:.1f} µs "
              f"against {rhs_jax * 1e6:.1f} µs for the whole"
              + (" (compiled apart they add up to more than the whole: an indication of where its cost goes, not a "
                 "partition of it). " if per['refs'] + per['law'] + per['plant'] > rhs_jax else ". ") +
              f"The two RNEA passes of C θ̇_ref cost {per['pair'] * 1e6:.1f} µs written as one vmap over the pair and "
              f"{per['two'] * 1e6:.1f} µs as two calls.", ""]
    lines += native_report(native, rhs_jax)
    lines += user_report(native)
    lines += phases_report(native)
    lines += others_report(others, native)
    lines += sweep_report(native)
    lines += light_report(native)
    lines += suite_report(native)
    text = "\n".join(lines)
    (BENCH / "RESULTS-arms.md").write_text(text, encoding="utf-8")
    print(text)


# ---------------------------------------------------------------- panda-helix against native C


def say(*a):
    print(*a, file=sys.stderr, flush=True)


def timed_runs(built, n=3):
    """(the last result, the wall seconds of each of n `simulate` calls; the first traces and compiles)."""
    kw = built.simulate_kwargs()
    times = []
    for _ in range(n):
        start = time.perf_counter()
        result = simulate(built.loop, built.state0, **kw)
        times.append(time.perf_counter() - start)
    return result, times


def native_floor(built) -> dict:
    """The C closed loop: compiled, checked against the JAX vector field, timed; a warm single run
    and a warm 16-case sweep of panda-helix against its floor."""
    import subprocess

    gcc = subprocess.run(["gcc", "-dumpfullversion"], capture_output=True, text=True).stdout.strip()
    say("single run of panda-helix (first call + 2 warm) ...")
    result, times = timed_runs(built)
    assert result.status == "done", result.reason
    warm = min(times[1:])  # a shared machine: the least disturbed call
    steps = int(result.stats["num_steps"])

    say("native closed loop: compile, check, time ...")
    with tempfile.TemporaryDirectory() as tmp:
        lib = native_tree.tree_library(Path(tmp), built.loop.n)
        params = native_tree.tree_params(built.loop)
        native_tree.check_params(lib, params)
        f_jax = jax.jit(flat_vector_field(built))
        rng = np.random.default_rng(0)
        states = []
        for i in np.linspace(0, len(result.t) - 1, 5).astype(int):
            y = flat_state_at(result, i)
            states += [(float(result.t[i]), y), (float(result.t[i]) + 1.3, native_tree.perturbed(y, rng, built.loop.n))]
        agree = native_tree.compare(lib, params, f_jax, states)
        if not agree < native_tree.RHS_REL:
            raise SystemExit(f"bench/arm.py: the native closed loop DISAGREES with the JAX vector field: max |Δf| / max |f| "
                             f"= {agree:.2e} over {len(states)} states (required < {native_tree.RHS_REL:g}); nothing written")
        c_call = native_tree.native_cost(lib, params, flat_y0(built))
    one_state = one_state_cost(built)

    say(f"sweep of {SCENARIO}: {'x'.join(str(len(v)) for v in GRID.values())} cases, 3 times (the first compiles) ...")
    n_cases = int(np.prod([len(v) for v in GRID.values()]))
    walls = []
    for _ in range(3):
        start, cpu = time.perf_counter(), time.process_time()
        table = run_sweep(SCENARIO, GRID, chunk_size=n_cases)
        walls.append((time.perf_counter() - start, time.process_time() - cpu))
    done = table["status"] == "done"
    if not done.all():
        raise SystemExit(f"bench/arm.py: sweep cases did not finish 'done': {sorted(set(table['status']))}")
    wall, cpu = min(walls[1:])  # the faster warm call (a shared machine)
    run = dict(t=np.asarray(result.t), theta=np.asarray(result.states.plant.theta), e=np.asarray(result.signals.e),
               theta0=np.asarray(built.state0.plant.theta), status=result.status, steps=steps)
    return dict(machine=machine(), gcc=gcc, first_s=times[0], warm_s=warm, warm_all=times[1:], steps=steps, run=run,
                agree=agree, n_states=len(states), c_call=c_call, one_state=one_state,
                batch_state=batch_cost(built, n_cases), n_cases=n_cases, sweep_first_s=walls[0][0],
                sweep_s=wall, sweep_cpu_s=cpu, sweep_warm=[w for w, _ in walls[1:]],
                cases=[{k: table[k][i] for k in (*GRID, "status", "num_steps", "num_rejected_steps")} for i in range(n_cases)])


def one_state_cost(built, n=2000, repeats=5) -> float:
    """Seconds per JAX vector-field evaluation on one state inside compiled code: a jitted
    fori_loop of n evaluations, each on the last one's state moved a little (best of `repeats`)."""
    f = flat_vector_field(built)
    step = jax.jit(lambda y: jax.lax.fori_loop(0, n, lambda i, y: y + 1e-9 * f(1.0 + 1e-3 * i, y), y))
    y0 = jnp.asarray(flat_y0(built))
    return best_of(lambda: jax.block_until_ready(step(y0)), repeats) / n


def batch_cost(built, n_batch, n=200, repeats=10) -> float:
    """Seconds per state of the JAX vector field vmapped over n_batch states (the sweep's batch)
    inside compiled code: a jitted fori_loop of n vmapped evaluations (best of `repeats`)."""
    f = jax.vmap(flat_vector_field(built), in_axes=(None, 0))
    step = jax.jit(lambda y: jax.lax.fori_loop(0, n, lambda i, y: y + 1e-9 * f(1.0 + 1e-3 * i, y), y))
    ys = jnp.asarray(native_tree.perturbed(np.broadcast_to(flat_y0(built), (n_batch, flat_y0(built).size)),
                                           np.random.default_rng(2), built.loop.n, 0.1))
    return best_of(lambda: jax.block_until_ready(step(ys)), repeats) / n / n_batch


def _ms(s):
    v = 1e3 * s
    return f"{v:.0f}" if v >= 100 else f"{v:.1f}" if v >= 10 else f"{v:.2f}"


def native_report(f: dict, rhs_jax: float) -> list[str]:
    c = f["c_call"]
    steps = np.array([case["num_steps"] for case in f["cases"]], dtype=float)
    floors = c * rhs_count(steps)
    per_case = f["sweep_s"] / f["n_cases"]
    ratios = per_case / floors
    single_floor = c * rhs_count(f["steps"])
    keys = list(GRID)
    out = [
        f"## {SCENARIO}: the whole closed loop against a native floor",
        "",
        "The native floor: the closed-loop right-hand side in C99 (bench/native/panda_closed_loop.c: tree FK and J, "
        "the helix's Frenet frame, (36) with the damped pseudo-inverse and the joint-limits null space, θ̈_ref by one "
        "complex step, (37) with M by CRBA, C θ̇_ref by two polarized RNEA passes and D, the plant's M⁻¹ by Cholesky), "
        f"compiled now with `gcc {' '.join(native_tree.C_FLAGS)} -DNJ=7`, its numbers exported from the built scenario "
        "(bench/native_tree.py). Floor of a run = (13 num_steps + 3) RHS evaluations (diffrax's Dopri8) × the C "
        "cost of one, on one core.",
        "",
        f"- Agreement: C vs the JAX vector field `ClosedLoop.__call__` at {f['n_states']} states (5 along the single run "
        f"below, 5 perturbed off it), max |Δf| / max |f| = {f['agree']:.1e} (required < {native_tree.RHS_REL:g}).",
        f"- Cost per RHS evaluation: C {c * 1e6:.2f} µs (one state, best of 5 loops of 200 000 calls); JAX jit + vmap "
        f"over {N} states {rhs_jax * 1e6:.2f} µs per state (above): JAX / C = {rhs_jax / c:.1f}×; JAX on one state "
        f"inside compiled code (a jitted `fori_loop` of 2000 evaluations) {f['one_state'] * 1e6:.1f} µs: "
        f"{f['one_state'] / c:.0f}× C; vmapped over {f['n_cases']} states (the sweep's batch) inside compiled code "
        f"{f['batch_state'] * 1e6:.1f} µs per state: {f['batch_state'] / c:.1f}× C.",
        f"- Single run, warm (`simulate`, the faster of {len(f['warm_all'])} calls after the first: "
        f"{', '.join(f'{w:.2f}' for w in f['warm_all'])} s): {f['warm_s']:.2f} s for "
        f"{f['steps']} steps; floor {_ms(single_floor)} ms ({rhs_count(f['steps']):.0f} RHS); ours / floor = "
        f"{f['warm_s'] / single_floor:.0f}×. First call (compilation included) {f['first_s']:.1f} s.",
        f"- Sweep (`run_sweep`, {f['n_cases']} cases in one chunk, metrics only, output every "
        f"{built_output_dt()} s), warm (the faster of the 2nd and 3rd calls: "
        f"{', '.join(f'{w:.1f}' for w in f['sweep_warm'])} s): {f['sweep_s']:.1f} s wall "
        f"(CPU/wall {f['sweep_cpu_s'] / f['sweep_s']:.2f}), "
        f"{_ms(per_case)} ms per case; its first call {f['sweep_first_s']:.1f} s, so compilation ≈ "
        f"{f['sweep_first_s'] - f['sweep_s']:.1f} s. Ours / floor per case {ratios.min():.1f}–{ratios.max():.1f}× "
        f"(mean floor: {per_case / floors.mean():.1f}×). The cases run vmapped in one while loop, which steps until "
        f"the longest case ({steps.max():.0f} steps) ends: against that case's floor, {per_case / (c * rhs_count(steps.max())):.1f}×.",
        "",
        f"| case | {' | '.join(keys)} | status | steps (rejected) | ours per case [ms] | floor [ms] | ours / floor |",
        "|---:|" + "---:|" * len(keys) + "---|---:|---:|---:|---:|",
    ]
    for i, case in enumerate(f["cases"]):
        out.append(f"| {i} | " + " | ".join(f"{float(case[k]):g}" for k in keys)
                   + f" | {case['status']} | {int(case['num_steps'])} ({int(case['num_rejected_steps'])}) | {_ms(per_case)} "
                   f"| {_ms(floors[i])} | {ratios[i]:.1f}× |")
    b = f["batch_state"]
    share = b * rhs_count(steps.max()) / per_case
    out += [
        "",
        "Ours per case is the sweep's wall time over its cases (one vmapped solve: they share it).",
        "",
        "### What bounds it",
        "",
        f"- **Batched.** Vmapped over the sweep's {f['n_cases']} states, one JAX evaluation of the vector field costs "
        f"{b * 1e6:.1f} µs per state against {c * 1e6:.2f} µs in C ({b / c:.1f}×; over {N} states "
        f"{rhs_jax * 1e6:.1f} µs, {rhs_jax / c:.1f}×). At the longest case's {rhs_count(steps.max()):.0f} evaluations "
        f"(the vmapped loop runs them for every case) that is {_ms(b * rhs_count(steps.max()))} ms per case, "
        + (f"{100 * share:.0f}% of the {_ms(per_case)} ms measured; the other {100 * (1 - share):.0f}% is outside the "
           "vector field (the solver's own work per step, the events, the output and metrics) — not broken down here. "
           if share <= 1 else
           f"more than the {_ms(per_case)} ms the whole sweep took per case "
           f"({per_case / rhs_count(steps.max()) * 1e6:.1f} µs per evaluation, solver and output included): timed "
           "alone at this small batch the vector field costs more than inside the solve, so this run cannot split "
           "the sweep's cost between the vector field and the rest; the evaluations are most of it. ")
        + f"The sweep ran on about one core (CPU/wall {f['sweep_cpu_s'] / f['sweep_s']:.2f}), like the floor.",
        f"- **Single run.** {f['warm_s']:.2f} s for {rhs_count(f['steps']):.0f} evaluations is "
        f"{f['warm_s'] / rhs_count(f['steps']) * 1e6:.0f} µs per evaluation, solver included. The vector field alone on "
        f"one state costs {f['one_state'] * 1e6:.1f} µs inside compiled code ({f['one_state'] / rhs_jax:.1f}× its vmapped "
        f"per-state cost, {f['one_state'] / c:.0f}× C), so the evaluations are "
        f"{100 * f['one_state'] * rhs_count(f['steps']) / f['warm_s']:.0f}% of the warm run; the rest is the solver's work "
        "per step, the events and the output on one state (not broken down here).",
        "",
    ]
    return out


# ---------------------------------------------------------------- issue 21: the user's program and the command


def pathfollow_command(cache: Path, out: Path, scenario: str = SCENARIO) -> tuple[float, float]:
    """`pathfollow run SCENARIO --out OUT` as a user types it, in a new process with
    PATHFOLLOW_CACHE_DIR=cache and none of this process's JAX/XLA settings: (wall, CPU) seconds,
    measured from here (the process's start, imports, build, compile or cache load, solve, files)."""
    import resource
    import subprocess

    env = _env(cache)
    head = _console_script()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run([*head, "run", scenario, "--out", str(out)], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"bench/arm.py: `pathfollow run {scenario}` failed ({done.returncode}): {done.stderr[-2000:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def user_anchor(run: dict) -> dict:
    """The Pinocchio + SciPy loop checked against pathfollow's single run `run` (theta0, theta(t),
    e(t) to by_hand.AGREE), then timed interleaved with `pathfollow run` in new processes: the
    empty cache (each time a fresh folder), then warm caches (the folder the first one filled)."""
    say("Pinocchio + SciPy by hand: check against the single run ...")
    loop = by_hand.Loop(by_hand.numbers())
    y0 = loop.y0()
    first = by_hand.solve(loop, y0)
    diff = by_hand.compare(first, run)
    if not max(diff["theta"], diff["e"]) < by_hand.AGREE:
        raise SystemExit(f"bench/arm.py: the Pinocchio + SciPy loop DISAGREES with pathfollow's run: {diff} "
                         f"(required < {by_hand.AGREE:g}); nothing written")
    pin_walls, empty, warm = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for k, kind in enumerate(["empty", "warm", "empty", "warm"]):
            say(f"`pathfollow run {SCENARIO}` in a new process, {kind} cache; then the Pinocchio + SciPy solve ...")
            cache = tmp / (f"cache{k}" if kind == "empty" else "cache0")
            (empty if kind == "empty" else warm).append(pathfollow_command(cache, tmp / f"out{k}"))
            pin_walls.append(by_hand.solve(loop, y0)["wall"])
        say(f"where the time of `pathfollow run {SCENARIO}` goes: a new process with an empty cache, then warm ...")
        phases = [process_phases(tmp / "cache-phases", tmp / f"phases{k}") for k in range(2)]
    return dict(phases=phases,
                diff=diff, nfev=first["nfev"], n_times=len(first["t"]), pin_walls=pin_walls[:3], pin_s=min(pin_walls[:3]), empty=empty,
                warm=warm, empty_s=min(w for w, _ in empty), warm_s=min(w for w, _ in warm))


def _console_script() -> list[str]:
    """How a user starts the command: this environment's `pathfollow` console script (else
    `python -m pathfollow`)."""
    import shutil

    script = shutil.which("pathfollow", path=str(Path(sys.executable).parent))
    return [script] if script else [sys.executable, "-m", "pathfollow"]


def _env(cache: Path | None) -> dict:
    """A new process's environment: none of this process's JAX/XLA/pathfollow settings, this
    checkout's pathfollow first on the path, PATHFOLLOW_CACHE_DIR=cache (None: the variable unset)."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("JAX_", "XLA_", "PATHFOLLOW_")) and k != "EQX_ON_ERROR"}
    if cache is not None:
        env["PATHFOLLOW_CACHE_DIR"] = str(cache)
    src = str(BENCH.parent / "src")
    env["PYTHONPATH"] = os.pathsep.join([src, *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    return env


def process_phases(cache: Path, out: Path, command: tuple = ("run", SCENARIO)) -> dict:
    """`pathfollow COMMAND... --out OUT` in a new process by bench/process_phases.py: where its
    time goes (imports, build, simulate and JAX's trace / lower / compile / load within each, files)."""
    import json
    import subprocess

    record = out.with_suffix(".json")
    start = time.perf_counter()
    done = subprocess.run([sys.executable, str(BENCH / "process_phases.py"), str(record), *command, "--out", str(out)],
                          env=_env(cache), capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0 or not record.exists():
        raise SystemExit(f"bench/arm.py: bench/process_phases.py failed ({done.returncode}): {done.stderr[-2000:]}")
    return dict(json.loads(record.read_text()), wall_s=wall)


#: the commands that need no JAX, and a bad-input error (issue 21: each <= 0.5 s)
LIGHT_COMMANDS = (("`pathfollow --help`", ["--help"], 0), ("`pathfollow scenarios`", ["scenarios"], 0),
                  ("a bad-input error (`run paper-linear --set controller.kp=fast`)",
                   ["run", "paper-linear", "--set", "controller.kp=fast", "--out", "{tmp}/bad"], 2))


def light_commands(repeats: int = 5) -> list[dict]:
    """Wall time of each of LIGHT_COMMANDS in a new process (the console script), best of `repeats`,
    its exit code checked."""
    import subprocess

    head = _console_script()
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, args, code in LIGHT_COMMANDS:
            walls = []
            for _ in range(repeats):
                start = time.perf_counter()
                done = subprocess.run([*head, *(a.format(tmp=tmp) for a in args)], env=_env(None), capture_output=True,
                                      text=True)
                walls.append(time.perf_counter() - start)
                if done.returncode != code:
                    raise SystemExit(f"bench/arm.py: {label} exited {done.returncode}, not {code}: {done.stderr[-500:]}")
            out.append(dict(label=label, walls=walls, best=min(walls)))
    return out


#: the modules whose import time `command_imports` reports (cumulative, as `python -X importtime` says)
IMPORT_MODULES = ("typer", "rich.console", "pydantic", "pathfollow.scenario", "pathfollow.scenario._schema",
                  "pathfollow.cli._main")
#: the bad-input command of LIGHT_COMMANDS, whose imports are reported too
BAD_INPUT = LIGHT_COMMANDS[2][1]


def command_imports(args: list[str], repeats: int = 5) -> dict:
    """Where a light command's time goes: the interpreter's own start (`python -c pass`, best of
    `repeats`) and, from `python -X importtime -m pathfollow ARGS` (the run whose imports took least),
    the cumulative import time of each of IMPORT_MODULES that it imports [s], and of all its imports."""
    import re
    import subprocess

    def bare():
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], env=_env(None), check=True)
        return time.perf_counter() - start

    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            done = subprocess.run([sys.executable, "-X", "importtime", "-m", "pathfollow",
                                   *(a.format(tmp=tmp) for a in args)], env=_env(None), capture_output=True, text=True)
            cumulative, total = {}, 0.0
            for line in done.stderr.splitlines():  # "import time: self [us] | cumulative | package"
                m = re.match(r"import time:\s+\d+ \|\s+(\d+) \|( *)(\S+)$", line)
                if m and m.group(3) in IMPORT_MODULES:
                    cumulative.setdefault(m.group(3), int(m.group(1)) * 1e-6)  # the first: where it was imported
                if m and m.group(2) == " ":  # a top-level import (one space after the bar)
                    total += int(m.group(1)) * 1e-6
            runs.append(dict(modules=cumulative, total_s=total))
    return dict(start_s=min(bare() for _ in range(repeats)), **min(runs, key=lambda r: r["total_s"]))


#: issue 21's sweep of the paper's RTR as a user types it
SWEEP_CASES = 1024
SWEEP_GRID = f"controller.kp=0.02:0.1:{SWEEP_CASES}"


def sweep_command() -> dict:
    """`pathfollow sweep paper-linear --grid SWEEP_GRID` in a new process, first with an empty
    cache, then with the one it filled (wall from here), against the C floor of the paper's closed
    loop (bench/native/closed_loop.c) at the cases' own RHS counts (metrics.parquet's num_steps)."""
    import subprocess

    import pyarrow.parquet as pq

    head = _console_script()
    built = build(*load_scenario("paper-linear"))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        lib, params = native_library(tmp), native_params(built)
        result = simulate(built.loop, built.state0, **built.simulate_kwargs())
        check = check_vector_fields(lib, params, built, result)["native"]
        if not check < 1e-10:
            raise SystemExit(f"bench/arm.py: the paper's C closed loop disagrees with the JAX vector field ({check:.1e})")
        c_call = native_cost(lib, params, flat_y0(built))
        walls = []
        for k in range(2):
            say(f"`pathfollow sweep paper-linear --grid {SWEEP_GRID}`, {'empty' if k == 0 else 'warm'} cache ...")
            start = time.perf_counter()
            done = subprocess.run([*head, "sweep", "paper-linear", "--grid", SWEEP_GRID, "--out", str(tmp / f"sweep{k}")],
                                  env=_env(tmp / "cache"), capture_output=True, text=True)
            walls.append(time.perf_counter() - start)
            if done.returncode != 0:
                raise SystemExit(f"bench/arm.py: the sweep command failed ({done.returncode}): {done.stderr[-2000:]}")
        table = pq.read_table(tmp / "sweep1" / "metrics.parquet").to_pydict()
        say("the same sweep once more, warm, with where its time goes ...")
        phases = process_phases(tmp / "cache", tmp / "sweep2", ("sweep", "paper-linear", "--grid", SWEEP_GRID))
    steps = np.asarray(table["num_steps"], dtype=float)
    if not all(s == "done" for s in table["status"]) or len(steps) != SWEEP_CASES:
        raise SystemExit(f"bench/arm.py: the sweep's cases did not all finish: {sorted(set(table['status']))}")
    floor = float(np.sum(rhs_count(steps)) * c_call)
    return dict(phases=phases, empty_s=walls[0], warm_s=walls[1], floor_s=floor, c_call=c_call, check=check, mean_steps=steps.mean(),
                max_steps=steps.max())


def user_report(f: dict) -> list[str]:
    u, c = f["user"], f["c_call"]
    floor = c * rhs_count(f["steps"])
    pin_s, d = u["pin_s"], u["diff"]
    compile_s = f["first_s"] - f["warm_s"]
    yes = lambda ok: "**met**" if ok else "missed"  # noqa: E731
    pairs = lambda runs: ", ".join(f"{w:.1f} s wall / {cpu:.1f} s CPU" for w, cpu in runs)  # noqa: E731
    rows = [
        ("`pathfollow run panda-helix`, new process, warm caches", u["warm_s"], pin_s, "≤ 1× Pinocchio + SciPy (goal 0.2×)",
         u["warm_s"] / pin_s <= 1.0),
        ("`pathfollow run panda-helix`, new process, empty cache", u["empty_s"], pin_s, "≤ 4× Pinocchio + SciPy (goal 1×)",
         u["empty_s"] / pin_s <= 4.0),
        ("compiled single run (`simulate`, warm, same process)", f["warm_s"], pin_s, "≤ 5× the C floor",
         f["warm_s"] / floor <= 5.0),
        ("compile time of the 7-joint loop (first `simulate` − warm)", compile_s, None, "≤ 10 s on 2 cores",
         compile_s <= 10.0),
        ("Pinocchio + SciPy by hand (its `solve_ivp` alone)", pin_s, pin_s, "(the anchor)", None),
    ]
    out = [
        f"## {SCENARIO}: issue 21's targets, against the program a user would write instead",
        "",
        "The anchor: bench/pinocchio_closed_loop.py, panda-helix's closed loop written by hand in Python + NumPy + "
        f"Pinocchio {pin.__version__} (the same URDF, fingers locked, tool point; p, J, J̇ by "
        "`computeJointJacobiansTimeVariation`, M by `crba`, C θ̇_ref by `computeCoriolisMatrix`, D by "
        "`computeGeneralizedGravity`, the plant by `aba`; θ̈_ref by one complex step of θ̇_ref through p + ih Jθ̇, "
        "J + ih J̇) integrated by SciPy's `solve_ivp(method=\"DOP853\", rtol=atol=1e-10)` on the scenario's output "
        "grid; every number from the scenario file; its time is its `solve_ivp` call alone (best of 3).",
        "",
        f"- Agreement with pathfollow's single run above (`simulate`, {f['steps']} steps of Dopri8), on its "
        f"{u['n_times']} output times: max |Δθ(0)| = {d['theta0']:.1e} rad, max |Δθ(t)| = {d['theta']:.1e} rad, "
        f"max |Δe(t)| = {d['e']:.1e} m (required < {by_hand.AGREE:g}).",
        f"- Pinocchio + SciPy: {', '.join(f'{w:.2f}' for w in u['pin_walls'])} s → {pin_s:.2f} s for {u['nfev']} RHS "
        f"evaluations ({pin_s / u['nfev'] * 1e6:.0f} µs each, Python included; C {c * 1e6:.2f} µs), "
        f"{pin_s / floor:.0f}× the C floor ({_ms(floor)} ms at pathfollow's {rhs_count(f['steps']):.0f} RHS).",
        f"- `pathfollow run {SCENARIO} --out DIR` in a new process (the console script, PATHFOLLOW_CACHE_DIR a "
        f"temporary folder; wall from the parent: start, imports, build, compile or cache load, solve, the files "
        f"and view.html), interleaved with the Pinocchio solves: empty cache (a fresh folder each) {pairs(u['empty'])}; "
        f"warm caches (the folder the first filled) {pairs(u['warm'])}.",
        "",
        "| run | time [s] | / Pinocchio + SciPy | / C floor | issue 21's target | |",
        "|---|---:|---:|---:|---|---|",
    ]
    for name, t, ref, target, ok in rows:
        rel = "" if ref is None else f"{t / ref:.2f}×"
        vs_floor = "" if ref is None else f"{t / floor:.0f}×"
        out.append(f"| {name} | {t:.2f} | {rel} | {vs_floor} | {target} | {'' if ok is None else yes(ok)} |")
    out += [
        f"| C floor ((13 steps + 3) RHS × {c * 1e6:.2f} µs) | {floor:.3f} | {floor / pin_s:.3f}× | 1× | | |",
        "",
        "The compile time is the in-process first `simulate` call less a warm one (tracing, XLA compile; no "
        "persistent cache in this process). The empty-cache command pays it and the process's imports; the warm one "
        "loads the traced and compiled solve from the cache folder.",
        "",
    ]
    return out


def phases_report(f: dict) -> list[str]:
    """Where a new process's `pathfollow run` spends its time (bench/process_phases.py), with the
    bounds it sets on issue 21's two new-process targets."""
    u = f["user"]
    empty, warm = u["phases"]
    pin_s = u["pin_s"]

    def jax_part(r, phase, key):
        return r["jax"][phase][key]

    def run_part(r):  # the simulation less JAX's trace / lower / compile / load in it
        return r["phases"]["simulate"] - sum(r["jax"]["simulate"].values())

    rows = [("imports: the command's (typer, rich) and the modules it needs (JAX, diffrax, equinox, pathfollow)",
             lambda r: r["imports_s"]),
            ("build: the arm, the frame, the start's IK and check", lambda r: r["phases"]["build"]),
            ("… of it JAX: trace + lower + XLA compile + load from the cache",
             lambda r: sum(r["jax"]["build"].values())),
            ("simulate", lambda r: r["phases"]["simulate"]),
            ("… of it JAX tracing", lambda r: jax_part(r, "simulate", "trace")),
            ("… of it lowering to MLIR (the exported programs' call included)", lambda r: jax_part(r, "simulate", "lower")),
            ("… of it XLA compile", lambda r: jax_part(r, "simulate", "compile")),
            ("… of it loading compiled programs from the persistent cache", lambda r: jax_part(r, "simulate", "load")),
            ("… the rest: the solve running, the frame's preparation, the rows", run_part),
            ("files: trajectory.csv, summary.json, scenario.toml, view.html", lambda r: r["phases"]["files"]),
            ("other: the summary, the report", lambda r: r["phases"]["other"]),
            ("in the process, in all", lambda r: r["total_s"]),
            ("the process's wall from its parent (interpreter start and exit included)", lambda r: r["wall_s"])]
    out = [
        "## Where a new process's time goes, and what bounds the two new-process targets",
        "",
        f"`pathfollow run {SCENARIO}` run by bench/process_phases.py in a new process (the command itself, with timers "
        "around `scenario.build`, `Built.simulate` and `io.write_run`, the modules it imports lazily imported before "
        "it starts, and JAX's own "
        "monitoring events summed per phase: tracing, lowering to MLIR, XLA compile, loading a compiled program from "
        "the persistent cache), first with an empty cache folder, then with the folder it filled.",
        "",
        "| part | empty cache [s] | warm caches [s] |",
        "|---|---:|---:|",
    ]
    out += [f"| {name} | {get(empty):.2f} | {get(warm):.2f} |" for name, get in rows]
    compile_s = sum(r["compile"] for r in empty["jax"].values())
    trace_s = sum(r["trace"] for r in empty["jax"].values())
    fixed = warm["imports_s"] + jax_part(warm, "simulate", "load") + run_part(warm)
    out += [
        "",
        f"- **Warm caches** (target ≤ 1× the Pinocchio + SciPy solve, {pin_s:.2f} s): nothing is traced or compiled "
        f"(JAX tracing {sum(jax_part(warm, p, 'trace') for p in warm['jax']):.2f} s in all). What is left of the "
        f"{warm['wall_s']:.2f} s: the imports ({warm['imports_s']:.2f} s: "
        f"JAX, diffrax, equinox), loading the compiled solve from the persistent cache "
        f"({jax_part(warm, 'simulate', 'load'):.2f} s: XLA deserializing the executable), and the simulation's own run "
        f"({run_part(warm):.2f} s, the solve itself {f['warm_s']:.2f} s warm in-process). These three alone are "
        f"{fixed:.2f} s = {fixed / pin_s:.2f}× the anchor: the bound, with the build, the files and the rest at zero, "
        "is set by the imports, the executable's size and the solve's speed (the single run's bound, above).",
        f"- **Empty cache** (target ≤ 4× the anchor, {4 * pin_s:.1f} s): JAX traces for {trace_s:.1f} s and XLA "
        f"compiles for {compile_s:.1f} s of the {empty['wall_s']:.1f} s (the solve's program: "
        f"{jax_part(empty, 'simulate', 'trace'):.1f} s of tracing, {jax_part(empty, 'simulate', 'compile'):.1f} s of "
        f"compiling; lowering {sum(jax_part(empty, p, 'lower') for p in empty['jax']):.1f} s in all): tracing and "
        f"compiling alone are {(trace_s + compile_s) / pin_s:.1f}× the anchor. The bound is the trace and compile of "
        "the solve's program (the compile target, below: both grow with the joints and the task).",
        "",
    ]
    return out


def light_report(f: dict) -> list[str]:
    rows = f["light"]
    out = ["## Commands that need no JAX, and a bad-input error", "",
           "Each in a new process (the console script), best of 5; issue 21's target: ≤ 0.5 s.", "",
           "| command | best [s] | all [s] | ≤ 0.5 s |", "|---|---:|---|---|"]
    for r in rows:
        out.append(f"| {r['label']} | {r['best']:.2f} | {', '.join(f'{w:.2f}' for w in r['walls'])} | "
                   f"{'**met**' if r['best'] <= 0.5 else 'missed'} |")
    h, bad = f["help_imports"], f["bad_input_imports"]
    m, mb = h["modules"], bad["modules"]
    schema = mb.get("pathfollow.scenario._schema", 0)
    out += ["", f"Where the time goes, by `python -X importtime -m pathfollow ...` (cumulative; the run whose imports "
            f"took least of 5), after the interpreter's own start (`python -c pass`: {h['start_s']:.2f} s):",
            "",
            f"- `--help`: imports {h['total_s']:.2f} s in all: the command line (`pathfollow.cli._main`) "
            f"{m.get('pathfollow.cli._main', 0):.2f} s, of which typer {m.get('typer', 0):.2f} s, rich's console "
            f"{m.get('rich.console', 0):.2f} s and pathfollow.scenario {m.get('pathfollow.scenario', 0):.2f} s (the "
            "sweepable keys the --grid help lists; the scenario schema "
            f"{'not imported' if 'pathfollow.scenario._schema' not in m else 'imported too'}).",
            f"- the bad-input error: imports {bad['total_s']:.2f} s in all, of which the scenario schema "
            f"(`pathfollow.scenario._schema`, pydantic models built at import) {schema:.2f} s and pydantic itself "
            f"{mb.get('pydantic', 0):.2f} s (imported first by "
            f"{'typer, which coerces its parameters with pydantic since 0.29' if mb.get('pydantic', 0) else 'the schema'}"
            "). What bounds it: a scenario is validated by its pydantic schema, so an error in one needs both."]
    return [*out, ""]


def suite_records(checkout: Path) -> dict:
    """The last whole run of each test tier in `checkout`, as tests/conftest.py records it in
    pytest's cache (`make test`, `make test-long`): {} where none was run there."""
    import json

    folder = checkout / ".pytest_cache" / "v" / "pathfollow" / "suite"  # pytest's cache, key conftest's SUITE_KEY
    return {path.name: json.loads(path.read_text()) for path in sorted(folder.glob("*"))}


def suite_report(f: dict) -> list[str]:
    """Issue 21's test-suite target: the last recorded run of each tier, with where its time went."""
    out = ["## The test suite", "",
           "Issue 21's target: `make test` ≤ 4 minutes on 2 cores from a cold compile cache (and `.ci/run` ≤ 8). The "
           f"last whole run of each tier in {f.get('suite_from', 'this checkout')}, as tests/conftest.py records it "
           "(not timed by this bench: the suite takes longer than the bench itself; a fresh clone's first `.ci/run` is "
           "the cold-cache measure):", ""]
    records = f.get("suite") or {}
    if not records:
        return [*out, "No whole run of a tier is recorded there (run `make test` before `make bench`).", ""]
    out += ["| tier | when | tests | wall [min] | XLA compile [s] | tracing [s] | lowering [s] | loads [s] | "
            "JAX's share of the workers' time | ≤ 4 min |", "|---|---|---|---:|---:|---:|---:|---:|---:|---|"]
    for tier, r in records.items():
        jax_s = r["compile_s"] + r["trace_s"] + r["lower_s"] + r["load_s"]
        counts = ", ".join(f"{r[k]} {k}" for k in ("passed", "failed", "error", "skipped") if r.get(k))
        target = ("**met**" if r["session_s"] <= 240 else "missed") if tier == "test" else "-"
        out.append(f"| `make {tier}` | {r['date']} | {counts} | {r['session_s'] / 60:.1f} | {r['compile_s']:.0f} | "
                   f"{r['trace_s']:.0f} | {r['lower_s']:.0f} | {r['load_s']:.0f} | "
                   f"{jax_s / r['processes_wall_s']:.0%} | {target} |")
    if set(records) == {"test", "test-long"}:
        both = sum(r["session_s"] for r in records.values())
        out += ["", f"`.ci/run` runs both tiers: {both / 60:.1f} minutes of tests together, its install apart (target ≤ 8: "
                f"{'**met**' if both <= 480 else 'missed'})."]
    out += ["", "What bounds it: the share above is JAX tracing and XLA compiling the suite's distinct programs (a "
            "cold cache compiles each once); the tests' own numerics are the rest. Fewer or smaller distinct programs "
            "are the lever, not fewer checks.", ""]
    return out


def sweep_report(f: dict) -> list[str]:
    w = f["sweep"]
    ratio = w["warm_s"] / w["floor_s"]
    p = w["phases"]
    jax_s = {k: sum(part[k] for part in p["jax"].values()) for k in ("trace", "lower", "compile", "load")}
    rest = p["total_s"] - p["imports_s"] - sum(jax_s.values())
    return [
        f"## The paper's RTR as the user runs it: `pathfollow sweep paper-linear --grid {SWEEP_GRID}`",
        "",
        f"The whole command in a new process ({SWEEP_CASES} cases, metrics.parquet written), first with an empty cache "
        f"({w['empty_s']:.1f} s), then with the cache it filled: **{w['warm_s']:.2f} s**. The C floor at the cases' own "
        f"RHS counts (bench/native/closed_loop.c, {w['c_call'] * 1e6:.3f} µs per RHS evaluation, agreeing with the "
        f"JAX vector field to {w['check']:.1e}; mean {w['mean_steps']:.0f} steps, longest {w['max_steps']:.0f}): "
        f"{w['floor_s']:.2f} s. Ours / floor = **{ratio:.1f}×** (issue 21's target ≤ 3×: "
        f"{'**met**' if ratio <= 3 else 'missed'}). The in-process batch alone is in bench/RESULTS.md (`run_sweep`, "
        "3.1–3.4× the floor there).",
        "",
        f"Where the warm command's time goes (a third run, by bench/process_phases.py: {p['wall_s']:.2f} s): the "
        f"imports {p['imports_s']:.2f} s; JAX's tracing {jax_s['trace']:.2f} s, lowering {jax_s['lower']:.2f} s, XLA "
        f"compile {jax_s['compile']:.2f} s and loading compiled programs {jax_s['load']:.2f} s; the rest "
        f"{rest:.2f} s (the {SWEEP_CASES} cases running in chunks, the template's build, metrics.parquet). The "
        f"imports and the program loads alone are {(p['imports_s'] + jax_s['load']) / w['floor_s']:.1f}× the floor: "
        "with the batch at its in-process cost the command cannot reach 3× while those stay.",
        "",
    ]


# ---------------------------------------------------------------- the other arms: compile time against joints

#: (scenario, what it is) measured beside panda-helix: how the compile grows from 3 to 7 joints, and
#: the 6-D task
OTHERS = (("paper-linear", "the paper's RTR, 3 joints, 3-D task"), ("ur5-circle", "UR5 (URDF), 6 joints, 3-D task"),
          ("weld-seam", "Panda, 7 joints, 6-D task (tool orientation), trapezoidal s_d"))


def other_arms() -> list[dict]:
    """For each of OTHERS: the in-process first `simulate` (trace + XLA compile, no persistent
    cache) and the faster of two warm ones, then `pathfollow run` in a new process with an empty
    and with a warm cache. No hand-written anchor here: bench/pinocchio_closed_loop.py models
    panda-helix's loop only."""
    out = []
    for name, what in OTHERS:
        say(f"{name}: build, first simulate, 2 warm; then `pathfollow run {name}` with an empty and a warm cache ...")
        start = time.perf_counter()
        built = build(*load_scenario(name))
        build_s = time.perf_counter() - start
        result, times = timed_runs(built)
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            empty = pathfollow_command(tmp / "cache", tmp / "out0", name)
            warm = pathfollow_command(tmp / "cache", tmp / "out1", name)
        out.append(dict(name=name, what=what, n=built.loop.n, status=result.status, steps=int(result.stats["num_steps"]),
                        build_s=build_s, first_s=times[0], warm_s=min(times[1:]), empty=empty, warm=warm))
    return out


def others_report(others: list[dict], f: dict) -> list[str]:
    rows = [dict(name=SCENARIO, what="Panda (URDF), 7 joints, 3-D task (the sections above)", n=7, status="done",
                 steps=f["steps"], build_s=None, first_s=f["first_s"], warm_s=f["warm_s"],
                 empty=min(f["user"]["empty"]), warm=min(f["user"]["warm"]))] + others
    out = [
        "## Compile time from 3 to 7 joints, and the 6-D task",
        "",
        "Each scenario in this process: the build (`scenario.build`: the arm, the frame's curvature zeros, the start's "
        "IK and check), its first `simulate` (trace and XLA compile; no persistent cache in this process), the faster "
        "of two warm ones; then `pathfollow run SCENARIO --out DIR` in a new process, first with an empty cache "
        "folder, then with the folder it filled. panda-helix's row is from the sections above. No hand-written "
        "anchor for these (bench/pinocchio_closed_loop.py models panda-helix's loop only); the UR5's controller step "
        "is anchored by Pinocchio in bench/RESULTS-controller.md.",
        "",
        "| scenario | arm, task | joints | steps | build [s] | first `simulate` [s] | warm [s] | compile ≈ first − warm [s] "
        "| `pathfollow run`, empty cache [s wall] | warm cache [s wall] |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in sorted(rows, key=lambda r: r["n"]):
        build_s = "" if r["build_s"] is None else f"{r['build_s']:.1f}"
        out.append(f"| {r['name']} | {r['what']} | {r['n']} | {r['steps']} ({r['status']}) | {build_s} | "
                   f"{r['first_s']:.1f} | {r['warm_s']:.2f} | {r['first_s'] - r['warm_s']:.1f} | {r['empty'][0]:.1f} | "
                   f"{r['warm'][0]:.1f} |")
    empty = f["user"]["phases"][0]["jax"]["simulate"]
    out += ["", f"Issue 21's compile target is ≤ 10 s for a 7-joint loop on 2 cores. What the compile is, for "
                f"{SCENARIO}'s solve in a new process (the breakdown above): JAX tracing {empty['trace']:.1f} s and XLA "
                f"compiling {empty['compile']:.1f} s, each alone past the target; both grow with the program's size "
                "(the joints, the 6-D task's orientation error and its 6×6 solves).", ""]
    return out


def built_output_dt() -> str:
    return f"{load_scenario(SCENARIO)[0].simulation.output_dt:g}"


if __name__ == "__main__":
    main()
    # the interpreter's shutdown sometimes hangs here (XLA's and Pinocchio's threads at exit), after
    # the results are written: leave at once
    sys.stdout.flush()
    os._exit(0)
