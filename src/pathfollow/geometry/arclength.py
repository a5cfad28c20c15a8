"""Arc length along a curve r(u): s(u) = int |r'(u)| du, and its inverse u(s)."""

from __future__ import annotations

import diffrax
import jax.numpy as jnp

from .curve import Curve


def _integrate(vector_field, x0, x1, y0, tol):
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field),
        diffrax.Dopri8(),
        x0,
        x1,
        None,
        jnp.asarray(y0, dtype=float),
        stepsize_controller=diffrax.PIDController(rtol=tol, atol=tol),
        max_steps=100_000,
        adjoint=diffrax.ForwardMode(),
    )
    return sol.ys[-1]


def arc_length(curve: Curve, u_a: float, u_b: float, tol: float = 1e-12):
    """s(u_b) - s(u_a) = int_{u_a}^{u_b} |r'(u)| du."""
    if u_a == u_b:
        return jnp.asarray(0.0)
    return _integrate(lambda u, s, args: curve.frame(u).speed, u_a, u_b, 0.0, tol)


def parameter_at_arc_length(curve: Curve, u0: float, s: float, tol: float = 1e-12):
    """u with int_{u0}^{u} |r'| du = s, from du/ds = 1/|r'(u)|."""
    if s == 0:
        return jnp.asarray(float(u0))
    return _integrate(lambda s_, u, args: 1.0 / curve.frame(u).speed, 0.0, s, u0, tol)
