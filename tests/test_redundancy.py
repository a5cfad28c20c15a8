"""Arms with more joints than the position task (n > 3): theta'_ref = A^+ v + (I - A^+ A) z meets the
task exactly (A theta'_ref = v), the secondary objective moves only the null space, and the damped
inverse follows its rule - on an RTRR arm (the paper's RTR with a fourth, revolute wrist in the
vertical plane), built from its energies. The closed loop with 7 joints (V, V', the decay at K_p)
is tests/test_scenario_arms.py's Panda run."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pathfollow.control import (
    AwayFromLimits,
    DampedPseudoInverse,
    KinematicController,
    Manipulability,
    NoSecondary,
    Quadratic,
    Reference,
    TowardsPosture,
)
from pathfollow.geometry import FrenetFrame, Helix
from pathfollow.robots import EnergyArm, damped_least_squares, stick_kinetic_energy

L2, L3, L4, M2, M3, M4, G = 0.9, 0.6, 0.4, 20.0, 15.0, 5.0, 9.81


def rtrr() -> EnergyArm:
    def ends(th):
        t1, t2, t3, t4 = th
        radial = jnp.array([jnp.cos(t1), jnp.sin(t1), 0.0])
        up = jnp.array([0.0, 0.0, 1.0])
        a2 = t2 * up
        b2 = a2 + L2 * radial
        b3 = b2 + L3 * (jnp.cos(t3) * radial + jnp.sin(t3) * up)
        b4 = b3 + L4 * (jnp.cos(t3 + t4) * radial + jnp.sin(t3 + t4) * up)
        return a2, b2, b3, b4

    def kinetic(th, dth):
        a2, b2, b3, b4 = jax.jvp(ends, (th,), (dth,))[1]
        return stick_kinetic_energy(M2, a2, b2) + stick_kinetic_energy(M3, b2, b3) + stick_kinetic_energy(M4, b3, b4)

    def potential(th):
        a2, b2, b3, b4 = ends(th)
        return G * (M2 * (a2[2] + b2[2]) + M3 * (b2[2] + b3[2]) + M4 * (b3[2] + b4[2])) / 2

    return EnergyArm(dof=4, position=lambda th: ends(th)[3], kinetic=kinetic, potential=potential)


ARM = rtrr()
FRAME = FrenetFrame(Helix(radius=1.2, rise=0.5))
REFERENCE = Reference(Quadratic(0.0, 0.08, 0.0))
KP = jnp.array([0.2, 0.3, 0.25])
RNG = np.random.default_rng(8)


def controller(secondary):
    return KinematicController(frame=FRAME, reference=REFERENCE, kp=KP, secondary=secondary)


def near_path_state(u, q2, q3, seed):
    """Joints that put the tool at r(u) + q2 N + q3 B, by damped least squares from `seed` turned
    towards the point (a seed on the far side of the vertical axis is a saddle of the distance)."""
    f = FRAME.point(jnp.asarray(u))
    p = f.r + q2 * f.N1 + q3 * f.N2
    seed = np.array(seed, dtype=float)
    seed[0] = np.arctan2(float(p[1]), float(p[0]))
    theta, ok = damped_least_squares(ARM, p, jnp.asarray(seed))
    assert bool(ok)
    return np.asarray(theta)


@eqx.filter_jit
def _task(kin, t, theta, s, u):
    point, _, q, _, v = kin.path_state(ARM, t, theta, s, u)
    A = kin.frame.coordinate_matrix(point, q) @ ARM.jacobian(theta)
    return A, v, kin.theta_dot_ref(ARM, t, theta, s, u)


@pytest.mark.parametrize("secondary", [NoSecondary(), TowardsPosture(gain=2.0), Manipulability(gain=3.0),
                                       AwayFromLimits(gain=1.0)], ids=lambda s: type(s).__name__)
def test_the_task_is_met_exactly_and_the_secondary_moves_the_null_space(secondary):
    kin, plain = controller(secondary), controller(NoSecondary())
    moved = 0.0
    for _ in range(5):
        u = RNG.uniform(0.5, 5.0)
        theta = near_path_state(u, *RNG.uniform(-0.1, 0.1, 2), seed=[0.3, 0.2, 0.6, -0.8] + RNG.normal(scale=0.05, size=4))
        args = (jnp.asarray(RNG.uniform(0, 50)), jnp.asarray(theta), jnp.asarray(RNG.uniform(0, 3)), jnp.asarray(u))
        A, v, ref = (np.asarray(x) for x in _task(kin, *args))
        np.testing.assert_allclose(A @ ref, v, rtol=0, atol=1e-9 * max(1.0, np.abs(v).max()))
        base = np.asarray(_task(plain, *args)[2])
        # the minimum-norm solution is orthogonal to the null space; the secondary adds a null-space part
        _, _, vt = np.linalg.svd(A)
        null = vt[3:].T
        np.testing.assert_allclose(null.T @ base, 0.0, atol=1e-10)
        moved = max(moved, np.abs(A @ (ref - base)).max())
        assert np.abs(A @ (ref - base)).max() < 1e-9
    assert moved < 1e-9


def test_the_secondary_objective_changes_the_joint_velocities():
    u, theta = 2.0, near_path_state(2.0, 0.05, 0.02, seed=[0.3, 0.2, 0.6, -0.8])
    args = (jnp.asarray(1.0), jnp.asarray(theta), jnp.asarray(0.5), jnp.asarray(u))
    a = np.asarray(_task(controller(NoSecondary()), *args)[2])
    b = np.asarray(_task(controller(TowardsPosture(gain=2.0)), *args)[2])
    assert np.abs(a - b).max() > 1e-2


def test_the_damped_inverse_follows_its_rule():
    inv = DampedPseudoInverse(threshold=0.1, max_damping=0.05)
    A = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 0.5, 0]])  # sigma_min = 0.5 > threshold
    assert float(inv.damping(jnp.asarray(A))) == 0.0
    np.testing.assert_allclose(np.asarray(inv(jnp.asarray(A))), np.linalg.pinv(A), atol=1e-14)
    for sigma in (0.08, 0.05, 0.0):
        A[2, 2] = sigma
        lam2 = 0.05**2 * (1 - (sigma / 0.1) ** 2) ** 2
        assert float(inv.damping(jnp.asarray(A))) == pytest.approx(lam2, rel=1e-12, abs=1e-18)
        expected = A.T @ np.linalg.inv(A @ A.T + lam2 * np.eye(3))
        np.testing.assert_allclose(np.asarray(inv(jnp.asarray(A))), expected, atol=1e-12)
