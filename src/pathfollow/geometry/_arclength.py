"""Arc length along a curve r(u): s(u) = int |r'(u)| du, and its inverse u(s) - both traceable
(jit, vmap), so that a batched start check can place each case's start on the path."""

from __future__ import annotations

import diffrax
import jax.numpy as jnp

from .._programs import cached_program
from ._curve import AbstractCurve


def _ds_du(u, s, curve):
    return curve.frenet(u).speed


def _du_ds(s, u, curve):
    return 1.0 / curve.frenet(u).speed


@cached_program  # a new process finds it in the command's program cache: not traced again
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


def _f(x):
    return jnp.asarray(x, dtype=float)


def arc_length(curve: AbstractCurve, u_a, u_b, tol: float = 1e-12):
    """s(u_b) - s(u_a) = int_{u_a}^{u_b} |r'(u)| du."""
    if curve.arc_length_parametrised:
        return _f(u_b) - _f(u_a)
    return _integrate(_ds_du, curve, _f(u_a), _f(u_b), _f(0.0), tol)


def parameter_at_arc_length(curve: AbstractCurve, u0, s, tol: float = 1e-12):
    """u with int_{u0}^{u} |r'| du = s, from du/ds = 1/|r'(u)|."""
    if curve.arc_length_parametrised:
        return _f(u0) + _f(s)
    return _integrate(_du_ds, curve, _f(0.0), _f(s), _f(u0), tol)
