"""RTR oracles: the closed form (41) against the Lagrangian of two homogeneous sticks by
autodiff, the skew symmetry (2), the erratum in M23 and C23, det J, inverse kinematics."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import pathfollow  # noqa: F401  (turns on 64-bit floats)
from pathfollow.robots import RTR, rtr_as_sticks

RNG = np.random.default_rng(41)

PARAMS = [
    dict(l2=0.9, l3=1.0, m2=20.0, m3=20.0, g=9.81),  # the paper's
    dict(l2=1.7, l3=0.45, m2=3.0, m3=11.0, g=9.81),
    dict(l2=0.35, l3=1.3, m2=7.5, m3=0.8, g=1.62),
]


def random_states(n):
    th = np.column_stack([RNG.uniform(-np.pi, np.pi, n), RNG.uniform(-1, 1, n), RNG.uniform(-np.pi, np.pi, n)])
    return th, RNG.normal(size=(n, 3))


@eqx.filter_jit
def dynamics(arm, theta, dtheta):
    M = arm.mass_matrix(theta)
    C = arm.coriolis(theta, dtheta)
    D = arm.gravity(theta)
    J = arm.jacobian(theta)
    Mdot = jax.jvp(arm.mass_matrix, (theta,), (dtheta,))[1]
    return M, C, D, J, arm.fk(theta), jax.jacfwd(arm.fk)(theta), Mdot, arm.bias(theta, dtheta)


@pytest.mark.parametrize("params", PARAMS)
def test_closed_form_equals_lagrangian_of_sticks(params):
    rtr = RTR(variant="physical", **params)
    sticks = rtr_as_sticks(**params)
    for theta, dtheta in zip(*random_states(6)):
        theta, dtheta = jnp.asarray(theta), jnp.asarray(dtheta)
        M, C, D, J, p, _, _, b = dynamics(rtr, theta, dtheta)
        M_s, C_s, D_s, J_s, p_s, _, _, b_s = dynamics(sticks, theta, dtheta)
        np.testing.assert_allclose(M, M_s, rtol=0, atol=1e-12 * max(1.0, np.abs(M_s).max()))
        np.testing.assert_allclose(C, C_s, rtol=0, atol=1e-12 * max(1.0, np.abs(C_s).max()))
        np.testing.assert_allclose(D, D_s, rtol=0, atol=1e-12 * max(1.0, np.abs(D_s).max()))
        np.testing.assert_allclose(J, J_s, rtol=0, atol=1e-12)
        np.testing.assert_allclose(p, p_s, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b, C_s @ dtheta + D_s, rtol=0, atol=1e-12 * max(1.0, np.abs(b).max()))


@pytest.mark.parametrize("variant", ["physical", "paper"])
def test_jacobian_fk_skew_symmetry_and_positive_mass(variant):
    for params in PARAMS[:2]:
        arm = RTR(variant=variant, **params)
        for theta, dtheta in zip(*random_states(5)):
            M, C, D, J, p, J_ad, Mdot, _ = dynamics(arm, jnp.asarray(theta), jnp.asarray(dtheta))
            np.testing.assert_allclose(J, J_ad, rtol=0, atol=1e-13)
            S = np.asarray(Mdot - 2 * C)
            np.testing.assert_allclose(S, -S.T, rtol=0, atol=1e-12 * max(1.0, np.abs(Mdot).max()))
            assert np.abs(Mdot).max() > 1e-3  # a real check: M does change along this motion
            np.testing.assert_allclose(M, M.T, rtol=0, atol=0)
            if variant == "physical" or params is PARAMS[0]:  # see test_printed_mass_matrix_...
                assert np.linalg.eigvalsh(np.asarray(M)).min() > 0
            # the fk of section 5
            t1, t2, t3 = theta
            rho = params["l3"] * np.cos(t3) + params["l2"]
            np.testing.assert_allclose(
                p, [np.cos(t1) * rho, np.sin(t1) * rho, params["l3"] * np.sin(t3) + t2], atol=1e-14
            )
            # det J = -(l3 cos t3 + l2) l3 sin t3
            np.testing.assert_allclose(
                np.linalg.det(np.asarray(J)), -rho * params["l3"] * np.sin(t3), rtol=1e-12, atol=1e-14
            )


def test_paper_variant_differs_exactly_in_m23_and_c23_by_factor_l2():
    params = PARAMS[0]  # l2 = 0.9: the printed form must differ
    phys, paper = RTR(variant="physical", **params), RTR(variant="paper", **params)
    mask = np.ones((3, 3), bool)
    mask[1, 2] = mask[2, 1] = False
    for theta, dtheta in zip(*random_states(5)):
        theta, dtheta = jnp.asarray(theta), jnp.asarray(dtheta)
        M, C, D, J, *_ = dynamics(phys, theta, dtheta)
        Mp, Cp, Dp, Jp, *_ = dynamics(paper, theta, dtheta)
        l2, l3, m3, c3, s3 = params["l2"], params["l3"], params["m3"], np.cos(theta[2]), np.sin(theta[2])
        # corrected: M23 = m3 l3 cos(t3) / 2, C23 = -t3' m3 l3 sin(t3) / 2
        np.testing.assert_allclose(M[1, 2], 0.5 * m3 * l3 * c3, rtol=1e-14)
        np.testing.assert_allclose(C[1, 2], -0.5 * dtheta[2] * m3 * l3 * s3, rtol=1e-14)
        # as printed: a factor l2 more
        np.testing.assert_allclose(Mp[1, 2], l2 * M[1, 2], rtol=1e-14)
        np.testing.assert_allclose(Mp[2, 1], l2 * M[2, 1], rtol=1e-14)
        np.testing.assert_allclose(Cp[1, 2], l2 * C[1, 2], rtol=1e-14)
        assert abs(float(Mp[1, 2] - M[1, 2])) > 1e-3 * abs(c3)
        # everything else identical
        np.testing.assert_array_equal(np.asarray(M)[mask], np.asarray(Mp)[mask])
        np.testing.assert_array_equal(np.asarray(C)[mask], np.asarray(Cp)[mask])
        np.testing.assert_array_equal(D, Dp)
        np.testing.assert_array_equal(J, Jp)


def test_printed_mass_matrix_is_not_positive_definite_for_a_long_link_2():
    # M22 M33 - M23^2 = (m2 + m3) m3 l3^2 / 3 - (k cos t3)^2 with k = m3 l3 / 2 (physical: > 0
    # always, by Cauchy-Schwarz) or k = m3 l2 l3 / 2 (printed: < 0 at t3 = 0 once
    # l2^2 > 4 (m2 + m3) / (3 m3)) - one more sign that the printed M23 is not a kinetic energy
    params = PARAMS[1]
    assert params["l2"] ** 2 > 4 * (params["m2"] + params["m3"]) / (3 * params["m3"])
    theta, dtheta = jnp.array([0.2, 0.1, 0.0]), jnp.zeros(3)
    M_paper = dynamics(RTR(variant="paper", **params), theta, dtheta)[0]
    M_phys = dynamics(RTR(variant="physical", **params), theta, dtheta)[0]
    assert np.linalg.eigvalsh(np.asarray(M_paper)).min() < 0
    assert np.linalg.eigvalsh(np.asarray(M_phys)).min() > 0


def test_singularity_margin():
    arm = RTR()  # l2 = 0.9 < l3 = 1: both singular families exist
    margin = eqx.filter_jit(arm.singularity_margin)
    for t3 in (0.0, np.pi, -np.pi):
        assert float(margin(jnp.array([0.3, -0.2, t3]))) < 1e-12
    # l3 cos t3 + l2 = 0: the end-effector on the vertical axis
    assert float(margin(jnp.array([1.0, 0.5, np.arccos(-0.9)]))) < 1e-12
    assert float(margin(jnp.array([1.0, 0.5, 1.0]))) > 0.1
    # where the margin vanishes, det J does
    J = arm.jacobian(jnp.array([0.3, -0.2, np.arccos(-0.9)]))
    assert abs(float(jnp.linalg.det(J))) < 1e-12


@pytest.mark.parametrize("params", [PARAMS[0], dict(l2=2.0, l3=0.5)])
def test_inverse_kinematics_round_trip_and_reach(params):
    arm = RTR(**params)
    ik = arm.inverse_kinematics
    l2, l3 = arm.l2, arm.l3
    # the branch rho = l3 cos t3 + l2 > 0 (theta1 = atan2(y, x)): |t3| < arccos(-l2 / l3)
    t3_max = np.arccos(max(-l2 / l3, -1.0)) - 0.05
    for elbow, lo, hi in (("up", 0.05, t3_max), ("down", -t3_max, -0.05)):
        for _ in range(4):
            theta = np.array([RNG.uniform(-3.0, 3.0), RNG.uniform(-1, 1), RNG.uniform(lo, hi)])
            p = arm.fk(jnp.asarray(theta))
            th, ok = ik(p, elbow)
            assert bool(ok)
            np.testing.assert_allclose(arm.fk(th), p, atol=1e-12)
            np.testing.assert_allclose(th, theta, atol=1e-9)
            # the other branch reaches the same point with theta3 of the other sign
            th_o, ok_o = ik(p, "down" if elbow == "up" else "up")
            assert bool(ok_o)
            np.testing.assert_allclose(arm.fk(th_o), p, atol=1e-12)
            np.testing.assert_allclose(th_o[2], -theta[2], atol=1e-9)
    # out of reach: beyond l2 + l3, and (when l3 < l2) inside the hole rho < l2 - l3
    _, ok = ik(jnp.array([l2 + l3 + 0.05, 0.0, 0.3]), "up")
    assert not bool(ok)
    _, ok = ik(jnp.array([0.0, 0.0, 0.3]), "up")  # on the axis: theta1 undefined
    assert not bool(ok)
    if l3 < l2:
        _, ok = ik(jnp.array([0.0, l2 - l3 - 0.05, 0.3]), "down")
        assert not bool(ok)
    _, ok = ik(jnp.array([0.0, l2 + l3 - 1e-3, 0.3]), "up")
    assert bool(ok)


def test_invalid_variant_raises():
    with pytest.raises(ValueError, match="variant"):
        RTR(variant="printed")
