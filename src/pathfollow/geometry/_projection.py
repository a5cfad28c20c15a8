"""Orthogonal projection (7) of a point on a curve: a global search, then Newton."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._curve import AbstractCurve


class Projection(eqx.Module):
    """The foot point u of p on the curve, with the distance |p - r(u)|, the residual of (7)
    (T, p - r) and whether p lies in the tube where the projection is unique:
    kappa |p - r| < tube (local uniqueness: the focal distance is 1/kappa) and no other local
    minimum of the distance within the searched interval is as close (global uniqueness)."""

    u: Float[Array, ""]
    distance: Float[Array, ""]
    residual: Float[Array, ""]
    kappa_distance: Float[Array, ""]
    runner_up: Float[Array, ""]
    inside_tube: Array


def _newton(curve: AbstractCurve, p, u, iterations: int):
    def g(v):
        return jnp.dot(jax.jvp(curve.position, (v,), (jnp.ones_like(v),))[1], p - curve.position(v))

    def step(v, _):
        gv, dg = jax.jvp(g, (v,), (jnp.ones_like(v),))
        return v - gv / jnp.where(dg == 0, -1.0, dg), None

    u, _ = jax.lax.scan(step, u, None, length=iterations)
    return u


def project(
    curve: AbstractCurve,
    p: Float[Array, "3"],
    u_lo: float,
    u_hi: float,
    n_grid: int = 2001,
    tube: float = 0.9,
    newton_iterations: int = 12,
) -> Projection:
    """Project p on r(u), u in [u_lo, u_hi]: the nearest of `n_grid` samples, refined by Newton
    on (r'(u), p - r(u)) = 0 - the condition (T, p - r) = 0 of (7)."""
    p = jnp.asarray(p, dtype=float)
    us = jnp.linspace(u_lo, u_hi, n_grid)
    d2 = jax.vmap(lambda v: jnp.sum((p - curve.position(v)) ** 2))(us)
    i = jnp.argmin(d2)
    u = jnp.clip(_newton(curve, p, us[i], newton_iterations), u_lo, u_hi)
    f = curve.frenet(u)
    dist = jnp.linalg.norm(p - f.r)
    # other local minima of the sampled distance, away from the chosen one
    interior = (d2[1:-1] <= d2[:-2]) & (d2[1:-1] <= d2[2:])
    mins = jnp.concatenate([d2[:1] < d2[1:2], interior, d2[-1:] < d2[-2:-1]])
    spacing = (u_hi - u_lo) / (n_grid - 1)
    far = jnp.abs(us - u) > 3 * spacing
    others = jnp.where(mins & far, d2, jnp.inf)
    # refine the runner-up by Newton too: its sampled distance overestimates the true one by
    # O(spacing^2), far more than the 1e-6 margin below, so a point with two equally near feet
    # would pass as unique or not depending on where the grid happens to fall
    j = jnp.argmin(others)
    u_2 = jnp.clip(_newton(curve, p, us[j], newton_iterations), u_lo, u_hi)
    d_2 = jnp.sqrt(others[j])
    d_2 = jnp.where(jnp.abs(u_2 - u) > 3 * spacing, jnp.minimum(jnp.linalg.norm(p - curve.position(u_2)), d_2), d_2)
    runner_up = jnp.where(jnp.isfinite(others[j]), d_2, jnp.inf)
    kd = f.kappa * dist
    inside = (kd < tube) & (runner_up > dist * (1 + 1e-6))
    return Projection(
        u=u,
        distance=dist,
        residual=jnp.dot(f.T, p - f.r),
        kappa_distance=kd,
        runner_up=runner_up,
        inside_tube=inside,
    )
