"""The curve base class and its Serret-Frenet apparatus Q = [T N B], curvature and torsion (3)-(6)."""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._programs import cached_program
from ._linalg import dot_small


class FrenetSerret(eqx.Module):
    """Serret-Frenet data of a curve at one parameter value (paper (3)-(6)).

    `speed` is |dr/du|, so that ds/du = speed; it is 1 for curves given by arc length.
    """

    r: Float[Array, "3"]
    T: Float[Array, "3"]
    N: Float[Array, "3"]
    B: Float[Array, "3"]
    kappa: Float[Array, ""]
    tau: Float[Array, ""]
    speed: Float[Array, ""]

    @property
    def Q(self) -> Float[Array, "3 3"]:
        """The rotation Q = [T N B] (columns)."""
        return jnp.stack([self.T, self.N, self.B], axis=1)

    @property
    def W(self) -> Float[Array, "3 3"]:
        """The Serret-Frenet matrix W(s) of (6): dQ/ds = Q W."""
        k, t, z = self.kappa, self.tau, jnp.zeros_like(self.kappa)
        return jnp.array([[z, -k, z], [k, z, -t], [z, t, z]])


class AbstractCurve(eqx.Module):
    """A regular curve r(u) in R^3. Subclasses give `position`; `frenet` may be overridden by a
    closed form. The default frame uses the reparametrisation-invariant formulas
    T = r'/|r'|, kappa = |r' x r''|/|r'|^3, tau = (r' x r'').r'''/|r' x r''|^2,
    B = r' x r''/|r' x r''|, N = B x T, with derivatives by automatic differentiation."""

    #: True where u is the arc length s (|r'(u)| = 1), as for `Helix`.
    arc_length_parametrised = False
    #: True for a closed path (r is periodic in u over `domain()`).
    closed = False

    @abc.abstractmethod
    def position(self, u: Float[Array, ""]) -> Float[Array, "3"]:
        """The point r(u)."""

    def domain(self) -> tuple[float, float] | None:
        """(u_lo, u_hi) of a bounded path (one period of a closed one); None: unbounded."""
        return None

    def length(self) -> float | None:
        """The path length L over `domain()` (one lap of a closed path); None: unbounded."""
        return None

    def position_and_tangent(self, u):
        """r(u) and r'(u), by one forward-mode pass."""
        return jax.jvp(self.position, (u,), (jnp.ones_like(u),))

    def derivatives(self, u):
        """r(u), r'(u), r''(u), r'''(u) by nested forward-mode differentiation."""
        d1 = lambda v: jax.jvp(self.position, (v,), (jnp.ones_like(v),))[1]
        d2 = lambda v: jax.jvp(d1, (v,), (jnp.ones_like(v),))[1]
        d3 = lambda v: jax.jvp(d2, (v,), (jnp.ones_like(v),))[1]
        return self.position(u), d1(u), d2(u), d3(u)

    def frenet(self, u: Float[Array, ""]) -> FrenetSerret:
        """T, N, B, kappa, tau and |r'(u)| at u."""
        return frenet_from_derivatives(*self.derivatives(jnp.asarray(u, dtype=float)))

    def curvature_zeros(self, u_lo: float, u_hi: float, kappa_min: float, n_grid: int = 20001):
        """Parameters u in [u_lo, u_hi] where kappa < kappa_min (lines, inflection points), found
        as minima of |r' x r''|^2 / |r'|^6 on a grid refined by Newton. A numpy array."""
        return _curvature_zeros(self, float(u_lo), float(u_hi), float(kappa_min), n_grid)


def _safe_norm(v):
    sq = dot_small(v, v)
    pos = sq > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)


def frenet_from_derivatives(r, d1, d2, d3) -> FrenetSerret:
    """Frenet frame, curvature and torsion from r and its first three u-derivatives.

    Where the curvature vanishes the frame does not exist: N and B are returned as zeros and
    kappa = tau = 0 (`FrenetFrame` stops a run before that)."""
    # one division each for |r'| and |r' x r''|, then products: a divide is costly for XLA, which
    # keeps each one used several times as a kernel of its own (bench/RESULTS-controller.md)
    speed = _safe_norm(d1)
    inv_speed = 1.0 / speed
    T = d1 * inv_speed
    c = jnp.cross(d1, d2)
    cn = _safe_norm(c)
    ok = cn > 0
    inv_cn = jnp.where(ok, 1.0 / jnp.where(ok, cn, 1.0), 0.0)
    B = c * inv_cn
    N = jnp.cross(B, T)
    kappa = cn * inv_speed**3
    tau = dot_small(c, d3) * inv_cn**2
    return FrenetSerret(r=r, T=T, N=N, B=B, kappa=kappa, tau=tau, speed=speed)


def _kappa_squared(curve: AbstractCurve, u):
    _, d1, d2, _ = curve.derivatives(u)
    c = jnp.cross(d1, d2)
    return jnp.dot(c, c) / jnp.dot(d1, d1) ** 3


@cached_program
def _kappa_grid(curve, us):
    return jax.vmap(lambda u: _kappa_squared(curve, u))(us)


def _refine_minimum(curve, u, lo, hi):
    """Newton on d(kappa^2)/du from u, kept in [lo, hi]: (u, kappa^2 there)."""
    def step(v, _):
        g = lambda w: jax.grad(lambda x: _kappa_squared(curve, x))(w)
        gv, h = jax.jvp(g, (v,), (jnp.ones_like(v),))
        return jnp.clip(v - gv / jnp.where(h > 0, h, jnp.inf), lo, hi), None

    u, _ = jax.lax.scan(step, u, None, length=30)
    return u, _kappa_squared(curve, u)


@cached_program
def _refine_minima(curve, u, lo, hi):
    return jax.vmap(lambda a, b, c: _refine_minimum(curve, a, b, c))(u, lo, hi)


def _curvature_zeros(curve, u_lo, u_hi, kappa_min, n_grid):
    us = jnp.linspace(u_lo, u_hi, n_grid)
    k2 = np.asarray(_kappa_grid(curve, us))
    h = (u_hi - u_lo) / (n_grid - 1)
    inner = np.nonzero((k2[1:-1] <= k2[:-2]) & (k2[1:-1] <= k2[2:]))[0] + 1
    if inner.size == 0:
        return np.zeros(0)
    # every grid minimum refined in one vmapped call (a constant curvature, a helix's, has a
    # minimum at almost every grid point by rounding), padded to 2^k candidates so that grids
    # with different numbers of minima share the compiled refinement
    u0 = np.asarray(us)[inner]
    m = 1 << int(np.ceil(np.log2(u0.size)))
    u0 = jnp.asarray(np.concatenate([u0, np.full(m - u0.size, u0[-1])]))
    u, k2u = (np.asarray(x)[: inner.size] for x in _refine_minima(curve, u0, u0 - h, u0 + h))
    zeros = u[np.sqrt(np.maximum(k2u, 0.0)) < kappa_min]
    return np.unique(np.round(np.asarray(zeros, dtype=float), 12))
