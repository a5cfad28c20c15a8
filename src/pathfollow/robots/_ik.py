"""Inverse kinematics of the tool position for any arm: damped least squares from a seed
(Wampler; Nakamura): theta <- theta + J^T (J J^T + lambda^2 I)^-1 (p* - k(theta)), a fixed number of
iterations so that it is traceable (jit, vmap over the cases of a sweep)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ._arm import AbstractArm


def damped_least_squares(arm: AbstractArm, p, seed, *, iterations: int = 60, damping: float = 1e-3,
                         max_step: float = 0.5, tol: float = 1e-9):
    """(theta, reachable): joints that put the tool at `p`, found from `seed`; reachable when the
    position error is below `tol` metres and theta is inside the joint limits. Each step is scaled
    down to at most `max_step` (rad or m) on any joint, and the best of the fractions 1, 1/2, 1/4,
    1/8 of it is taken (a line search, so the iteration cannot cycle)."""
    p = jnp.asarray(p, dtype=float)
    lo, hi = arm.joint_limits()
    fractions = jnp.asarray([1.0, 0.5, 0.25, 0.125])

    def error(theta):
        return jnp.sum((p - arm.fk(theta)) ** 2)

    def step(theta, _):
        J = arm.jacobian(theta)
        d = J.T @ jnp.linalg.solve(J @ J.T + damping**2 * jnp.eye(3), p - arm.fk(theta))
        d = d * jnp.minimum(1.0, max_step / jnp.maximum(jnp.max(jnp.abs(d)), 1e-300))
        candidates = theta + fractions[:, None] * d
        errors = jax.vmap(error)(candidates)
        best = jnp.argmin(errors)
        return jnp.where(errors[best] < error(theta), candidates[best], theta), None

    theta, _ = jax.lax.scan(step, jnp.asarray(seed, dtype=float), None, length=iterations)
    # a few undamped Gauss-Newton steps finish to machine precision where the solution is regular
    def polish(theta, _):
        J = arm.jacobian(theta)
        return theta + J.T @ jnp.linalg.solve(J @ J.T, p - arm.fk(theta)), None

    theta, _ = jax.lax.scan(polish, theta, None, length=3)
    residual = jnp.linalg.norm(p - arm.fk(theta))
    inside = jnp.all((theta >= lo) & (theta <= hi))
    return theta, (residual < tol) & inside
