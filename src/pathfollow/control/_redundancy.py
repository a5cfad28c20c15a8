"""Redundancy resolution for arms with more joints than the 3-D position task (n > 3):
theta'_ref = A^+ v + (I - A^+ A) z with A = Pbar J (3 x n), A^+ a damped pseudo-inverse and z the
gradient of a secondary objective w(theta) moved in the null space of the task (Galicki, the
paper's reference [3]; Nakamura's damped least squares near singularities)."""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..geometry import inverse_small, matmul_small
from ..robots import AbstractArm


class DampedPseudoInverse(eqx.Module):
    """A^+ = A^T (A A^T + lambda^2 I)^-1 with lambda^2 = max_damping^2 (1 - (sigma/threshold)^2)^2
    where the smallest singular value sigma of A is below `threshold`, else 0 (the exact
    Moore-Penrose inverse: A A^+ = I, the task is met exactly). The rule is continuous with a
    continuous derivative at sigma = threshold, so theta''_ref (a jvp) stays bounded."""

    threshold: Float[Array, ""] = 1e-2
    max_damping: Float[Array, ""] = 1e-2

    def damping(self, A) -> Float[Array, ""]:
        sigma2 = jnp.maximum(jnp.linalg.eigvalsh(matmul_small(A, A.T))[0], 0.0)
        x = jnp.clip(1.0 - sigma2 / self.threshold**2, 0.0, 1.0)
        return self.max_damping**2 * x**2

    def __call__(self, A) -> Float[Array, "n 3"]:
        m = A.shape[0]
        return matmul_small(A.T, inverse_small(matmul_small(A, A.T) + self.damping(A) * jnp.eye(m)))


class AbstractSecondaryObjective(eqx.Module):
    """z(theta) = gain grad w(theta): the joint velocity a redundant arm moves with in the null
    space of its task, up the objective w (`value`, written to trajectory.csv as w_nullspace)."""

    @abc.abstractmethod
    def value(self, arm: AbstractArm, theta) -> Float[Array, ""]:
        """The objective w(theta) that z climbs."""

    def __call__(self, arm: AbstractArm, theta) -> Float[Array, " n"]:
        return self.gain * arm.pullback(theta, jax.grad(lambda th: self.value(arm, th))(theta))


class NoSecondary(AbstractSecondaryObjective):
    """z = 0: the minimum-norm joint velocities (w = 0)."""

    def value(self, arm, theta):
        return jnp.zeros((), dtype=theta.dtype)

    def __call__(self, arm, theta):
        return jnp.zeros(arm.n_joints, dtype=theta.dtype)


class AwayFromLimits(AbstractSecondaryObjective):
    """z = gain grad w, w = -1/2 sum ((theta_i - c_i) / h_i)^2 with c, h the middle and half-width
    of joint i's range (joints without limits contribute nothing)."""

    gain: Float[Array, ""] = 1.0

    def _centre_and_half_width(self, arm):
        lo, hi = arm.joint_limits()
        finite = jnp.isfinite(lo) & jnp.isfinite(hi)
        return finite, jnp.where(finite, 0.5 * (lo + hi), 0.0), jnp.where(finite, 0.5 * (hi - lo), 1.0)

    def value(self, arm, theta):
        finite, c, h = self._centre_and_half_width(arm)
        return -0.5 * jnp.sum(jnp.where(finite, ((theta - c) / h) ** 2, 0.0))

    def __call__(self, arm, theta):
        finite, c, h = self._centre_and_half_width(arm)
        return arm.pullback(theta, jnp.where(finite, -self.gain * (theta - c) / h**2, 0.0))


class TowardsPosture(AbstractSecondaryObjective):
    """z = -gain (theta - home), w = -1/2 |theta - home|^2, home the arm's home posture (`arm.home`,
    zeros if it has none)."""

    gain: Float[Array, ""] = 1.0

    def _home(self, arm, theta):
        home = getattr(arm, "home", None)
        return jnp.zeros_like(theta) if home is None else home

    def value(self, arm, theta):
        return -0.5 * jnp.sum((theta - self._home(arm, theta)) ** 2)

    def __call__(self, arm, theta):
        return -self.gain * arm.pullback(theta, theta - self._home(arm, theta))


class Manipulability(AbstractSecondaryObjective):
    """z = gain grad w, w = sqrt(det(J J^T)) (Yoshikawa's manipulability of the position task)."""

    gain: Float[Array, ""] = 1.0

    def value(self, arm, theta):
        J = arm.jacobian(theta)
        return jnp.sqrt(jnp.maximum(jnp.linalg.det(J @ J.T), 0.0))


#: `[controller] nullspace` names
SECONDARY = {"none": NoSecondary, "joint-limits": AwayFromLimits, "posture": TowardsPosture,
             "manipulability": Manipulability}
