"""Geometry oracles: the helix's closed-form frame against the generic autodiff frame, the
Serret-Frenet equations (6) by differentiation, the projection (7) against a brute-force
dense search, and arc length against scipy quadrature."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

import pathfollow  # noqa: F401  (turns on 64-bit floats)
from pathfollow.geometry import (
    AbstractCurve,
    Helix,
    ParametricCurve,
    arc_length,
    parameter_at_arc_length,
    project,
)

RNG = np.random.default_rng(20150901)

HELIX_SHAPES = [(1.0, 1.0), (0.7, 0.25), (2.0, -3.0)]  # (radius, rise); rise < 0: left-handed
HELIX_US = [-1.3, 0.4, 11.0]


def helix_as_parametric(a, b):
    """The same map u -> r(u) as Helix(a, b), but with the frame by autodiff."""
    c = float(np.hypot(a, b))
    return ParametricCurve(
        x=lambda u: a * jnp.cos(u / c), y=lambda u: a * jnp.sin(u / c), z=lambda u: b * u / c
    )


# A non-arc-length curve with kappa > 0 everywhere ((r' x r'')_z = 2) and varying kappa, tau.
def _wobbly(xp):
    return (
        lambda u: 2.0 * xp.cos(u),
        lambda u: xp.sin(u),
        lambda u: 0.3 * u + 0.1 * xp.sin(2.0 * u),
    )


WOBBLY = ParametricCurve(*_wobbly(jnp))


def wobbly_np(u):
    fx, fy, fz = _wobbly(np)
    return np.stack([fx(u), fy(u), fz(u) + 0.0 * u], axis=-1)


def wobbly_np_d1(u):
    return np.stack([-2.0 * np.sin(u), np.cos(u), 0.3 + 0.2 * np.cos(2.0 * u)], axis=-1)


def helix_np(a, b, u):
    c = np.hypot(a, b)
    return np.stack([a * np.cos(u / c), a * np.sin(u / c), b * u / c + 0.0 * u], axis=-1)


def helix_np_d1(a, b, u):
    c = np.hypot(a, b)
    return np.stack([-a * np.sin(u / c), a * np.cos(u / c), b + 0.0 * u], axis=-1) / c


@eqx.filter_jit
def _frame_arrays(curve: AbstractCurve, u):
    f = curve.frenet(u)
    return f.r, f.Q, f.kappa, f.tau, f.speed


@eqx.filter_jit
def _generic_frame_arrays(curve: AbstractCurve, u):
    f = AbstractCurve.frenet(curve, u)  # the autodiff frame, bypassing any closed-form override
    return f.r, f.Q, f.kappa, f.tau, f.speed


@eqx.filter_jit
def _frame_and_dQ_du(curve: AbstractCurve, u):
    """Q, W, speed and dQ/du by forward-mode differentiation of the frame."""
    f = curve.frenet(u)
    dQ = jax.jacfwd(lambda v: curve.frenet(v).Q)(u)
    return f.Q, f.W, f.speed, dQ


# ---------------------------------------------------------------- frame: closed form vs autodiff


@pytest.mark.parametrize("a,b", HELIX_SHAPES)
def test_helix_closed_form_frame_matches_autodiff_frame(a, b):
    h = Helix(radius=a, rise=b)
    par = helix_as_parametric(a, b)
    c2 = a * a + b * b
    for u in HELIX_US:
        u = jnp.asarray(u)
        r, Q, kappa, tau, speed = _frame_arrays(h, u)
        for other in (_generic_frame_arrays(h, u), _frame_arrays(par, u)):
            r_o, Q_o, kappa_o, tau_o, speed_o = other
            np.testing.assert_allclose(r, r_o, atol=1e-13)
            np.testing.assert_allclose(Q, Q_o, atol=1e-12)
            np.testing.assert_allclose(kappa, kappa_o, atol=1e-12)
            np.testing.assert_allclose(tau, tau_o, atol=1e-12)
            np.testing.assert_allclose(speed, speed_o, atol=1e-13)
        # textbook values for a circular helix: kappa = a / c^2, tau = b / c^2
        np.testing.assert_allclose(kappa, a / c2, rtol=1e-14)
        np.testing.assert_allclose(tau, b / c2, rtol=1e-14)
        np.testing.assert_allclose(speed, 1.0, rtol=1e-14)


def test_paper_helix_curvature_and_torsion_are_one_half():
    r, Q, kappa, tau, speed = _frame_arrays(Helix(), jnp.asarray(0.7))
    assert abs(float(kappa) - 0.5) < 1e-15
    assert abs(float(tau) - 0.5) < 1e-15
    # r(s) = (cos(s/sqrt2), sin(s/sqrt2), s/sqrt2) (42)
    s = 0.7 / np.sqrt(2.0)
    np.testing.assert_allclose(r, [np.cos(s), np.sin(s), s], atol=1e-15)


# ---------------------------------------------------------------- Serret-Frenet equations (6)


@pytest.mark.parametrize("a,b", HELIX_SHAPES)
def test_serret_frenet_equations_on_helix(a, b):
    h = Helix(radius=a, rise=b)
    for u in HELIX_US[:3]:
        Q, W, speed, dQ = _frame_and_dQ_du(h, jnp.asarray(u))
        np.testing.assert_allclose(dQ / speed, Q @ W, atol=1e-12)
        assert np.max(np.abs(dQ)) > 1e-3  # the frame does turn


def test_serret_frenet_equations_on_non_arc_length_curve():
    for u in [0.0, 0.8, 2.1, 3.9, 5.5]:
        Q, W, speed, dQ = _frame_and_dQ_du(WOBBLY, jnp.asarray(u))
        assert abs(float(speed) - 1.0) > 1e-2  # really not by arc length here
        np.testing.assert_allclose(dQ / speed, Q @ W, atol=1e-11)
        # W is the Frenet matrix: kappa, tau from the closed-form reparametrisation-invariant formulas
        d1 = wobbly_np_d1(u)
        d2 = np.array([-2.0 * np.cos(u), -np.sin(u), -0.4 * np.sin(2.0 * u)])
        d3 = np.array([2.0 * np.sin(u), -np.cos(u), -0.8 * np.cos(2.0 * u)])
        cr = np.cross(d1, d2)
        np.testing.assert_allclose(W[1, 0], np.linalg.norm(cr) / np.linalg.norm(d1) ** 3, rtol=1e-12)
        np.testing.assert_allclose(W[2, 1], cr @ d3 / (cr @ cr), rtol=1e-12)


@pytest.mark.parametrize(
    "curve,us",
    [(Helix(), [0.0, 1.0, 7.0]), (Helix(radius=0.4, rise=-1.2), [0.3]), (WOBBLY, [0.0, 1.7, 4.4])],
)
def test_frame_is_orthonormal_and_right_handed(curve, us):
    for u in us:
        r, Q, kappa, tau, speed = _frame_arrays(curve, jnp.asarray(u))
        np.testing.assert_allclose(Q.T @ Q, np.eye(3), atol=1e-13)
        np.testing.assert_allclose(np.linalg.det(Q), 1.0, atol=1e-13)
        np.testing.assert_allclose(np.cross(Q[:, 0], Q[:, 1]), Q[:, 2], atol=1e-13)
        assert float(kappa) > 0


# ---------------------------------------------------------------- projection (7)


@eqx.filter_jit
def _project(curve, p, lo, hi):
    return project(curve, p, lo, hi)


def brute_force_foot(position_np, p, lo, hi, n=1_000_000):
    """argmin_u |p - r(u)|^2 by dense sampling, then dense sampling again around the winner."""
    us = np.linspace(lo, hi, n)
    i = int(np.argmin(np.sum((position_np(us) - p) ** 2, axis=1)))
    h = (hi - lo) / (n - 1)
    us2 = np.linspace(us[i] - 2 * h, us[i] + 2 * h, 100_001)
    return float(us2[np.argmin(np.sum((position_np(us2) - p) ** 2, axis=1))])


def _near_points(frame_fn, us, max_offset):
    pts = []
    for u in us:
        r, Q, *_ = frame_fn(jnp.asarray(u))
        q2, q3 = RNG.uniform(-max_offset, max_offset, size=2)
        pts.append((u, np.asarray(r) + q2 * np.asarray(Q[:, 1]) + q3 * np.asarray(Q[:, 2])))
    return pts


def test_projection_on_helix_matches_brute_force():
    a, b = 1.0, 1.0
    h = Helix(radius=a, rise=b)
    lo, hi = -1.0, 9.0
    us = RNG.uniform(0.0, 8.0, size=4)
    for _, p in _near_points(lambda u: _frame_arrays(h, u), us, 0.5):
        # a little tangential noise too: the foot then differs from u_true
        p = p + RNG.normal(scale=0.05, size=3)
        pr = _project(h, jnp.asarray(p), lo, hi)
        u_bf = brute_force_foot(lambda u: helix_np(a, b, u), p, lo, hi)
        assert abs(float(pr.u) - u_bf) < 1e-6
        T = helix_np_d1(a, b, float(pr.u))
        r = helix_np(a, b, float(pr.u))
        assert abs(T @ (p - r)) < 1e-10
        assert abs(float(pr.residual)) < 1e-10
        np.testing.assert_allclose(float(pr.distance), np.linalg.norm(p - r), rtol=1e-12)
        assert bool(pr.inside_tube)


def test_projection_on_parametric_curve_matches_brute_force():
    lo, hi = 0.0, 6.0
    us = RNG.uniform(0.5, 5.5, size=4)
    for u_true, p in _near_points(lambda u: _frame_arrays(WOBBLY, u), us, 0.15):
        pr = _project(WOBBLY, jnp.asarray(p), lo, hi)
        u_bf = brute_force_foot(wobbly_np, p, lo, hi)
        assert abs(float(pr.u) - u_bf) < 1e-6
        # p was built in the normal plane at u_true, well inside the tube: that is the foot
        assert abs(float(pr.u) - u_true) < 1e-9
        d1 = wobbly_np_d1(float(pr.u))
        T = d1 / np.linalg.norm(d1)
        assert abs(T @ (p - wobbly_np(float(pr.u)))) < 1e-10
        assert bool(pr.inside_tube)


def test_projection_of_paper_helix_axis_is_unique_and_analytic():
    # distance^2 from (0, 0, z) to r(s) is 1 + (s/sqrt2 - z)^2: unique foot s = sqrt2 z, at
    # distance 1 = radius; kappa * distance = 1/2 < tube, so this point IS inside the tube.
    z = 2.3
    pr = _project(Helix(), jnp.array([0.0, 0.0, z]), -5.0, 10.0)
    assert abs(float(pr.u) - np.sqrt(2.0) * z) < 1e-9
    assert abs(float(pr.distance) - 1.0) < 1e-12
    assert abs(float(pr.kappa_distance) - 0.5) < 1e-12
    assert bool(pr.inside_tube)


def test_projection_far_from_path_is_outside_tube():
    # a flat helix (kappa ~ 1/radius): its axis is about at the centre of curvature
    flat = Helix(radius=1.0, rise=0.1)
    pr = _project(flat, jnp.array([0.0, 0.0, 0.3]), -5.0, 10.0)
    assert float(pr.kappa_distance) > 0.9
    assert not bool(pr.inside_tube)
    # far away from the paper's helix
    pr = _project(Helix(), jnp.array([5.0, 0.0, 0.0]), -5.0, 10.0)
    assert float(pr.kappa_distance) > 0.9
    assert not bool(pr.inside_tube)
    # a point near the path is inside (the same call can say yes)
    pr = _project(Helix(), jnp.array([1.05, 0.0, 0.0]), -5.0, 10.0)
    assert bool(pr.inside_tube)


ELLIPSE = ParametricCurve(x=lambda u: 2.0 * jnp.cos(u), y=lambda u: jnp.sin(u), z=lambda u: 0.0 * u)


@pytest.mark.parametrize("lo", [0.0, 0.2, 1.0])
def test_projection_ambiguous_foot_is_outside_tube(lo):
    # the centre of an ellipse is equally near to u = pi/2 and 3pi/2 (distance 1, kappa d = 1/4):
    # only the global-uniqueness test can reject it, wherever the search grid falls
    pr = _project(ELLIPSE, jnp.zeros(3), lo, lo + 2 * np.pi)
    assert abs(float(pr.distance) - 1.0) < 1e-12
    assert float(pr.kappa_distance) < 0.9
    assert abs(float(pr.runner_up) - 1.0) < 1e-9
    assert not bool(pr.inside_tube)
    # move the point a little towards u = pi/2: now that foot is unique
    pr = _project(ELLIPSE, jnp.array([0.0, 0.01, 0.0]), lo, lo + 2 * np.pi)
    assert abs(float(pr.u) - np.pi / 2) < 1e-9
    assert abs(float(pr.runner_up) - 1.01) < 1e-9
    assert bool(pr.inside_tube)


# ---------------------------------------------------------------- arc length


def _speed_np(u):
    return float(np.linalg.norm(wobbly_np_d1(u)))


def test_arc_length_of_helix_is_the_parameter_difference():
    assert abs(float(arc_length(Helix(radius=0.7, rise=0.25), 0.3, 4.1)) - 3.8) < 1e-10


@pytest.mark.parametrize("u_a,u_b", [(0.0, 2.5), (3.0, 0.5)])
def test_arc_length_matches_quad_and_round_trips(u_a, u_b):
    ref, err = quad(_speed_np, u_a, u_b, epsabs=1e-13, epsrel=1e-13, limit=200)
    s = float(arc_length(WOBBLY, u_a, u_b))
    assert abs(s - ref) < 1e-9 * max(1.0, abs(ref))
    u_back = float(parameter_at_arc_length(WOBBLY, u_a, s))
    assert abs(u_back - u_b) < 1e-9


def test_parameter_at_arc_length_matches_quad():
    u_c = float(parameter_at_arc_length(WOBBLY, 1.0, 1.7))
    ref_c, _ = quad(_speed_np, 1.0, u_c, epsabs=1e-13, epsrel=1e-13)
    assert abs(ref_c - 1.7) < 1e-9
    assert float(parameter_at_arc_length(WOBBLY, 1.0, 0.0)) == 1.0
    assert float(arc_length(WOBBLY, 2.0, 2.0)) == 0.0


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_small_solves_agree_with_lu_values_and_derivatives(n):
    """geometry.solve_small / inverse_small (Cramer's rule up to 3 x 3) against jnp.linalg.solve:
    vector and matrix right-hand sides, and the forward-mode derivative (what theta''_ref uses)."""
    from pathfollow.geometry import inverse_small, solve_small

    rng = np.random.default_rng(n)
    A = jnp.asarray(rng.normal(size=(n, n)) + 2 * np.eye(n))
    b, B = jnp.asarray(rng.normal(size=n)), jnp.asarray(rng.normal(size=(n, 2)))
    dA, db = jnp.asarray(rng.normal(size=(n, n))), jnp.asarray(rng.normal(size=n))
    np.testing.assert_allclose(solve_small(A, b), jnp.linalg.solve(A, b), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(solve_small(A, B), jnp.linalg.solve(A, B), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(inverse_small(A) @ A, np.eye(n), atol=1e-13)
    ours = jax.jvp(solve_small, (A, b), (dA, db))[1]
    lu = jax.jvp(jnp.linalg.solve, (A, b), (dA, db))[1]
    np.testing.assert_allclose(ours, lu, rtol=1e-12, atol=1e-13)
    with pytest.raises(ValueError, match="square A"):
        solve_small(A[:, :1], b) if n > 1 else solve_small(jnp.ones((1, 2)), b)


@pytest.mark.parametrize("sa,sb", [((3, 7), (7,)), ((3, 7), (7, 3)), ((7,), (7, 3)), ((7, 3), (3,)), ((6, 6), (6, 6)),
                                   ((7,), (7,)), ((3, 9), (9, 2)), ((2, 3, 3), (3, 3))])
def test_matmul_small_is_matmul(sa, sb):
    """geometry.matmul_small (a short contraction written out, a long one or a batch as `@`) against
    NumPy's matmul, values and forward-mode derivative (the law's theta''_ref is a jvp through it)."""
    from pathfollow.geometry import matmul_small

    rng = np.random.default_rng(len(sa) * 10 + sa[-1])
    a, b, da, db = (jnp.asarray(rng.normal(size=s)) for s in (sa, sb, sa, sb))
    np.testing.assert_allclose(matmul_small(a, b), np.asarray(a) @ np.asarray(b), rtol=1e-14, atol=1e-14)
    ours = jax.jvp(matmul_small, (a, b), (da, db))[1]
    np.testing.assert_allclose(ours, np.asarray(da) @ np.asarray(b) + np.asarray(a) @ np.asarray(db), rtol=1e-13,
                               atol=1e-13)


@pytest.mark.parametrize("shape", [(3,), (1,), (8,), (9,), (4, 3), (2, 5, 6)])
def test_dot_small_is_the_sum_of_products_over_the_last_axis(shape):
    """geometry.dot_small (up to MATMUL_UNROLL terms written out, longer as a sum) against NumPy,
    values and forward-mode derivative."""
    from pathfollow.geometry import dot_small

    rng = np.random.default_rng(sum(shape))
    a, b, da, db = (jnp.asarray(rng.normal(size=shape)) for _ in range(4))
    np.testing.assert_allclose(dot_small(a, b), np.einsum("...i,...i->...", a, b), rtol=1e-14, atol=1e-14)
    ours = jax.jvp(dot_small, (a, b), (da, db))[1]
    np.testing.assert_allclose(ours, np.einsum("...i,...i->...", da, b) + np.einsum("...i,...i->...", a, db),
                               rtol=1e-13, atol=1e-13)
