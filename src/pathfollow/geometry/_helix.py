"""The circular helix (42) in closed form, parametrised by arc length."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ._curve import AbstractCurve, FrenetSerret


class Helix(AbstractCurve):
    """r(s) = (a cos(s/c), a sin(s/c), b s/c), c = sqrt(a^2 + b^2), with a = radius, b = rise
    (the rise per radian of turn). The paper's path (42) is radius = rise = 1, giving
    kappa = a/c^2 = 1/2 and tau = b/c^2 = 1/2. The parameter u is the arc length s."""

    arc_length_parametrised = True

    radius: float = 1.0
    rise: float = 1.0

    @property
    def c(self):
        return jnp.sqrt(self.radius**2 + self.rise**2)

    def position(self, u):
        a, b, c = self.radius, self.rise, self.c
        return jnp.array([a * jnp.cos(u / c), a * jnp.sin(u / c), b * u / c])

    def frenet(self, u) -> FrenetSerret:
        """Closed form of the paper's section 5 (T, N, B, kappa, tau below (42))."""
        a, b, c = self.radius, self.rise, self.c
        u = jnp.asarray(u, dtype=float)
        cu, su = jnp.cos(u / c), jnp.sin(u / c)
        zero = jnp.zeros_like(u)
        return FrenetSerret(
            r=self.position(u),
            T=jnp.array([-a * su, a * cu, b + zero]) / c,
            N=jnp.array([-cu, -su, zero]),
            B=jnp.array([b * su, -b * cu, a + zero]) / c,
            kappa=a / c**2 + zero,
            tau=b / c**2 + zero,
            speed=1.0 + zero,
        )

    def curvature_zeros(self, u_lo, u_hi, kappa_min, n_grid=0):
        """The helix has constant curvature a/c^2 > 0: no zeros (unless below kappa_min)."""
        k = self.radius / (self.radius**2 + self.rise**2)
        return np.array([u_lo]) if float(k) < kappa_min else np.zeros(0)
