"""Our JAX/diffrax closed loop against an independent NumPy/SymPy/SciPy oracle (tests/oracle.py).

The oracle shares no code with pathfollow: its curve frame comes from symbolic derivatives, its
RTR matrices are typed in from the paper (and checked here against a SymPy Lagrangian), its
theta''_ref is a complex-step derivative and its solver is scipy's DOP853 at 1e-12. Both sides
must give the same e_s, e_2, e_3 on the output grid to 1e-6."""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import jax.numpy as jnp
import numpy as np
import pytest
import sympy as sp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pathfollow  # noqa: E402,F401  (turns on 64-bit floats)
from pathfollow.control import (  # noqa: E402
    DynamicController,
    Expression,
    KinematicController,
    Linear,
    Quadratic,
    Reference,
)
from pathfollow.geometry import FrenetFrame, Helix, ParametricCurve  # noqa: E402
from pathfollow.plants import RigidBodyPlant  # noqa: E402
from pathfollow.robots import RTR  # noqa: E402
from pathfollow.simulation import ClosedLoop, default_stepsize_controller, initial_state, simulate  # noqa: E402

import oracle as orc  # noqa: E402
from support import Columns  # noqa: E402

TOL = 1e-6  # e_s, e_2, e_3 [m], and theta, theta'
TORQUE_TOL = 1e-6  # N m, absolute: the two sides agree to ~1e-8 N m
U, TT = orc.U, orc.TT
SQ2 = sp.sqrt(2)
HELIX_SYMPY = (sp.cos(U / SQ2), sp.sin(U / SQ2), U / SQ2)

# An elliptic helix, not parametrised by arc length; kappa and tau vary along it.
ELLIPSE_SYMPY = (sp.Float(1.2) * sp.cos(U), sp.Float(0.8) * sp.sin(U), sp.Float(0.3) * U)
ELLIPSE_JAX = ParametricCurve(
    x=lambda u: 1.2 * jnp.cos(u), y=lambda u: 0.8 * jnp.sin(u), z=lambda u: 0.3 * u
)

pytestmark = pytest.mark.slow  # whole closed-loop runs (left out by `make test-fast`)
WOBBLE_SYMPY = sp.Float(0.05) * TT + sp.Float(0.02) * sp.sin(sp.Float(0.1) * TT)
WOBBLE_JAX = Expression(function=lambda t: 0.05 * t + 0.02 * jnp.sin(0.1 * t), text="0.05*t + 0.02*sin(0.1*t)")

# name: (ours: curve, s_d, formulation; oracle: curve, s_d; common: variant, kp, kd, offset,
#        q2d, q3d, t_end, output_dt)
CASES = {
    "a_paper_linear": dict(
        curve=Helix(), s_d=Linear(0.1), formulation="consistent",
        o_curve=HELIX_SYMPY, o_s_d=TT / 10,
        variant="physical", kp=0.05, kd=50.0, offset=(0.1, 0.1), t_end=300.0, dt=1.0,
    ),
    "a_paper_linear_paper_formulation": dict(
        curve=Helix(), s_d=Linear(0.1), formulation="paper",
        o_curve=HELIX_SYMPY, o_s_d=TT / 10,
        variant="physical", kp=0.05, kd=50.0, offset=(0.1, 0.1), t_end=300.0, dt=1.0,
    ),
    "b_paper_quadratic": dict(
        curve=Helix(), s_d=Quadratic(0.0, 0.1, -0.0001), formulation="consistent",
        o_curve=HELIX_SYMPY, o_s_d=sp.Float(0.1) * TT - sp.Float(0.0001) * TT**2,
        variant="physical", kp=0.1, kd=50.0, offset=(0.1, 0.1), t_end=100.0, dt=1.0,
    ),
    "c_ellipse_vector_gains": dict(
        curve=ELLIPSE_JAX, s_d=WOBBLE_JAX, formulation="consistent",
        o_curve=ELLIPSE_SYMPY, o_s_d=WOBBLE_SYMPY,
        variant="physical", kp=(0.3, 0.2, 0.1), kd=(30.0, 40.0, 60.0), offset=(-0.05, 0.08),
        q2d=0.02, q3d=-0.01, t_end=60.0, dt=0.5,
    ),
    "d_paper_variant": dict(
        curve=Helix(), s_d=Linear(0.1), formulation="consistent",
        o_curve=HELIX_SYMPY, o_s_d=TT / 10,
        variant="paper", kp=0.1, kd=50.0, offset=(0.1, 0.1), t_end=60.0, dt=1.0,
    ),
}


