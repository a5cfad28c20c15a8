"""Redundancy resolution for arms with more joints than the 3-D position task (n > 3):
theta'_ref = A^+ v + (I - A^+ A) z with A = Pbar J (3 x n), A^+ a damped pseudo-inverse and z the
gradient of a secondary objective w(theta) moved in the null space of the task (Galicki, the
paper's reference [3]; Nakamura's damped least squares near singularities)."""

from __future__ import annotations

import abc
from typing import ClassVar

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
    space of its task, up the objective w (`value`, written to trajectory.csv as w_nullspace).
    `point` is the path's point at the foot point (`geometry.PathPoint`: r, T, ...), for an
    objective that follows the path (`HeadingAlongPath`); the others ignore it. The gradient is in
    theta (for a mobile base q, pulled back to eta: `AbstractArm.pullback`) with the point held."""

    #: whether the objective reads the path's point (a scenario refuses it where it has none)
    uses_point: ClassVar[bool] = False

    @abc.abstractmethod
    def value(self, arm: AbstractArm, theta, point=None) -> Float[Array, ""]:
        """The objective w(theta) that z climbs."""

    def __call__(self, arm: AbstractArm, theta, point=None) -> Float[Array, " n"]:
        return self.gain * arm.pullback(theta, jax.grad(lambda th: self.value(arm, th, point))(theta))


class NoSecondary(AbstractSecondaryObjective):
    """z = 0: the minimum-norm joint velocities (w = 0)."""

    def value(self, arm, theta, point=None):
        return jnp.zeros((), dtype=theta.dtype)

    def __call__(self, arm, theta, point=None):
        return jnp.zeros(arm.n_joints, dtype=theta.dtype)


class AwayFromLimits(AbstractSecondaryObjective):
    """z = gain grad w, w = -1/2 sum ((theta_i - c_i) / h_i)^2 with c, h the middle and half-width
    of joint i's range (joints without limits contribute nothing)."""

    gain: Float[Array, ""] = 1.0

    def _centre_and_half_width(self, arm):
        lo, hi = arm.joint_limits()
        finite = jnp.isfinite(lo) & jnp.isfinite(hi)
        return finite, jnp.where(finite, 0.5 * (lo + hi), 0.0), jnp.where(finite, 0.5 * (hi - lo), 1.0)

    def value(self, arm, theta, point=None):
        finite, c, h = self._centre_and_half_width(arm)
        return -0.5 * jnp.sum(jnp.where(finite, ((theta - c) / h) ** 2, 0.0))

    def __call__(self, arm, theta, point=None):
        finite, c, h = self._centre_and_half_width(arm)
        return arm.pullback(theta, jnp.where(finite, -self.gain * (theta - c) / h**2, 0.0))


class TowardsPosture(AbstractSecondaryObjective):
    """z = -gain (theta - home), w = -1/2 |theta - home|^2, home the arm's home posture (`arm.home`,
    zeros if it has none)."""

    gain: Float[Array, ""] = 1.0

    def _home(self, arm, theta):
        home = getattr(arm, "home", None)
        return jnp.zeros_like(theta) if home is None else home

    def value(self, arm, theta, point=None):
        return -0.5 * jnp.sum((theta - self._home(arm, theta)) ** 2)

    def __call__(self, arm, theta, point=None):
        return -self.gain * arm.pullback(theta, theta - self._home(arm, theta))


class Manipulability(AbstractSecondaryObjective):
    """z = gain grad w, w = sqrt(det(J J^T)) (Yoshikawa's manipulability of the position task)."""

    gain: Float[Array, ""] = 1.0

    def value(self, arm, theta, point=None):
        J = arm.jacobian(theta)
        return jnp.sqrt(jnp.maximum(jnp.linalg.det(J @ J.T), 0.0))


class ArmManipulability(AbstractSecondaryObjective):
    """z = gain grad w, w = sqrt(det(J_a J_a^T)): Yoshikawa's manipulability of the *arm* on a
    mobile base - J_a the tool point's velocity per unit arm joint rate (the last n_arm columns of
    J G, the wheels' columns left out) - so that the arm stays away from its own singularities
    (stretched out, folded) and the base carries the travel. On a fixed arm it is
    `Manipulability`. Its gradient by automatic differentiation, pulled back to eta."""

    gain: Float[Array, ""] = 1.0

    def value(self, arm, theta, point=None):
        J = arm.jacobian(theta)
        n_arm = getattr(arm, "n_arm", J.shape[1])
        J_a = J[:, J.shape[1] - n_arm:]
        return jnp.sqrt(jnp.maximum(jnp.linalg.det(J_a @ J_a.T), 0.0))


class HeadingAlongPath(AbstractSecondaryObjective):
    """Keep a mobile base's heading phi along the path's tangent at the foot point, seen from
    above: w = cos(phi - phi_T) - 1 (0 when aligned, -2 facing back), phi_T = atan2(T_y, T_x) of
    the unit tangent T at the foot point. grad w = -sin(phi - phi_T) e_phi in q, so

        z = gain G(q)^T grad w = -gain sin(phi - phi_T) (r/b, -r/b, 0, ..., 0)

    (the wheels turn the base towards the tangent; the arm's joints compensate in the null space
    of the task). Written out here (`__call__`), checked against automatic differentiation of
    `value` (tests/test_mobile.py). A path whose tangent is vertical (T_x = T_y = 0) leaves the
    heading free there (w = 0). Needs a mobile base (q[2] = phi)."""

    gain: Float[Array, ""] = 1.0
    uses_point: ClassVar[bool] = True

    def _alignment(self, theta, point):
        """(cos(phi - phi_T), sin(phi - phi_T)), both zero where the tangent is vertical."""
        tx, ty = point.T[0], point.T[1]
        h = jnp.sqrt(tx * tx + ty * ty)
        safe = jnp.where(h > 0, h, 1.0)
        c, s = jnp.cos(theta[2]), jnp.sin(theta[2])
        cos_d = jnp.where(h > 0, (c * tx + s * ty) / safe, 1.0)
        sin_d = jnp.where(h > 0, (s * tx - c * ty) / safe, 0.0)
        return cos_d, sin_d

    def value(self, arm, theta, point=None):
        return self._alignment(theta, point)[0] - 1.0

    def __call__(self, arm, theta, point=None):
        _, sin_d = self._alignment(theta, point)
        grad = jnp.zeros_like(theta).at[2].set(-sin_d)
        return self.gain * arm.pullback(theta, grad)


#: `[controller] nullspace` names
SECONDARY = {"none": NoSecondary, "joint-limits": AwayFromLimits, "posture": TowardsPosture,
             "manipulability": Manipulability, "arm-manipulability": ArmManipulability, "heading": HeadingAlongPath}
