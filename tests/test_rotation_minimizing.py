"""Rotation-minimizing frame oracles: on the helix it is Frenet turned by phi' = tau (closed form);
orthonormality, zero twist and T' = k1 N1 + k2 N2 by autodiff along u, hypot(k1, k2) = kappa of
the Frenet formulas; Pbar against the Jacobian of p -> (s, q2, q3) built from the projection (7),
arc length and transport, also at an inflection point (kappa = 0); the transport against scipy;
the frame state integrated along a motion; theta''_ref along the motion; the initial-normal
rule and its refusal; closed loops on the helix and through an inflection point."""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pathfollow  # noqa: F401  (turns on 64-bit floats)
from pathfollow.control import DynamicController, KinematicController, Linear, Reference
from pathfollow.geometry import FrenetFrame, Helix, ParametricCurve, RotationMinimizingFrame, arc_length, project
from pathfollow.plants import JointState, RigidBodyPlant
from pathfollow.robots import RTR
from pathfollow.scenario import build_loop, load_scenario, path_u0, start_arguments
from pathfollow.simulation import ClosedLoop, LoopState, initial_state, simulate

from support import Columns

RNG = np.random.default_rng(9)


# A non-planar curve with an inflection point at u = 0: r' x r'' = (0.36 u^4, -1.2 u^2, 1.8 u) vanishes
# there, (r' x r'') . r''' = 2.16 u^2 (not planar). In the RTR's reach for u in [-1, 1].
def _inflection(xp):
    return lambda u: u, lambda u: 1.2 + 0.3 * u**3, lambda u: 1.0 + 0.1 * u**4


INFLECTION = ParametricCurve(*_inflection(jnp))


def inflection_d1(u):
    return np.array([1.0, 0.9 * u**2, 0.4 * u**3])


def inflection_d2(u):
    return np.array([0.0, 1.8 * u, 1.2 * u**2])


def inflection_kappa(u):
    d1, d2 = inflection_d1(u), inflection_d2(u)
    return np.linalg.norm(np.cross(d1, d2)) / np.linalg.norm(d1) ** 3


LINE = ParametricCurve(x=lambda u: 0.1 * u, y=lambda u: 0.3 + 0.0 * u, z=lambda u: u)  # |T_z| = 0.995: x rule


def helix(a=1.0, b=1.0):
    """Helix (42) with its numbers as arrays (one compiled function for every shape)."""
    return Helix(radius=jnp.asarray(a), rise=jnp.asarray(b))


def helix_np(a, b, s):
    """Position, T, N, B, kappa, tau of the helix (42) by arc length, by hand."""
    c = np.hypot(a, b)
    cs, ss = np.cos(s / c), np.sin(s / c)
    r = np.array([a * cs, a * ss, b * s / c])
    T = np.array([-a * ss, a * cs, b]) / c
    N = np.array([-cs, -ss, 0.0])
    B = np.array([b * ss, -b * cs, a]) / c
    return r, T, N, B, a / c**2, b / c**2


def unit_normal_part(n, T):
    n = np.asarray(n, dtype=float) - np.dot(n, T) * T
    return n / np.linalg.norm(n)


@eqx.filter_jit
def transported(frame, us):
    """(Q, k1, k2, speed) at each u from the transported state init_state(u)."""

    def one(u):
        pt = frame.point(u, frame.init_state(u))
        return pt.Q, pt.k1, pt.k2, pt.speed

    return jax.vmap(one)(us)


@eqx.filter_jit
def frame_and_derivative(frame, u):
    """(T, N1, N2) of the transported frame at u and their u-derivatives (autodiff through the transport)."""

    def axes(v):
        pt = frame.point(v, frame.init_state(v))
        return jnp.stack([pt.T, pt.N1, pt.N2])

    Q, dQ = jax.jvp(axes, (u,), (jnp.ones_like(u),))
    pt = frame.point(u, frame.init_state(u))
    return Q, dQ, pt.k1, pt.k2, pt.speed


