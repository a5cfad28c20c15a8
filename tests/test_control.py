"""Control oracles: the paper's path kinematics (29)-(32) and the consistent form give one law
(36); the consistent rates against finite differences of the orthogonal projection (7) along a
motion; theta''_ref against a high-order finite difference of theta'_ref along the motion; the
closed-loop error equation (38) and V' = -e'^T K_d e' (39)-(40); references (43), (44)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import pathfollow  # noqa: F401  (turns on 64-bit floats)
from pathfollow.control import DynamicController, Expression, KinematicController, Linear, Quadratic, Reference
from pathfollow.geometry import FrenetFrame, Helix, ParametricCurve, paper_matrix, project
from pathfollow.plants import JointState, RigidBodyPlant
from pathfollow.robots import RTR
from pathfollow.simulation import ClosedLoop, LoopState

RNG = np.random.default_rng(36)

KP = jnp.array([0.05, 0.1, 0.02])  # distinct gains: an index mix-up shows
KD = jnp.array([50.0, 35.0, 60.0])

# An ellipse-like helix in the RTR's reach (rho in [0.8, 1.2] < l2 + l3), not by arc length,
# with kappa and tau varying along it.
ELLIPTIC = ParametricCurve(
    x=lambda u: 1.2 * jnp.cos(u), y=lambda u: 0.8 * jnp.sin(u), z=lambda u: 0.3 * u + 0.1 * jnp.sin(2.0 * u)
)


def elliptic_speed_np(u):
    return np.sqrt((1.2 * np.sin(u)) ** 2 + (0.8 * np.cos(u)) ** 2 + (0.3 + 0.2 * np.cos(2.0 * u)) ** 2)


_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)


def elliptic_arc_np(u_a, u_b):
    """int_{u_a}^{u_b} |r'| du by 12-point Gauss-Legendre (exact to rounding on short spans)."""
    half, mid = 0.5 * (u_b - u_a), 0.5 * (u_b + u_a)
    return half * np.sum(_GL_W * elliptic_speed_np(mid + half * _GL_X))


CURVES = {"helix": Helix(), "elliptic": ELLIPTIC}


# one reference for all controllers (so the jitted functions compile once per curve and form):
# the paper's (44) with nonzero offsets, s_d'' != 0
REFERENCE = Reference(Quadratic(0.0, 0.1, -1e-4), q2d=0.01, q3d=-0.02)


ARM = RTR()  # the controllers' model of the arm's kinematics


def controller(curve_name, formulation="consistent"):
    return KinematicController(frame=FrenetFrame(CURVES[curve_name]), reference=REFERENCE, kp=KP,
                               formulation=formulation)


@eqx.filter_jit
def _frame(curve, u):
    return curve.frenet(u)


@eqx.filter_jit
def _point(curve, u):
    return FrenetFrame(curve).point(u)


def start_near_path(curve_name, u, q2, q3, elbow="up"):
    """theta with p = r(u) + q2 N(u) + q3 B(u)."""
    f = _frame(CURVES[curve_name], jnp.asarray(u))
    r, N, B = np.asarray(f.r), np.asarray(f.N), np.asarray(f.B)
    th, ok = RTR().inverse_kinematics(jnp.asarray(r + q2 * N + q3 * B), elbow)
    assert bool(ok)
    return np.asarray(th)


def random_offset(min_abs_q2=1e-3):
    q2 = RNG.choice([-1, 1]) * RNG.uniform(min_abs_q2, 0.3)
    return q2, RNG.uniform(-0.3, 0.3)


@eqx.filter_jit
def _theta_dot_ref(kin, t, theta, s, u):
    return kin.theta_dot_ref(ARM, t, theta, s, u)


@eqx.filter_jit
def _project(curve, p, lo, hi):
    return project(curve, p, lo, hi).u


def fd4(f, x0, h):
    """Fourth-order central difference of f at x0 (the test's oracle, not the library's)."""
    return (-f(x0 + 2 * h) + 8 * f(x0 + h) - 8 * f(x0 - h) + f(x0 - 2 * h)) / (12 * h)


# ---------------------------------------------------------------- the two forms, one law