def run_ours(c):
    arm = RTR(variant=c["variant"])
    kin = KinematicController(
        frame=FrenetFrame(c["curve"]),
        reference=Reference(c["s_d"], q2d=c.get("q2d", 0.0), q3d=c.get("q3d", 0.0)),
        kp=jnp.broadcast_to(jnp.asarray(c["kp"], dtype=float), (3,)),
        formulation=c["formulation"],
    )
    ctrl = DynamicController(kinematic=kin, model=arm, kd=jnp.broadcast_to(jnp.asarray(c["kd"], dtype=float), (3,)))
    loop = ClosedLoop(plant=RigidBodyPlant(arm), controller=ctrl)
    state0 = initial_state(loop, offset=c["offset"])
    y0 = np.concatenate([state0.plant.theta, state0.plant.dtheta, [state0.s, state0.u]])
    result = simulate(loop, state0, c["t_end"], c["dt"], stepsize_controller=default_stepsize_controller(1e-11, 1e-11))
    return y0, Columns(result)


def grid(c):
    return np.arange(int(round(c["t_end"] / c["dt"])) + 1) * c["dt"]


def run_oracle(c):
    w0 = time.perf_counter()
    o = orc.Oracle(
        orc.SympyCurve(*c["o_curve"]), orc.RTRArm(variant=c["variant"]), c["o_s_d"],
        c["kp"], c["kd"], q2d=c.get("q2d", 0.0), q3d=c.get("q3d", 0.0),
    )
    y0 = o.initial_state(c["offset"])
    out = o.simulate(y0, c["t_end"], grid(c))
    out["wall"] = time.perf_counter() - w0
    return y0, out


@pytest.fixture(scope="module")
def oracle_runs():
    """All oracle runs, started at once in one background thread: they are pure NumPy/SciPy
    (GIL-bound) and overlap with our side's XLA compilations (which release the GIL)."""
    with ThreadPoolExecutor(max_workers=1) as pool:
        yield {name: pool.submit(run_oracle, c) for name, c in CASES.items()}