# ---------------------------------------------------------------- the helix: Frenet turned by tau


@pytest.mark.parametrize(
    "a,b,u_ref,normal",
    [(1.0, 1.0, 0.0, None), (1.0, 1.0, 2.0, (0.3, -0.5, 0.8)), (0.7, 0.25, -1.0, None), (2.0, -3.0, 0.5, (1.0, 0.2, 0.0))],
)
def test_helix_frame_is_frenet_turned_by_tau(a, b, u_ref, normal):
    """N1 = cos(phi) N - sin(phi) B, N2 = sin(phi) N + cos(phi) B with phi = phi0 + tau (s - s_ref)
    (w = tau - phi' = 0), k1 = kappa cos(phi), k2 = kappa sin(phi); over three turns and backwards."""
    frame = RotationMinimizingFrame(helix(a, b), u_ref=u_ref, normal=normal)
    c = np.hypot(a, b)
    _, T0, N0, B0, kappa, tau = helix_np(a, b, u_ref)
    default = (1.0, 0.0, 0.0) if abs(T0[2]) > 0.99 else (0.0, 0.0, 1.0)
    n0 = unit_normal_part(default if normal is None else normal, T0)
    phi0 = np.arctan2(-n0 @ B0, n0 @ N0)
    if (a, b, normal) == (1.0, 1.0, None):
        np.testing.assert_allclose(n0, B0, atol=1e-15)  # the default at the paper's start: N1(0) = B
    s = u_ref + np.linspace(-5.0, 3 * 2 * np.pi * c, 25)
    Q, k1, k2, speed = (np.asarray(x) for x in transported(frame, jnp.asarray(s)))
    for i, si in enumerate(s):
        _, T, N, B, _, _ = helix_np(a, b, si)
        phi = phi0 + tau * (si - u_ref)
        np.testing.assert_allclose(Q[i][:, 0], T, atol=1e-13)
        np.testing.assert_allclose(Q[i][:, 1], np.cos(phi) * N - np.sin(phi) * B, atol=1e-10)
        np.testing.assert_allclose(Q[i][:, 2], np.sin(phi) * N + np.cos(phi) * B, atol=1e-10)
        np.testing.assert_allclose([k1[i], k2[i]], [kappa * np.cos(phi), kappa * np.sin(phi)], atol=1e-10)
    np.testing.assert_allclose(speed, 1.0, atol=1e-14)
    assert np.ptp(np.unwrap(np.arctan2(k2, k1))) > 3.0  # it really turns against Frenet


# ---------------------------------------------------------------- the frame equations by autodiff


@pytest.mark.parametrize(
    "curve,us",
    [(INFLECTION, [-0.9, -0.2, -1e-3, 0.0, 1e-3, 0.4, 1.1]), (LINE, [-1.0, 2.0])],  # the helix: its closed form above
)
def test_orthonormal_twist_free_and_curvatures(curve, us):
    frame = RotationMinimizingFrame(curve, u_ref=0.2)
    for u in us:
        Q, dQ, k1, k2, speed = (np.asarray(x) for x in frame_and_derivative(frame, jnp.asarray(u)))
        T, N1, N2 = Q
        dT, dN1, dN2 = dQ / speed  # d/ds
        assert np.all(np.isfinite(dQ))
        np.testing.assert_allclose(Q @ Q.T, np.eye(3), atol=1e-13)
        np.testing.assert_allclose(np.cross(T, N1), N2, atol=1e-13)
        np.testing.assert_allclose(dN1 @ N2, 0.0, atol=1e-10)  # twist w = (N1', N2) = 0
        np.testing.assert_allclose(dN1, -k1 * T, atol=1e-10)
        np.testing.assert_allclose(dN2, -k2 * T, atol=1e-10)
        np.testing.assert_allclose(dT, k1 * N1 + k2 * N2, atol=1e-11)
        if curve is INFLECTION:
            d1 = inflection_d1(u)
            np.testing.assert_allclose(speed, np.linalg.norm(d1), rtol=1e-14)
            np.testing.assert_allclose(T, d1 / np.linalg.norm(d1), atol=1e-14)
            np.testing.assert_allclose(np.hypot(k1, k2), inflection_kappa(u), rtol=1e-12, atol=1e-14)
        else:
            np.testing.assert_allclose([k1, k2], 0.0, atol=1e-14)


