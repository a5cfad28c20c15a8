"""Inverse kinematics of the tool position (and, optionally, its rotation) for any arm: damped
least squares from a seed (Wampler; Nakamura): theta <- theta + J^T (J J^T + lambda^2 I)^-1 e(theta),
a fixed number of iterations so that it is traceable (jit, vmap over the cases of a sweep)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ._arm import AbstractArm


def _rotation_error(R, R_target):
    """e = 1/2 sum_i R_i x R*_i (columns): zero exactly at R = R*, and J_omega's residual to first
    order near it (Siciliano's axis-angle error without the logarithm)."""
    return 0.5 * jnp.sum(jnp.cross(R.T, R_target.T), axis=0)


def damped_least_squares(arm: AbstractArm, p, seed, *, rotation=None, iterations: int = 60, damping: float = 1e-3,
                         max_step: float = 0.5, tol: float = 1e-9):
    """(theta, reachable): joints that put the tool at `p` - and, with `rotation` (3 x 3), its frame
    at that rotation (a 6-D task with the geometric Jacobian; the arm needs `tool_pose`) - found
    from `seed`; reachable when the position error is below `tol` metres (and the rotation error
    below `tol` rad) and theta is inside the joint limits. Each step is scaled down to at most
    `max_step` (rad or m) on any joint, and the best of the fractions 1, 1/2, 1/4, 1/8 of it is
    taken (a line search, so the iteration cannot cycle)."""
    p = jnp.asarray(p, dtype=float)
    lo, hi = arm.joint_limits()
    fractions = jnp.asarray([1.0, 0.5, 0.25, 0.125])

    if rotation is None:
        def residual(theta):
            return p - arm.fk(theta)

        jacobian = arm.jacobian
    else:
        R_target = jnp.asarray(rotation, dtype=float)

        def residual(theta):
            R, position = arm.tool_pose(theta)
            return jnp.concatenate([p - position, _rotation_error(R, R_target)])

        jacobian = arm.geometric_jacobian

    def error(theta):
        return jnp.sum(residual(theta) ** 2)

    def step(theta, _):
        J = jacobian(theta)
        d = J.T @ jnp.linalg.solve(J @ J.T + damping**2 * jnp.eye(J.shape[0]), residual(theta))
        d = d * jnp.minimum(1.0, max_step / jnp.maximum(jnp.max(jnp.abs(d)), 1e-300))
        candidates = jax.vmap(lambda f: arm.advance(theta, f * d))(fractions)
        errors = jax.vmap(error)(candidates)
        best = jnp.argmin(errors)
        return jnp.where(errors[best] < error(theta), candidates[best], theta), None

    theta, _ = jax.lax.scan(step, jnp.asarray(seed, dtype=float), None, length=iterations)
    # a few undamped Gauss-Newton steps finish to machine precision where the solution is regular
    def polish(theta, _):
        J = jacobian(theta)
        return arm.advance(theta, J.T @ jnp.linalg.solve(J @ J.T, residual(theta))), None

    theta, _ = jax.lax.scan(polish, theta, None, length=3)
    r = residual(theta)
    inside = jnp.all((theta >= lo) & (theta <= hi))
    return theta, (jnp.linalg.norm(r[:3]) < tol) & (jnp.linalg.norm(r[3:]) < tol) & inside