@pytest.mark.parametrize("curve_name", ["helix", "elliptic"])
def test_paper_and_consistent_forms_give_the_same_theta_dot_ref(curve_name):
    kin_c, kin_p = controller(curve_name, "consistent"), controller(curve_name, "paper")
    worst = 0.0
    for i in range(6):
        u = RNG.uniform(0.5, 6.0)
        q2, q3 = random_offset(1e-3 if i % 2 else 1e-1)
        theta = start_near_path(curve_name, u, q2, q3, "up" if i % 3 else "down")
        # s, u need not be the foot of p: the identity is algebraic in (q2, q3)
        s, uu, t = RNG.uniform(0.0, 8.0), u + RNG.normal(scale=0.01), RNG.uniform(0.0, 200.0)
        args = (jnp.asarray(t), jnp.asarray(theta), jnp.asarray(s), jnp.asarray(uu))
        a, b = np.asarray(_theta_dot_ref(kin_c, *args)), np.asarray(_theta_dot_ref(kin_p, *args))
        assert np.all(np.isfinite(a))
        worst = max(worst, np.abs(a - b).max() / np.abs(a).max())
    assert worst < 1e-10


@jax.jit
def _path_matrices(point, q):
    return paper_matrix(point, q), FrenetFrame(Helix()).coordinate_matrix(point, q)


@pytest.mark.parametrize("curve_name", ["helix", "elliptic"])
def test_determinants_of_path_matrices(curve_name):
    curve = CURVES[curve_name]
    for _ in range(5):
        u = RNG.uniform(0.0, 6.0)
        f = _point(curve, jnp.asarray(u))
        q = np.array([0.0, *random_offset(1e-3)])
        kappa = float(f.k1)
        P, Pbar = (np.asarray(a) for a in _path_matrices(f, jnp.asarray(q)))
        np.testing.assert_allclose(np.linalg.det(P), -1.0 / (kappa * q[1]), rtol=1e-10)
        np.testing.assert_allclose(np.linalg.det(Pbar), 1.0 / (1.0 - kappa * q[1]), rtol=1e-12)
    # on the path the paper's P blows up, the consistent one is the rotation Q^T
    P, Pbar = (np.asarray(a) for a in _path_matrices(f, jnp.zeros(3)))
    np.testing.assert_allclose(Pbar, np.asarray(f.Q).T, atol=1e-15)
    assert not np.all(np.isfinite(P))


# ---------------------------------------------------------------- rates of the projection


def projected_path_coordinates(curve_name, arm, theta_of_t, u_guess):
    """t -> (s - s(t0) offset excluded, q2, q3, u) of the orthogonal projection of p(theta(t))."""
    curve = CURVES[curve_name]
    lo, hi = u_guess - 2.0, u_guess + 2.0

    def at(t):
        p = arm.fk(jnp.asarray(theta_of_t(t)))
        u = float(_project(curve, p, lo, hi))
        f = _frame(curve, jnp.asarray(u))
        d = np.asarray(p) - np.asarray(f.r)
        s = u - u_guess if curve_name == "helix" else elliptic_arc_np(u_guess, u)
        return np.array([s, np.asarray(f.N) @ d, np.asarray(f.B) @ d, u])

    return at


@pytest.mark.parametrize("curve_name", ["helix", "elliptic"])
def test_consistent_rates_match_derivative_of_projection(curve_name):
    arm = RTR()
    curve = CURVES[curve_name]
    for _ in range(3):
        u0 = RNG.uniform(1.0, 5.0)
        theta0 = start_near_path(curve_name, u0, *random_offset(1e-2))
        dtheta0 = RNG.normal(size=3)
        coords = projected_path_coordinates(curve_name, arm, lambda t: theta0 + dtheta0 * t, u0)
        rate_fd = fd4(coords, 0.0, 1e-3)
        frame = FrenetFrame(curve)
        f = _point(curve, jnp.asarray(u0))
        q = frame.offsets(f, arm.fk(jnp.asarray(theta0)))
        assert abs(float(q[0])) < 1e-12  # u0 is the foot
        dp = arm.jacobian(jnp.asarray(theta0)) @ jnp.asarray(dtheta0)
        ds, du = frame.path_rates(f, q, dp)
        xi_rate = np.asarray(frame.coordinate_matrix(f, q) @ dp)
        np.testing.assert_allclose(float(ds), rate_fd[0], rtol=0, atol=1e-6)
        np.testing.assert_allclose(float(du), rate_fd[3], rtol=0, atol=1e-6)
        np.testing.assert_allclose(xi_rate, rate_fd[:3], rtol=0, atol=1e-6)


@eqx.filter_jit
def _path_state(kin, t, theta, s, u):
    return kin.path_state(ARM, t, theta, s, u)