# ---------------------------------------------------------------- Pbar against the path coordinates


@eqx.filter_jit
def path_coordinates_jacobian(frame, p, lo, hi):
    """d(s, q2, q3)/dp of the map p -> foot u by the projection (7), s = arc length from u_ref,
    N1 = init_state(u) made orthonormal to T = r'/|r'|, q = Q^T (p - r); with u and q1 at p."""

    def xi(p):
        u = project(frame.curve, p, lo, hi).u
        s = arc_length(frame.curve, frame.u_ref, u)
        r, d1 = jax.jvp(frame.curve.position, (u,), (jnp.ones_like(u),))
        T = d1 / jnp.linalg.norm(d1)
        n = frame.init_state(u)
        N1 = n - (n @ T) * T
        N1 = N1 / jnp.linalg.norm(N1)
        d = p - r
        return jnp.stack([s, N1 @ d, jnp.cross(T, N1) @ d]), (u, T @ d)

    J, (u, q1) = jax.jacfwd(xi, has_aux=True)(p)
    return J, u, q1


@eqx.filter_jit
def pbar_at(frame, u, p):
    pt = frame.point(u, frame.init_state(u))
    q = frame.offsets(pt, p)
    return frame.coordinate_matrix(pt, q), q, frame.tube_measure(pt, q), pt.r, pt.T, pt.N1, pt.N2


def test_pbar_is_the_jacobian_of_the_path_coordinates():
    """Off the path inside the tube, at and near the inflection point (kappa = 0 at u = 0) and where
    the curve is well curved; N1 turns along the way (u_ref = -1)."""
    frame, offset = RotationMinimizingFrame(INFLECTION, u_ref=-1.0), (0.15, -0.1)
    for u in [-0.6, -0.05, 0.0, 0.03, 0.5]:
        _, _, _, r, T, N1, N2 = pbar_at(frame, jnp.asarray(u), jnp.zeros(3))
        p = np.asarray(r) + offset[0] * np.asarray(N1) + offset[1] * np.asarray(N2) + 0.02 * np.asarray(T)
        J, u_foot, q1 = path_coordinates_jacobian(frame, jnp.asarray(p), jnp.asarray(u - 1.0), jnp.asarray(u + 1.0))
        assert abs(float(u_foot) - u) > 1e-3 and abs(float(q1)) < 1e-12  # a foot point of its own, orthogonal
        P, q, measure, *_ = pbar_at(frame, u_foot, jnp.asarray(p))
        assert 0 < float(measure) < 0.9 or u == 0.0
        np.testing.assert_allclose(np.asarray(P), np.asarray(J), atol=1e-9)
        assert abs(np.linalg.det(np.asarray(J)) - 1.0) > 1e-3 or abs(u) < 0.1  # off the path det != 1 (curved)


def test_pbar_on_the_path_is_q_transposed():
    frame = RotationMinimizingFrame(INFLECTION, u_ref=-1.0)
    for u in [-0.4, 0.0, 0.7]:
        _, _, _, r, T, N1, N2 = pbar_at(frame, jnp.asarray(u), jnp.zeros(3))
        P, q, measure, *_ = pbar_at(frame, jnp.asarray(u), r)
        np.testing.assert_allclose(np.asarray(q), 0.0, atol=1e-15)
        np.testing.assert_allclose(np.asarray(P), np.stack([T, N1, N2]), atol=1e-15)
        np.testing.assert_allclose(np.linalg.det(np.asarray(P)), 1.0, atol=1e-14)
        assert float(measure) == 0.0
        J, u_foot, _ = path_coordinates_jacobian(frame, r, jnp.asarray(u - 1.0), jnp.asarray(u + 1.0))
        assert abs(float(u_foot) - u) < 1e-12
        np.testing.assert_allclose(np.asarray(J), np.asarray(P), atol=1e-9)


