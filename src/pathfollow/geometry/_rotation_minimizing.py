"""The rotation-minimizing (parallel-transport, Bishop) frame: an adapted frame with twist w = 0,
    T' = k1 N1 + k2 N2,   N1' = -k1 T,   N2' = -k2 T   (along arc length s),
which, unlike Serret-Frenet (3)-(6), exists where kappa = 0 (straight pieces, inflection points).
The path kinematics are the consistent form of `AbstractPathFrame` with w = 0:
    s' = (T, p') / (1 - k1 q2 - k2 q3),   q2' = (N1, p'),   q3' = (N2, p')
(docs/path-kinematics.md, "The rotation-minimizing frame"). N1 is not a function of the point
alone: it is transported along the curve, dN1/du = -(N1, dT/du) T, so it is the frame's own
state, integrated with the closed loop."""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._programs import mapped
from ._arclength import _integrate
from ._curve import AbstractCurve, _safe_norm
from ._frames import AbstractPathFrame, PathPoint
from ._linalg import dot_small

#: |T_z| above which the default initial normal is world x instead of world z (about 8 deg from vertical).
VERTICAL = 0.99
#: A given normal n is refused where |T x n| < PARALLEL |n| at u_ref (within about 5.7 deg of T).
PARALLEL = 0.1
_TOL = 1e-12  # of the transport ODE in `init_state`
#: `states_along` carries N1 along this many points of the curve
TRANSPORT_POINTS = 4000


def _float_or_none(x):
    return None if x is None else jnp.asarray(x, dtype=float)


def _position_and_derivatives(curve: AbstractCurve, u):
    """r(u), r'(u), r''(u) by nested forward-mode differentiation, as `AbstractCurve.derivatives`
    but without r''' (it would be traced, and differentiated again by the controller, for nothing)."""
    d1 = lambda v: jax.jvp(curve.position, (v,), (jnp.ones_like(v),))[1]
    return curve.position(u), d1(u), jax.jvp(d1, (u,), (jnp.ones_like(u),))[1]


def _transport(u, n, frame):
    """dN1/du = -(N1, dT/du) T: parallel transport along the curve (N1 . T is kept constant)."""
    return frame.state_rate(frame.point(u, n), n, jnp.ones_like(u))


