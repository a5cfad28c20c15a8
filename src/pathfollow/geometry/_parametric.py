"""A curve given by any smooth map u -> r(u), its frame by automatic differentiation."""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp

from ._curve import AbstractCurve


class ParametricCurve(AbstractCurve):
    """r(u) = (x(u), y(u), z(u)) for three scalar JAX-traceable functions.

    The parameter u need not be arc length: the frame uses the reparametrisation-invariant
    formulas of `AbstractCurve.frenet` and `FrenetSerret.speed` = |r'(u)| = ds/du."""

    x: Callable = eqx.field(static=True)
    y: Callable = eqx.field(static=True)
    z: Callable = eqx.field(static=True)

    def position(self, u):
        u = jnp.asarray(u, dtype=float)
        return jnp.stack([jnp.asarray(f(u), dtype=float) + 0.0 * u for f in (self.x, self.y, self.z)])