# ---------------------------------------------------------------- the transport and the state


def transport_np(u_ref, u, n0):
    """dN1/du = -(N1, dT/du) T, dT/du = (r'' - (T, r'') T)/|r'|, for INFLECTION by scipy."""

    def f(v, n):
        d1, d2 = inflection_d1(v), inflection_d2(v)
        speed = np.linalg.norm(d1)
        T = d1 / speed
        return -(n @ ((d2 - (T @ d2) * T) / speed)) * T

    sol = solve_ivp(f, (u_ref, u), n0, method="DOP853", rtol=1e-12, atol=1e-14)
    assert sol.success
    return sol.y[:, -1]


@eqx.filter_jit
def init_states(frame, us):
    return jax.vmap(lambda u: frame.init_state(u))(us)


def test_init_state_under_vmap_matches_scipy():
    u_ref = -0.7
    frame = RotationMinimizingFrame(INFLECTION, u_ref=u_ref)
    T0 = inflection_d1(u_ref) / np.linalg.norm(inflection_d1(u_ref))
    n0 = unit_normal_part((0.0, 0.0, 1.0), T0)  # the default rule (|T_z| < 0.99 here: world z)
    us = np.array([-1.5, -0.9, -0.3, 0.0, 0.4, 1.2])
    got = np.asarray(init_states(frame, jnp.asarray(us)))
    for u, n in zip(us, got):
        np.testing.assert_allclose(n, transport_np(u_ref, u, n0), atol=1e-10)
    np.testing.assert_allclose(np.asarray(init_states(frame, jnp.asarray([u_ref]))[0]), n0, atol=1e-15)
    assert np.max(np.abs(got - n0)) > 0.1  # the transport does turn it


def test_default_normal_rule():
    """World z, or world x where |T_z(u_ref)| > 0.99: helices with T_z = b/c on either side of 0.99."""
    for a, b, u_ref, expected in [(1.0, 1.0, 0.0, (0.0, 0.0, 1.0)), (0.15, 1.0, 0.3, (0.0, 0.0, 1.0)),
                                  (0.1, 1.0, 0.3, (1.0, 0.0, 0.0)), (0.1, -1.0, -2.0, (1.0, 0.0, 0.0))]:
        _, T, *_ = helix_np(a, b, u_ref)
        assert (abs(T[2]) > 0.99) == (expected[0] == 1.0)
        n = init_states(RotationMinimizingFrame(helix(a, b), u_ref=u_ref), jnp.asarray([u_ref]))[0]
        np.testing.assert_allclose(np.asarray(n), unit_normal_part(expected, T), atol=1e-15)


@eqx.filter_jit
def state_along(frame, u_of_t, du_of_t, ts):
    """N1(t) from dN1/dt = state_rate(point(u(t), N1), N1, u'(t)), and init_state(u(t)), at ts."""
    field = lambda t, n, args: frame.state_rate(frame.point(u_of_t(t), n), n, du_of_t(t))
    sol = diffrax.diffeqsolve(diffrax.ODETerm(field), diffrax.Dopri8(), ts[0], ts[-1], None, frame.init_state(u_of_t(ts[0])),
                              saveat=diffrax.SaveAt(ts=ts),
                              stepsize_controller=diffrax.PIDController(rtol=1e-12, atol=1e-12), max_steps=100_000)
    return sol.ys, jax.vmap(lambda t: frame.init_state(u_of_t(t)))(ts)