@pytest.mark.parametrize(
    "curve_name,formulation", [("helix", "consistent"), ("helix", "paper"), ("elliptic", "consistent")]
)
def test_kinematic_law_gives_commanded_path_rates(curve_name, formulation):
    """theta' = theta'_ref makes xi' = xi'_d - K_p e_xi: algebraically (Pbar J theta'_ref = v)
    and along the real motion (finite differences of the projection)."""
    kin = controller(curve_name, formulation)
    arm = ARM
    for _ in range(2):
        u0 = RNG.uniform(1.0, 5.0)
        theta0 = start_near_path(curve_name, u0, *random_offset(5e-2))
        s0, t0 = RNG.uniform(0.0, 3.0), RNG.uniform(0.0, 100.0)
        args = (jnp.asarray(t0), jnp.asarray(theta0), jnp.asarray(s0), jnp.asarray(u0))
        ref = np.asarray(_theta_dot_ref(kin, *args))
        frame, p, q, e, v = _path_state(kin, *args)
        v = np.asarray(v)
        lhs = np.asarray(kin.frame.coordinate_matrix(frame, q) @ arm.jacobian(jnp.asarray(theta0)) @ ref)
        np.testing.assert_allclose(lhs, v, rtol=0, atol=1e-12)
        # v itself: xi_d' - K_p (xi - xi_d) with s_d = 0.1 t - 1e-4 t^2, q2d = 0.01, q3d = -0.02
        xi = np.array([s0, float(q[1]), float(q[2])])
        xi_d = np.array([0.1 * t0 - 1e-4 * t0**2, 0.01, -0.02])
        np.testing.assert_allclose(v, [0.1 - 2e-4 * t0, 0, 0] - np.asarray(KP) * (xi - xi_d), atol=1e-14)
        coords = projected_path_coordinates(curve_name, arm, lambda t: theta0 + ref * t, u0)
        np.testing.assert_allclose(fd4(coords, 0.0, 1e-3)[:3], v, rtol=0, atol=1e-6)


# ---------------------------------------------------------------- theta''_ref and (37)-(40)


def _signals(dyn, plant, t, theta, dtheta, s, u):
    """The loop's signals at a state (theta'_ref, theta''_ref, torque, ...)."""
    loop = ClosedLoop(plant=RigidBodyPlant(plant), controller=dyn)
    return loop.signals(t, LoopState(plant=JointState(theta, dtheta), s=s, u=u))


@eqx.filter_jit
def _reference(dyn, t, theta, dtheta, s, u):
    sig = _signals(dyn, dyn.model, t, theta, dtheta, s, u)
    return sig.theta_dot_ref, sig.theta_ddot_ref


@pytest.mark.parametrize(
    "curve_name,formulation", [("helix", "consistent"), ("helix", "paper"), ("elliptic", "consistent")]
)
def test_theta_ddot_ref_is_the_time_derivative_along_the_motion(curve_name, formulation):
    kin = controller(curve_name, formulation)
    dyn = DynamicController(kinematic=kin, model=ARM, kd=KD)
    arm = ARM
    for _ in range(2):
        u0 = RNG.uniform(1.0, 5.0)
        theta0 = start_near_path(curve_name, u0, *random_offset(5e-2))
        dtheta0 = RNG.normal(scale=0.5, size=3)
        s0, t0 = RNG.uniform(0.0, 3.0), RNG.uniform(0.0, 100.0)
        ref, dref = _reference(
            dyn, jnp.asarray(t0), jnp.asarray(theta0), jnp.asarray(dtheta0), jnp.asarray(s0), jnp.asarray(u0)
        )
        coords = projected_path_coordinates(curve_name, arm, lambda t: theta0 + dtheta0 * (t - t0), u0)

        def theta_dot_ref_along(t):
            s_rel, _, _, u = coords(t)
            args = (jnp.asarray(t), jnp.asarray(theta0 + dtheta0 * (t - t0)), jnp.asarray(s0 + s_rel), jnp.asarray(u))
            return np.asarray(_theta_dot_ref(kin, *args))

        np.testing.assert_allclose(theta_dot_ref_along(t0), ref, rtol=0, atol=1e-12)
        dref_fd = fd4(theta_dot_ref_along, t0, 1e-3)
        np.testing.assert_allclose(np.asarray(dref), dref_fd, rtol=0, atol=1e-6 * max(1.0, np.abs(dref_fd).max()))
        assert np.abs(dref_fd).max() > 1e-3  # not trivially zero


@eqx.filter_jit
def _closed_loop_terms(dyn, plant, t, theta, dtheta, s, u):
    sig = _signals(dyn, plant, t, theta, dtheta, s, u)
    ref, dref, torque = sig.theta_dot_ref, sig.theta_ddot_ref, sig.torque
    ddtheta = plant.forward_dynamics(theta, dtheta, torque)
    M = plant.mass_matrix(theta)
    C = plant.coriolis(theta, dtheta)
    Mdot = jax.jvp(plant.mass_matrix, (theta,), (dtheta,))[1]
    return ref, dref, ddtheta, M, C, Mdot


