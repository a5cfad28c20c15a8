"""How the foot point r(s) of the path coordinates is chosen (`[path] projection`).

`OrthogonalFoot` (default, the paper's): s is the orthogonal projection (7) of the end
effector, q1 = (T, p - r) = 0, xi = (s, q2, q3) and xi' = Pbar p'. The description holds inside
the tube kappa |q| < 1 only: a start outside it is refused and a run stops at the `tube` event.

`FreeFoot(gain)` (the non-orthogonal Serret-Frenet parametrization, Dyba & Frego 2024): s is a
state driven by a law of its own,
    s' = s'_d - k_s e_s + gain q1       (k_s = K_p[0], e_s = s - s_d),
and q = Q^T (p - r(s)) = (q1, q2, q3) has a tangential part. The map (s, p) -> (s, q) is a
global diffeomorphism (Q is a rotation): there is no tube, no focal surface. Differentiating
p = r(s) + Q q along any adapted frame:
    q' = Q^T p' - s' c(q),  c(q) = (1 - k1 q2 - k2 q3, k1 q1 - w q3, k2 q1 + w q2)
(`AbstractPathFrame.carried`). The law (36) commands p' by Q^T p' = s' c(q) + (-k_s q1,
q2d' - K_p[1] e2, q3d' - K_p[2] e3), so that, once theta' = theta'_ref,
    e_s' = -k_s e_s + gain q1,  q1' = -k_s q1,  e2' = -K_p[1] e2,  e3' = -K_p[2] e3
(docs/path-kinematics.md, "The free foot point": the Lyapunov function and its rate).
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ._frames import AbstractPathFrame, PathPoint

#: the values of `[path] projection`
PROJECTIONS = ("orthogonal", "free")


class AbstractFoot(eqx.Module):
    """The foot point's law: its rates, the position task of (36) in the offsets it defines,
    the conditions where the description ends, and the norm of the errors it drives to zero."""

    #: what `[path] projection` calls it
    name: ClassVar[str] = ""
    #: whether the description holds only inside the tube (the start check, the `tube` stop)
    tube_bounded: ClassVar[bool] = True

    @abc.abstractmethod
    def rates(self, frame: AbstractPathFrame, point: PathPoint, q, dp, commanded: Callable):
        """(s', u') of the foot point for the end-effector velocity p'; `commanded()` is the law's
        s'_ref = s'_d - K_p[0] e_s (a callable: evaluated only by a foot that needs it)."""

    @abc.abstractmethod
    def task(self, frame: AbstractPathFrame, point: PathPoint, q, v, k_t):
        """(B, b, s'): the position rows of (36) as B p' = b for the commanded rates v = xi'_d -
        K_p e_xi of (s, q2, q3), with k_t the tangential gain; s' the foot point's rate (the
        orientation task turns the tool with it)."""

    def stop_conditions(self, frame: AbstractPathFrame) -> list[tuple[str, Callable]]:
        """(outcome name, g(point, q) -> real): g > 0 while the description holds."""
        return []

    def error_norm(self, e, q) -> Float[Array, ""]:
        """|errors| of the path coordinates (e = e_xi, q the offsets): what must vanish."""
        return jnp.linalg.norm(e)


class OrthogonalFoot(AbstractFoot):
    """The orthogonal projection (7): s' = (T, p') / (1 - k1 q2 - k2 q3) (the frame's
    `path_rates`), the rows Pbar p' = v, valid inside the tube."""

    name: ClassVar[str] = "orthogonal"
    tube_bounded: ClassVar[bool] = True

    def rates(self, frame, point, q, dp, commanded):
        return frame.path_rates(point, q, dp)

    def task(self, frame, point, q, v, k_t):
        return frame.coordinate_matrix(point, q), v, v[0]

    def stop_conditions(self, frame):
        return [("tube", lambda pt, q: frame.tube - frame.tube_measure(pt, q))]


class FreeFoot(AbstractFoot):
    """The free foot point: s' = s'_ref + gain q1, the rows Q^T p' = s' c(q) + (-k_t q1, v2, v3);
    no tube (module docstring). `gain` [1/s] > 0 pulls the foot point towards the end
    effector's tangential position."""

    name: ClassVar[str] = "free"
    tube_bounded: ClassVar[bool] = False
    gain: Float[Array, ""] = 1.0

    def rates(self, frame, point, q, dp, commanded):
        ds = commanded() + self.gain * q[0]
        return ds, ds / point.speed

    def task(self, frame, point, q, v, k_t):
        ds = v[0] + self.gain * q[0]
        return point.Q.T, ds * frame.carried(point, q) + jnp.stack([-k_t * q[0], v[1], v[2]]), ds

    def error_norm(self, e, q):
        return jnp.linalg.norm(jnp.concatenate([e, q[:1]]))


def make_foot(projection: str = "orthogonal", gain=None) -> AbstractFoot:
    """The foot point of `[path] projection` (`gain`: `[path] projection_gain`, for "free")."""
    if projection == "orthogonal":
        return OrthogonalFoot()
    if projection == "free":
        return FreeFoot() if gain is None else FreeFoot(gain=gain)
    raise ValueError(f"projection must be one of {PROJECTIONS}, got {projection!r}")