def test_state_rate_along_a_motion_is_the_transport():
    """dN1/dt = state_rate(point(u(t), N1), N1, u'(t)) for a u(t) that goes back and forth across
    the inflection point gives init_state(u(t)) at every t: N1 depends on u only."""
    u_ref = -0.8
    frame = RotationMinimizingFrame(INFLECTION, u_ref=u_ref)
    u_of_t = lambda t: u_ref + 0.25 * t + 0.9 * jnp.sin(1.3 * t)
    du_of_t = lambda t: 0.25 + 1.17 * jnp.cos(1.3 * t)
    ts = jnp.linspace(0.0, 6.0, 13)
    ys, expected = (np.asarray(x) for x in state_along(frame, u_of_t, du_of_t, ts))
    us = np.asarray(u_of_t(ts))
    assert np.ptp(us) > 1.0 and np.any(np.diff(us) < 0)  # backwards too
    np.testing.assert_allclose(ys, expected, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(ys, axis=1), 1.0, atol=1e-10)


@eqx.filter_jit
def point_rates(frame, u, du):
    """jvp of point(u, N1) (and of Pbar there) with tangent (u', state_rate), and of point(u, init_state(u))."""
    n = frame.init_state(u)
    rate = frame.state_rate(frame.point(u, n), n, du)
    _, d_state = jax.jvp(lambda v, m: frame.point(v, m), (u, n), (du, rate))
    _, d_u = jax.jvp(lambda v: frame.point(v, frame.init_state(v)), (u,), (du,))
    P = lambda v, m: frame.coordinate_matrix(frame.point(v, m), jnp.array([0.0, 0.1, -0.2]))
    _, dP = jax.jvp(P, (u, n), (du, rate))
    return d_state, d_u, dP


@pytest.mark.parametrize("curve,u", [(INFLECTION, 0.0), (INFLECTION, 0.35), (LINE, 0.5)])
def test_jvp_of_point_with_the_state_rate_is_the_derivative_along_u(curve, u):
    """jax.jvp of point(u, N1) with tangent (u', state_rate) is finite where kappa = 0 and equals
    u' d/du point(u, init_state(u)) - what the controller differentiates."""
    frame = RotationMinimizingFrame(curve, u_ref=-0.6)
    d_state, d_u, dP = point_rates(frame, jnp.asarray(u), jnp.asarray(0.7))
    for a, b in zip(jax.tree.leaves(d_state), jax.tree.leaves(d_u)):
        assert np.all(np.isfinite(np.asarray(a)))
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-10)
    assert np.all(np.isfinite(np.asarray(dP)))


@eqx.filter_jit
def axes_at(frame, u, state):
    pt = frame.point(u, state)
    return jnp.stack([pt.T, pt.N1, pt.N2]), pt.k1, pt.k2


def test_point_removes_drift_of_the_state():
    """A state that drifted off the unit normal (scaled, tilted towards T) gives the same frame."""
    frame = RotationMinimizingFrame(INFLECTION, u_ref=-1.0)
    for u in [-0.3, 0.0, 0.6]:
        n = init_states(frame, jnp.asarray([u]))[0]
        Q, k1, k2 = (np.asarray(x) for x in axes_at(frame, jnp.asarray(u), n))
        for drifted in (1.3 * n + 0.2 * Q[0], 0.9 * n - 0.05 * Q[0]):
            Qd, k1d, k2d = (np.asarray(x) for x in axes_at(frame, jnp.asarray(u), drifted))
            np.testing.assert_allclose(Qd, Q, atol=1e-15)
            np.testing.assert_allclose([k1d, k2d], [k1, k2], atol=1e-15)
        np.testing.assert_allclose(Q[1], n, atol=1e-10)  # the transported state itself stays a unit normal


# ---------------------------------------------------------------- the controller along the motion


def fd4(f, h):
    """Fourth-order central difference of f at 0."""
    return (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)


@eqx.filter_jit
def reference_and_difference(loop, t, state, h):
    """theta'_ref, theta''_ref, u', N1' of the loop's signals, and a finite difference of theta'_ref
    along t -> (t, theta + t theta', s + t s', u + t u', N1 + t N1') (only first derivatives matter)."""
    sig = loop.signals(t, state)
    kin, theta, dtheta = loop.controller.kinematic, state.plant.theta, state.plant.dtheta
    ref = lambda e: kin.theta_dot_ref(loop.controller.model, t + e, theta + e * dtheta, state.s + e * sig.ds,
                                      state.u + e * sig.du, state.frame + e * sig.dframe)
    return sig.theta_dot_ref, sig.theta_ddot_ref, sig.du, sig.dframe, ref(0.0), fd4(ref, h)