@pytest.mark.parametrize("variant", ["physical", "paper"])
def test_torque_37_gives_error_equation_38_and_lyapunov_decrease(variant):
    plant = RTR(variant=variant)
    kin = controller("helix", "consistent")
    dyn = DynamicController(kinematic=kin, model=plant, kd=KD)
    for _ in range(4):
        u0 = RNG.uniform(1.0, 5.0)
        theta0 = start_near_path("helix", u0, *random_offset(1e-3))
        dtheta0 = RNG.normal(size=3)
        args = tuple(jnp.asarray(a) for a in (RNG.uniform(0, 100), theta0, dtheta0, RNG.uniform(0, 3), u0))
        ref, dref, dd, M, C, Mdot = (np.asarray(a) for a in _closed_loop_terms(dyn, plant, *args))
        e_dot, e_ddot = dtheta0 - ref, dd - dref
        np.testing.assert_allclose(e_ddot, -np.linalg.solve(M, (C + np.diag(KD)) @ e_dot), rtol=1e-10, atol=1e-10)
        # V = e'^T M e' / 2: V' = e'^T M e'' + e'^T Mdot e' / 2 = -e'^T K_d e'  (39)-(40)
        V_dot = e_dot @ M @ e_ddot + 0.5 * e_dot @ Mdot @ e_dot
        np.testing.assert_allclose(V_dot, -e_dot @ (np.asarray(KD) * e_dot), rtol=1e-10)
        assert V_dot < 0


def test_mismatched_model_leaves_the_predicted_residual_in_the_error_equation():
    # the controller's model is the printed (41), the plant the physical arm: (38) then reads
    # M e'' + (C + K_d) e' = (M_m - M) theta''_ref + (C_m - C) theta'_ref + (D_m - D)
    plant, model = RTR(variant="physical"), RTR(variant="paper")
    kin = controller("helix", "consistent")
    dyn = DynamicController(kinematic=kin, model=model, kd=KD)
    theta0 = start_near_path("helix", 2.0, 0.1, 0.1)
    dtheta0 = np.array([0.3, -0.2, 2.5])
    args = tuple(jnp.asarray(a) for a in (10.0, theta0, dtheta0, 1.0, 2.0))
    ref, dref, dd, M, C, _ = (np.asarray(a) for a in _closed_loop_terms(dyn, plant, *args))
    lhs = M @ (dd - dref) + (C + np.diag(KD)) @ (dtheta0 - ref)
    th, dth = jnp.asarray(theta0), jnp.asarray(dtheta0)
    rhs = (
        (model.mass_matrix(th) - plant.mass_matrix(th)) @ dref
        + (model.coriolis(th, dth) - plant.coriolis(th, dth)) @ ref
        + (model.gravity(th) - plant.gravity(th))
    )
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-11)
    assert np.abs(lhs).max() > 1e-3


# ---------------------------------------------------------------- references


def test_references():
    lin = Reference(Linear(0.1))
    xi, rate = lin.xi_d_and_rate(jnp.asarray(7.0))
    np.testing.assert_allclose(xi, [0.7, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(rate, [0.1, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(lin.xi_d(jnp.asarray(3.0)), [0.3, 0.0, 0.0], atol=1e-15)

    quadr = Reference(Quadratic(0.0, 0.1, -1e-4), q2d=0.05, q3d=-0.02)
    xi, rate = quadr.xi_d_and_rate(jnp.asarray(100.0))
    np.testing.assert_allclose(xi, [9.0, 0.05, -0.02], atol=1e-13)
    np.testing.assert_allclose(rate, [0.08, 0.0, 0.0], atol=1e-15)
    xi, rate = Reference(Quadratic(0.5, 0.2, 0.01)).xi_d_and_rate(jnp.asarray(3.0))
    np.testing.assert_allclose([xi[0], rate[0]], [0.5 + 0.6 + 0.09, 0.2 + 0.06], atol=1e-14)

    expr = Reference(Expression(lambda t: 0.5 * jnp.sin(0.2 * t), text="0.5*sin(0.2*t)"), q2d=0.1)
    for t in (0.0, 4.0, 31.0):
        xi, rate = expr.xi_d_and_rate(jnp.asarray(t))
        np.testing.assert_allclose(xi, [0.5 * np.sin(0.2 * t), 0.1, 0.0], atol=1e-15)
        np.testing.assert_allclose(rate, [0.1 * np.cos(0.2 * t), 0.0, 0.0], atol=1e-15)
    # a constant expression still broadcasts and has zero rate
    xi, rate = Reference(Expression(lambda t: 2.0)).xi_d_and_rate(jnp.asarray(5.0))
    np.testing.assert_allclose([xi[0], rate[0]], [2.0, 0.0], atol=0)
