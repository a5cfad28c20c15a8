"""Adapted frames along a path: the axes (T, N1, N2) that path coordinates are measured in, the
consistent path kinematics in them, the tube where they are valid, and where the frame exists.

Any adapted frame satisfies, along arc length s,
    T' = k1 N1 + k2 N2,   N1' = -k1 T + w N2,   N2' = -k2 T - w N1,
and with p = r(s) + q2 N1 + q3 N2 (q1 = (T, p - r) = 0 at the orthogonal projection (7)):
    s' = (T, p') / (1 - k1 q2 - k2 q3),  q2' = (N1, p') + w q3 s',  q3' = (N2, p') - w q2 s',
i.e. xi' = Pbar p' (docs/path-kinematics.md). The Serret-Frenet frame (3)-(6) is k1 = kappa,
k2 = 0, w = tau; a rotation-minimizing frame has w = 0 and exists where kappa = 0 too.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._programs import mapped
from ._arclength import parameter_at_arc_length
from ._curve import AbstractCurve
from ._linalg import dot_small, matmul_small
from ._paper_form import paper_matrix


class PathPoint(eqx.Module):
    """An adapted frame at one point of the path: position r, unit tangent T, normals N1, N2,
    the normal development curvatures k1, k2, the twist w, and the speed |r'(u)| = ds/du."""

    r: Float[Array, "3"]
    T: Float[Array, "3"]
    N1: Float[Array, "3"]
    N2: Float[Array, "3"]
    k1: Float[Array, ""]
    k2: Float[Array, ""]
    w: Float[Array, ""]
    speed: Float[Array, ""]

    @property
    def Q(self) -> Float[Array, "3 3"]:
        """The rotation [T N1 N2] (columns)."""
        return jnp.stack([self.T, self.N1, self.N2], axis=1)


class AbstractPathFrame(eqx.Module):
    """A frame adapted to a curve, and the path coordinates xi = (s, q2, q3) measured in it.

    A frame may carry a state of its own (`init_state`, `state_rate`): a frame transported along
    the curve integrates it with the closed loop; a pointwise frame (Frenet) has none (None).
    `tube` bounds the tube measure inside which the orthogonal projection is unique (< 1)."""

    curve: eqx.AbstractVar[AbstractCurve]
    tube: eqx.AbstractVar[Float[Array, ""]]
    #: what `[path] frame` calls it, and summary.json
    name: ClassVar[str] = ""

    # -- the frame itself -------------------------------------------------------------------------
    def init_state(self, u):
        """The frame's own state at the start's curve parameter u (None: the frame has none)."""
        return None

    def state_rate(self, point: PathPoint, state, du):
        """d(state)/dt when the foot point moves with u' = du (None: the frame has no state)."""
        return None

    @abc.abstractmethod
    def point(self, u, state) -> PathPoint:
        """The frame at curve parameter u."""

    def states_along(self, u):
        """The frame's state at each curve parameter of the 1-D array `u` (host code, for pages
        and figures; None: the frame has no state). Default: `init_state` at each (vmapped); a
        transported frame overrides it with one pass along the curve."""
        u = jnp.asarray(u, dtype=float)
        if self.init_state(u[0]) is None:
            return None
        return mapped(self, "init_state", u)

    def along(self, u) -> PathPoint:
        """The frame at each curve parameter of the 1-D array `u` (host code: a PathPoint of
        arrays with a leading axis), each with its state from `states_along`."""
        u = jnp.asarray(np.asarray(u, dtype=float))
        states = self.states_along(u)
        if states is None:
            return mapped(self, "point", u)
        return mapped(self, "point", u, jnp.asarray(states))

    # -- path coordinates, rates and the tube ------------------------------------------------------
    def offsets(self, point: PathPoint, p) -> Float[Array, "3"]:
        """q = Q^T (p - r) = (q1, q2, q3) (9); q1 = 0 at the orthogonal projection (7)."""
        return matmul_small(point.Q.T, p - point.r)

    def coordinate_matrix(self, point: PathPoint, q) -> Float[Array, "3 3"]:
        """Pbar with xi' = Pbar p' (regular wherever 1 - k1 q2 - k2 q3 != 0)."""
        a = 1.0 / (1.0 - point.k1 * q[1] - point.k2 * q[2])
        T, N1, N2 = point.T, point.N1, point.N2
        return jnp.stack([a * T, N1 + point.w * q[2] * a * T, N2 - point.w * q[1] * a * T])

    def path_rates(self, point: PathPoint, q, dp):
        """(s', u') of the moving foot point for an end-effector velocity p':
        s' = (T, p') / (1 - k1 q2 - k2 q3), u' = s' / |r'(u)|."""
        ds = dot_small(point.T, dp) / (1.0 - point.k1 * q[1] - point.k2 * q[2])
        return ds, ds / point.speed

    def carried(self, point: PathPoint, q) -> Float[Array, "3"]:
        """c(q) with q' = Q^T p' - s' c(q) for a foot point that moves at s' on its own (q1 free,
        `geometry.FreeFoot`): c = (1 - k1 q2 - k2 q3, k1 q1 - w q3, k2 q1 + w q2). With q1 = 0 and
        s' = `path_rates`' it gives the orthogonal form's q2', q3'."""
        return jnp.stack([1.0 - point.k1 * q[1] - point.k2 * q[2], point.k1 * q[0] - point.w * q[2],
                          point.k2 * q[0] + point.w * q[1]])

    def tube_measure(self, point: PathPoint, q) -> Float[Array, ""]:
        """sqrt(k1^2 + k2^2) |(q2, q3)|: 1 on the focal surface, where Pbar is singular."""
        return jnp.hypot(point.k1, point.k2) * jnp.hypot(q[1], q[2])

    # -- where the frame is valid ----------------------------------------------------------------
    def prepare(self, u_lo: float, u_hi: float) -> AbstractPathFrame:
        """This frame, ready for a run whose foot point stays in [u_lo, u_hi] (host code, before
        a solve: e.g. locating points where the frame does not exist). Default: nothing to do."""
        return self

    def stop_conditions(self, u_start) -> list[tuple[str, Callable, dict]]:
        """(outcome name, g(point, u) -> real, values quoted by the outcome's message): g > 0
        while the frame exists; `u_start` is the start's curve parameter. Default: none, the
        frame exists everywhere."""
        return []

    def exists_at(self, point: PathPoint):
        """Whether the frame exists at `point` (a boolean array). Default: everywhere."""
        return jnp.asarray(True)

    def limit_values(self) -> dict:
        """The numbers that outcome messages quote (tube, ...)."""
        return {"tube": float(self.tube)}

    def observables(self, point: PathPoint, q) -> dict:
        """Frame-specific quantities worth writing down at each sample (name -> scalar)."""
        return {"det_Pbar": jnp.linalg.det(self.coordinate_matrix(point, q))}