@pytest.mark.parametrize("u0", [0.0, 0.15])
def test_theta_ddot_ref_is_the_time_derivative_along_the_motion_at_an_inflection(u0):
    """theta''_ref of the loop (jvp of (36) with the frame state's rate as its tangent) against a
    finite difference of theta'_ref along the motion, at kappa = 0 (u = 0) and next to it."""
    frame = RotationMinimizingFrame(INFLECTION, u_ref=-1.0)
    kin = KinematicController(frame=frame, reference=Reference(Linear(0.2), q2d=0.01, q3d=-0.02),
                              kp=jnp.array([0.5, 0.4, 0.3]))
    dyn = DynamicController(model=RTR(), kinematic=kin, kd=jnp.array([50.0, 35.0, 60.0]))
    loop = ClosedLoop(plant=RigidBodyPlant(RTR()), controller=dyn)
    n0 = init_states(frame, jnp.asarray([u0]))[0]
    pt = frame.point(jnp.asarray(u0), n0)
    theta, ok = RTR().inverse_kinematics(pt.r + 0.05 * pt.N1 - 0.03 * pt.N2, "up")
    assert bool(ok)
    state = LoopState(plant=JointState(theta, jnp.asarray(RNG.normal(size=3))), s=jnp.asarray(1.3), u=jnp.asarray(u0),
                      frame=n0)
    ref, dref, du, dframe, ref_0, fd = (np.asarray(x) for x in reference_and_difference(loop, jnp.asarray(2.0), state, 1e-3))
    assert abs(du) > 1e-2
    assert (np.linalg.norm(dframe) > 1e-3) == (u0 != 0.0)  # N1' = -(N1, dT/du) T u' vanishes where r'' = 0
    np.testing.assert_allclose(ref, ref_0, atol=1e-14)
    assert np.all(np.isfinite(dref)) and np.max(np.abs(dref)) > 1e-2
    np.testing.assert_allclose(dref, fd, rtol=1e-7, atol=1e-9)


# ---------------------------------------------------------------- the initial normal refused


def test_a_normal_parallel_to_the_tangent_is_refused():
    T0 = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)  # the paper's helix at s = 0
    with pytest.raises(ValueError, match="parallel to the path tangent"):
        RotationMinimizingFrame(helix(), normal=(0.0, 2.0, 2.0))
    with pytest.raises(ValueError, match="parallel"):
        RotationMinimizingFrame(Helix(), normal=T0 + 0.05 * np.array([1.0, 0.0, 0.0]))  # |T x n| = 0.05 |n|
    RotationMinimizingFrame(Helix(), normal=T0 + 0.2 * np.array([1.0, 0.0, 0.0]))  # ~11 deg off T: accepted
    good = RotationMinimizingFrame(Helix(), normal=(0.0, 0.0, 1.0))
    changed = eqx.tree_at(lambda f: f.normal, good, jnp.array([0.0, -1.0, -1.0]))  # bypasses __init__
    with pytest.raises(ValueError, match="parallel"):
        changed.check()

    @jax.jit
    def traced(normal):  # built inside a trace: no exception possible; NaN state, frame does not exist
        f = RotationMinimizingFrame(Helix(), normal=normal)
        n = f.init_state(1.0)
        return n, f.exists_at(f.point(1.0, n))

    n, exists = traced(jnp.array([0.0, 1.0, 1.0]))
    assert np.all(np.isnan(np.asarray(n))) and not bool(exists)
    n, exists = traced(jnp.array([0.0, 0.0, 1.0]))
    assert np.all(np.isfinite(np.asarray(n))) and bool(exists)


# ---------------------------------------------------------------- closed loops


