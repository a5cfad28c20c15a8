"""A straight line segment, parametrised by arc length."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._curve import AbstractCurve


def as_vector(value, name: str) -> np.ndarray:
    """`value` as 3 finite floats (host code), or a one-line ValueError naming `name`."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be 3 numbers (x, y, z), got {value!r}") from None
    if a.shape != (3,):
        raise ValueError(f"{name} must be 3 numbers (x, y, z), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {a.tolist()}")
    return a


def _concrete(*xs) -> bool:
    return not any(isinstance(x, jax.core.Tracer) for x in xs)


class Line(AbstractCurve):
    """r(u) = start + u d, d = (end - start)/L, L = |end - start|: u is the arc length, in [0, L].

    Its curvature is 0 everywhere, so its Serret-Frenet frame does not exist (N = B = 0)."""

    arc_length_parametrised = True

    start: Float[Array, "3"]
    end: Float[Array, "3"]

    def __init__(self, start, end):
        if _concrete(start, end):
            a, b = as_vector(start, "Line: start"), as_vector(end, "Line: end")
            if np.linalg.norm(b - a) <= 1e-12 * max(1.0, np.abs(a).max(), np.abs(b).max()):
                raise ValueError(f"Line: start and end coincide at {a.tolist()}; a line needs two different points")
        self.start = jnp.asarray(start, dtype=float)
        self.end = jnp.asarray(end, dtype=float)

    @property
    def direction(self) -> Float[Array, "3"]:
        """The unit direction d."""
        v = self.end - self.start
        return v / jnp.linalg.norm(v)

    def position(self, u):
        u = jnp.asarray(u, dtype=float)
        return self.start + u * self.direction

    def domain(self):
        return 0.0, self.length()

    def length(self):
        return float(np.linalg.norm(np.asarray(self.end) - np.asarray(self.start)))

    def curvature_zeros(self, u_lo, u_hi, kappa_min, n_grid=0):
        """kappa = 0 everywhere: the frame never exists (reported as a zero at u_lo, like `Helix`)."""
        return np.array([float(u_lo)])