@pytest.mark.parametrize("name", list(CASES))
def test_closed_loop_matches_oracle(name, oracle_runs):
    c = CASES[name]
    w0 = time.perf_counter()
    y0_ours, res = run_ours(c)
    w1 = time.perf_counter()
    ts = grid(c)
    assert res.status == "done", f"{name}: our run stopped: {res.reason}"
    assert res.t.shape == ts.shape and np.allclose(res.t, ts, rtol=0, atol=1e-9), f"{name}: output grid differs"
    if c["formulation"] == "paper":
        assert res.t_switch is not None and 0 < res.t_switch < c["t_end"], f"{name}: paper law never switched"
    y0_orc, ref = oracle_runs[name].result()
    d0 = np.max(np.abs(np.asarray(y0_ours) - y0_orc))
    assert d0 < 1e-12, f"{name}: initial states differ by {d0:.3g}: ours {y0_ours}, oracle {y0_orc}"
    diffs = {k: float(np.max(np.abs(res[k] - ref[k]))) for k in ("e_s", "e_2", "e_3")}
    ours = {
        "theta": np.stack([res[f"theta{i}"] for i in (1, 2, 3)], axis=1),
        "dtheta": np.stack([res[f"dtheta{i}"] for i in (1, 2, 3)], axis=1),
        "torque": np.stack([res[f"u{i}"] for i in (1, 2, 3)], axis=1),
    }
    for k, v in ours.items():
        diffs[k] = float(np.max(np.abs(v - ref[k])))
    print(
        f"\n[{name}] t_end={c['t_end']:g}: max|diff| "
        + ", ".join(f"{k}={v:.2e}" for k, v in diffs.items())
        + f"; ours {w1 - w0:.2f} s, oracle {ref['wall']:.2f} s ({ref['nfev']} rhs evals)"
        + (f"; switched at t={res.t_switch:.4f}" if res.t_switch is not None else "")
    )
    for k in ("e_s", "e_2", "e_3"):
        i = int(np.argmax(np.abs(res[k] - ref[k])))
        assert diffs[k] < TOL, (
            f"{name}: {k} differs from the oracle by {diffs[k]:.3e} (> {TOL:g}) at t = {res.t[i]:g}: "
            f"ours {res[k][i]:.12g}, oracle {ref[k][i]:.12g}"
        )
    # With a perfect model the dynamics enter e_xi only through the short transient of
    # theta' - theta'_ref (the variant moves e_2 by ~1e-5 in case d), so check the joint states
    # and the torques (37) too.
    assert diffs["theta"] < TOL and diffs["dtheta"] < TOL, f"{name}: joint states differ: {diffs}"
    assert diffs["torque"] < TORQUE_TOL, f"{name}: torques differ from the oracle's by {diffs['torque']:.3e} N m"
    # the errors really moved (the comparison is not between two constants)
    assert np.max(np.abs(ref["e_2"] - ref["e_2"][0])) > 1e-3, f"{name}: oracle e_2 barely changed"
    if c["variant"] == "paper":
        # ... and the torque comparison does tell the variants apart
        other = orc.Oracle(
            orc.SympyCurve(*c["o_curve"]), orc.RTRArm(variant="physical"), c["o_s_d"], c["kp"], c["kd"]
        )
        u_phys = np.array([other.control(t, y)[0] for t, y in zip(ref["t"], ref["y"])])
        gap = float(np.max(np.abs(u_phys - ours["torque"])))
        assert gap > 10 * TORQUE_TOL, f"{name}: physical and printed variants' torques differ by only {gap:.2e} N m"


def test_oracle_rtr_matches_sympy_lagrangian():
    """The oracle's typed-in physical RTR matrices equal the sticks' Lagrangian (M, Christoffel C,
    D = dV/dtheta), and M' - 2C is skew-symmetric; the printed variant differs only in M23, C23."""
    M, C, D = orc.rtr_lagrangian()
    phys, paper = orc.RTRArm(), orc.RTRArm(variant="paper")
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, dq = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        assert np.max(np.abs(M(q) - phys.mass(q))) < 1e-12
        assert np.max(np.abs(C(q, dq) - phys.coriolis(q, dq))) < 1e-12
        assert np.max(np.abs(D(q) - phys.gravity(q))) < 1e-12
        # dM/dt along dq by complex step, then skew-symmetry of M' - 2C (2)
        dM = phys.mass(q + 1j * orc.H * dq).imag / orc.H
        S = dM - 2 * phys.coriolis(q, dq)
        assert np.max(np.abs(S + S.T)) < 1e-12
        dMp = paper.mass(q) - phys.mass(q)
        assert np.count_nonzero(np.abs(dMp) > 1e-12) == 2 and abs(dMp[1, 2]) > 0


def test_oracle_complex_step_matches_finite_differences():
    """theta''_ref by complex step agrees with a central difference along the same direction."""
    c = CASES["c_ellipse_vector_gains"]
    o = orc.Oracle(orc.SympyCurve(*c["o_curve"]), orc.RTRArm(), c["o_s_d"], c["kp"], c["kd"], q2d=0.02)
    y = o.initial_state(c["offset"])
    th, dth, s, u, t = y[0:3], np.array([0.1, -0.2, 0.3]), 0.05, y[7], 1.3
    ref, dref, ds, du = o.reference(t, th, dth, s, u)
    h = 1e-5
    f = lambda e: o.theta_dot_ref(t + e, th + e * dth, s + e * ds, u + e * du)  # noqa: E731
    fd = (f(h) - f(-h)) / (2 * h)
    assert np.max(np.abs(fd - dref)) < 1e-7 * max(1.0, np.max(np.abs(dref))), (fd, dref)
    assert np.max(np.abs(f(0.0) - ref)) < 1e-14