def rmf_run(*overrides):
    """A bundled scenario's loop with its Frenet frame replaced by the rotation-minimizing frame
    (u_ref = the path's u0), started by the ordinary start check, and its columns."""
    scenario, label = load_scenario("paper-linear", list(overrides))
    scenario, loop = build_loop(scenario, label)
    frenet = loop.frame
    frame = RotationMinimizingFrame(frenet.curve, tube=frenet.tube, u_ref=path_u0(scenario))
    loop = eqx.tree_at(lambda l: l.controller.kinematic.frame, loop, frame)
    state0 = initial_state(loop, **start_arguments(scenario))
    sim = scenario.simulation
    return loop, Columns(simulate(loop, state0, t_end=sim.t_end, output_dt=sim.output_dt, max_steps=sim.max_steps))


@eqx.filter_jit
def _distances(curve, ps, us):
    return jax.vmap(lambda p, u: (lambda pr: (pr.distance, pr.u))(project(curve, p, u - 1.0, u + 1.0)))(ps, us)


@eqx.filter_jit
def _transported_states(frame, us):
    return jax.vmap(frame.init_state)(us)


def _check_foot_and_state(loop, r):
    """The integrated foot point is the orthogonal projection and the integrated N1 the transported one."""
    p = np.column_stack([r["x"], r["y"], r["z"]])
    dist, u_proj = (np.asarray(x) for x in _distances(loop.frame.curve, jnp.asarray(p), jnp.asarray(r["u_path"])))
    np.testing.assert_allclose(u_proj, r["u_path"], atol=1e-8)
    np.testing.assert_allclose(np.asarray(_transported_states(loop.frame, jnp.asarray(r["u_path"]))),
                               r.states.frame, atol=1e-8)
    assert np.max(np.abs(r["q1"])) < 1e-9
    return dist


@pytest.mark.slow
def test_closed_loop_on_the_helix_approaches_the_path_at_rate_kp():
    kp = 0.05
    loop, r = rmf_run("simulation.t_end=150", "simulation.output_dt=1")
    assert r.status == "done"
    dist = _check_foot_and_state(loop, r)
    np.testing.assert_allclose(dist[0], np.hypot(0.1, 0.1), rtol=1e-12)  # the offset (0.1, 0.1) in (N1, N2)
    use = r.t >= 30  # after the dynamic transient
    slope = np.polyfit(r.t[use], np.log(dist[use]), 1)[0]
    assert abs(slope + kp) < 1e-4 * kp, slope
    np.testing.assert_allclose(dist[use], dist[use][0] * np.exp(-kp * (r.t[use] - r.t[use][0])), rtol=1e-4)
    assert np.all(np.diff(r["V"]) <= 1e-13 * r["V"][0])


def test_the_frames_figure_shows_the_frenet_flip_at_an_inflection():
    """plots.frames_figure on a planar S-curve: the Frenet normal's angle in (N1, N2) is constant
    on each side of the inflection and jumps by 180 degrees across it."""
    import matplotlib

    matplotlib.use("Agg")
    from pathfollow.plots import frames_figure

    curve = ParametricCurve(x=lambda u: 1.2 + 0.1 * jnp.sin(3 * u - 2), y=lambda u: u - 0.75, z=lambda u: 0.4 + 0.2 * u)
    frame = RotationMinimizingFrame(curve)
    u = jnp.linspace(0.0, 1.4, 141)
    g = jax.vmap(lambda v: frame.point(v, frame.init_state(v)))(u)
    f = jax.vmap(FrenetFrame(curve=curve).point)(u)
    fig = frames_figure(f, g, np.asarray(u))
    angle = np.asarray(fig.axes[-1].get_lines()[0].get_ydata(), dtype=float)
    before, after = angle[np.asarray(u) < 0.6], angle[np.asarray(u) > 0.75]
    assert np.ptp(before) < 1e-6 and np.ptp(after) < 1e-6
    assert abs(abs(before[0] - after[0]) - 180.0) < 1e-6