class RotationMinimizingFrame(AbstractPathFrame):
    """The rotation-minimizing frame: N1 transported along the curve from u_ref, N2 = T x N1,
    k1 = (N1, r'')/|r'|^2, k2 = (N2, r'')/|r'|^2, w = 0.

    `u_ref` is the curve parameter where N1 is given (the path start, s = 0; a scenario's u0), and
    N1(u_ref) the part of `normal` orthogonal to T(u_ref), normalised. Default `normal`: world
    z = (0, 0, 1), or world x = (1, 0, 0) where |T_z(u_ref)| > 0.99 (the path starts within ~8 deg of
    vertical). A `normal` with |T(u_ref) x n| < 0.1 |n| is refused (`check`, a ValueError; called at
    construction when the values are concrete); traced, `init_state` is NaN for it and `exists_at`
    False. The frame's state is N1 (a 3-vector): `init_state(u)` integrates the transport from u_ref to
    u, `state_rate` is its rate along the motion, `point` re-orthonormalises it against T."""

    name: ClassVar[str] = "rotation-minimizing"
    curve: AbstractCurve
    tube: Float[Array, ""] = 0.9
    u_ref: Float[Array, ""] = eqx.field(default=0.0, converter=_float_or_none)
    normal: Float[Array, "3"] | None = eqx.field(default=None, converter=_float_or_none)

    def __check_init__(self):
        if any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(self)):
            return  # built inside a trace: `init_state` marks a bad normal with NaN instead
        self.check()

    # -- the initial normal ----------------------------------------------------------------------
    def _tangent(self, u):
        _, d1, _ = _position_and_derivatives(self.curve, jnp.asarray(u, dtype=float))
        return d1 / _safe_norm(d1)

    def initial_normal(self):
        """(N1(u_ref), bad): the normal rule above, traceably; `bad` where `normal` is nearly parallel to T(u_ref)."""
        T = self._tangent(self.u_ref)
        if self.normal is None:
            n = jnp.where(jnp.abs(T[2]) > VERTICAL, jnp.array([1.0, 0.0, 0.0]), jnp.array([0.0, 0.0, 1.0]))
        else:
            n = self.normal
        bad = ~(_safe_norm(jnp.cross(T, n)) >= PARALLEL * _safe_norm(n))
        n = n - jnp.dot(n, T) * T
        return n / jnp.where(bad, 1.0, _safe_norm(n)), bad

    def check(self) -> RotationMinimizingFrame:
        """Host-side validation of `normal` (concrete values only); raises ValueError. Returns self."""
        if self.normal is None:
            return self
        n = np.asarray(self.normal)
        if n.shape != (3,) or not np.all(np.isfinite(n)):
            raise ValueError(f"normal must be a finite 3-vector, got {n.tolist()}")
        T = np.asarray(self._tangent(self.u_ref))
        if not np.linalg.norm(np.cross(T, n)) >= PARALLEL * np.linalg.norm(n):
            raise ValueError(
                f"normal {tuple(float(x) for x in n)} is (nearly) parallel to the path tangent T = "
                f"({', '.join(f'{x:.4g}' for x in T)}) at u_ref = {float(self.u_ref):g}: give a normal at least "
                f"~6 deg away from T (|T x n| >= {PARALLEL:g} |n|), or none for the default (world z, or x near vertical)")
        return self

    # -- the frame and its state -----------------------------------------------------------------
    def init_state(self, u):
        """N1 at u: dN1/du = -(N1, dT/du) T integrated from N1(u_ref) (Dopri8, tol 1e-12; jit/vmap-traceable)."""
        n0, bad = self.initial_normal()
        n = _integrate(_transport, self, self.u_ref, jnp.asarray(u, dtype=float), n0, _TOL)
        return jnp.where(bad, jnp.nan, n)

    def states_along(self, u, points: int = TRANSPORT_POINTS) -> np.ndarray:
        """N1 at the curve parameters `u` (host code): transported from u_ref along `points` points
        of the curve by the double reflection method (Wang, Juettler, Zheng, Liu 2008; error O(h^4),
        ~1e-8 on the bundled paths), linearly interpolated in between - one pass instead of one ODE
        solve (`init_state`) per parameter. The view and the CLI's frames.png call it."""
        u = np.asarray(u, dtype=float)
        u_ref = float(self.u_ref)
        grid = np.unique(np.concatenate([np.linspace(min(u.min(), u_ref), max(u.max(), u_ref), points), [u_ref]]))
        padded = np.concatenate([grid, np.repeat(grid[-1:], points + 1 - len(grid))])  # one compiled shape
        r, dr = (np.asarray(a)[: len(grid)] for a in mapped(self.curve, "position_and_tangent", jnp.asarray(padded)))
        x, t = r, dr / np.linalg.norm(dr, axis=1, keepdims=True)
        n = np.empty_like(x)
        start = int(np.searchsorted(grid, u_ref))
        n[start] = np.asarray(self.initial_normal()[0])
        for order in (range(start, len(grid) - 1), range(start, 0, -1)):
            for i in order:
                j = i + 1 if order.step > 0 else i - 1
                v1 = x[j] - x[i]
                c1 = v1 @ v1
                if c1 == 0:
                    n[j] = n[i]
                    continue
                rl, tl = n[i] - (2 / c1) * (v1 @ n[i]) * v1, t[i] - (2 / c1) * (v1 @ t[i]) * v1
                v2 = t[j] - tl
                c2 = v2 @ v2
                n[j] = rl - (2 / c2) * (v2 @ rl) * v2 if c2 > 0 else rl
        return np.stack([np.interp(u, grid, n[:, k]) for k in range(3)], 1)

    def state_rate(self, point: PathPoint, state, du):
        """dN1/dt = -(N1, dT/du) T u', with dT/du = |r'| (k1 N1 + k2 N2); keeps N1 . T and |N1| constant."""
        dT_du = point.speed * (point.k1 * point.N1 + point.k2 * point.N2)
        return -dot_small(state, dT_du) * point.T * du

    def point(self, u, state=None) -> PathPoint:
        """The frame at u for the transported N1 = `state` (None: `init_state(u)`), re-orthonormalised
        against T = r'/|r'| so that integration drift does not reach the axes."""
        u = jnp.asarray(u, dtype=float)
        if state is None:
            state = self.init_state(u)
        r, d1, d2 = _position_and_derivatives(self.curve, u)
        speed = _safe_norm(d1)
        T = d1 / speed
        n = state - dot_small(state, T) * T
        N1 = n / _safe_norm(n)
        N2 = jnp.cross(T, N1)
        return PathPoint(r=r, T=T, N1=N1, N2=N2, k1=dot_small(N1, d2) / speed**2, k2=dot_small(N2, d2) / speed**2,
                         w=jnp.zeros_like(speed), speed=speed)

    def exists_at(self, point: PathPoint):
        """Everywhere on a regular curve; False only for a state that is not finite (a refused normal)."""
        return jnp.all(jnp.isfinite(point.N1))

    def observables(self, point: PathPoint, q) -> dict:
        """kappa = hypot(k1, k2), k1, k2 and det_Pbar = 1/(1 - k1 q2 - k2 q3)."""
        return {"kappa": jnp.hypot(point.k1, point.k2), "k1": point.k1, "k2": point.k2, **super().observables(point, q)}