#: Half-width (in u) of the band around a zero of the curvature where a Frenet run stops.
ZERO_BAND = 1e-6
_NONE = 1e300


class FrenetFrame(AbstractPathFrame):
    """The Serret-Frenet frame (3)-(6): N1 = N, N2 = B, k1 = kappa, k2 = 0, w = tau.

    It does not exist where kappa = 0. A run stops where kappa < kappa_min, and - because
    kappa = 0 is a touch that an adaptive step can pass over - when the foot point reaches a
    located zero of the curvature: `zeros` are those zeros (NaN entries are padding), located
    by `prepare` on the range a run can reach."""

    name: ClassVar[str] = "frenet"
    curve: AbstractCurve
    tube: Float[Array, ""] = 0.9
    kappa_min: Float[Array, ""] = 1e-6
    zeros: Float[Array, " k"] | None = None

    def point(self, u, state=None) -> PathPoint:
        f = self.curve.frenet(u)
        return PathPoint(r=f.r, T=f.T, N1=f.N, N2=f.B, k1=f.kappa, k2=jnp.zeros_like(f.kappa), w=f.tau,
                         speed=f.speed)

    def prepare(self, u_lo, u_hi) -> FrenetFrame:
        if self.zeros is not None:
            return self
        z = self.curve.curvature_zeros(min(u_lo, u_hi), max(u_lo, u_hi), float(self.kappa_min))
        return eqx.tree_at(lambda f: f.zeros, self, jnp.asarray(z, dtype=float), is_leaf=lambda x: x is None)

    def stop_conditions(self, u_start):
        zeros = jnp.zeros(0) if self.zeros is None else self.zeros
        below = jnp.max(jnp.where(zeros < u_start, zeros, -_NONE), initial=-_NONE)
        above = jnp.min(jnp.where(zeros > u_start, zeros, _NONE), initial=_NONE)
        return [
            ("curvature", lambda pt, u: pt.k1 - self.kappa_min, {}),
            ("curvature_zero", lambda pt, u: u - (below + ZERO_BAND), {"u_zero": below}),
            ("curvature_zero", lambda pt, u: (above - ZERO_BAND) - u, {"u_zero": above}),
        ]

    def exists_at(self, point):
        return point.k1 > self.kappa_min

    def limit_values(self) -> dict:
        return {"tube": float(self.tube), "kappa_min": float(self.kappa_min)}

    def observables(self, point, q) -> dict:
        return {"kappa": point.k1, "det_P": jnp.linalg.det(paper_matrix(point, q)), **super().observables(point, q)}


def frame_range(frame: AbstractPathFrame, u0, s_lo: float, s_hi: float) -> tuple[float, float]:
    """The curve-parameter interval between arc lengths s_lo and s_hi measured from u0."""
    a = float(parameter_at_arc_length(frame.curve, u0, s_lo))
    b = float(parameter_at_arc_length(frame.curve, u0, s_hi))
    return min(a, b), max(a, b)
