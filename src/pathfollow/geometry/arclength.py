"""Arc length along a curve r(u): s(u) = int |r'(u)| du, and its inverse u(s)."""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax.numpy as jnp

from .curve import Curve


def _ds_du(u, s, curve):
    return curve.frame(u).speed


def _du_ds(s, u, curve):
    return 1.0 / curve.frame(u).speed


@eqx.filter_jit
def _integrate(vector_field, curve, x0, x1, y0, tol):
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field),
        diffrax.Dopri8(),
        x0,
        x1,
        None,
        y0,
        args=curve,
        stepsize_controller=diffrax.PIDController(rtol=tol, atol=tol),
        max_steps=100_000,
        adjoint=diffrax.ForwardMode(),
    )
    return sol.ys[-1]


def arc_length(curve: Curve, u_a: float, u_b: float, tol: float = 1e-12):
    """s(u_b) - s(u_a) = int_{u_a}^{u_b} |r'(u)| du."""
    if curve.arc_length_parametrised:
        return jnp.asarray(float(u_b) - float(u_a))
    if u_a == u_b:
        return jnp.asarray(0.0)
    return _integrate(_ds_du, curve, jnp.asarray(float(u_a)), jnp.asarray(float(u_b)), jnp.asarray(0.0), tol)


def parameter_at_arc_length(curve: Curve, u0: float, s: float, tol: float = 1e-12):
    """u with int_{u0}^{u} |r'| du = s, from du/ds = 1/|r'(u)|."""
    if curve.arc_length_parametrised:
        return jnp.asarray(float(u0) + float(s))
    if s == 0:
        return jnp.asarray(float(u0))
    return _integrate(_du_ds, curve, jnp.asarray(0.0), jnp.asarray(float(s)), jnp.asarray(float(u0)), tol)
