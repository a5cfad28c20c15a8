"""Desired motion along the path: xi_d(t) = (s_d(t), q2d, q3d) (43), (44)."""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp


class Linear(eqx.Module):
    """s_d(t) = rate t; the paper's (43) is rate = 0.1 m/s."""

    rate: float = 0.1

    def __call__(self, t):
        return self.rate * t


class Quadratic(eqx.Module):
    """s_d(t) = c0 + c1 t + c2 t^2; the paper's (44) is c0 = 0, c1 = 0.1, c2 = -0.0001."""

    c0: float = 0.0
    c1: float = 0.1
    c2: float = -0.0001

    def __call__(self, t):
        return self.c0 + self.c1 * t + self.c2 * t**2


class Expression(eqx.Module):
    """s_d(t) given by any JAX-traceable function of t (e.g. a parsed expression)."""

    function: Callable = eqx.field(static=True)
    text: str = eqx.field(static=True, default="")

    def __call__(self, t):
        return jnp.asarray(self.function(t), dtype=float) + 0.0 * t


class Reference(eqx.Module):
    """xi_d(t) and its time derivative; q2d, q3d are constant offsets from the path (usually 0)."""

    s_d: Callable
    q2d: float = 0.0
    q3d: float = 0.0

    def xi_d(self, t):
        return jnp.stack([jnp.asarray(self.s_d(t), dtype=float), self.q2d + 0.0 * t, self.q3d + 0.0 * t])

    def xi_d_and_rate(self, t):
        """(xi_d(t), dxi_d/dt) by forward-mode differentiation of s_d."""
        t = jnp.asarray(t, dtype=float)
        return jax.jvp(self.xi_d, (t,), (jnp.ones_like(t),))
