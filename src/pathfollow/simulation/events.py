"""Conditions that stop a run (or switch the paper's law), as functions that cross zero."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..control import normal_offsets
from .closed_loop import ClosedLoop

REASONS = {
    "singular": "the arm reached a singular configuration (singularity margin below {singular_margin:g}); "
    "the paper stops the motion there (section 4.2)",
    "tube": "the end-effector left the tube where the orthogonal projection is unique "
    "(kappa*|q| reached {tube:g}; at kappa*q2 = 1 the path kinematics are singular)",
    "curvature": "the curvature vanished along the path (kappa below {kappa_min:g} 1/m): "
    "the Serret-Frenet frame does not exist there",
    "paper_singular": "|q2| fell below q2_switch: the paper's form (29)-(32) is singular on the path "
    "(det P = -1/(kappa q2)), and near_path = \"stop\"",
    "curvature_zero": "the foot point reached u = {u_zero:.10g}, where the curvature of the path vanishes: "
    "the Serret-Frenet frame does not exist there",
}


class Limits(eqx.Module):
    """Where a run stops: arm singularity margin (dimensionless for the RTR: min(|sin theta3|,
    |l3 cos theta3 + l2|/(l2 + l3))), the tube kappa*sqrt(q2^2 + q3^2) < tube (< 1), and the
    curvature kappa > kappa_min. `q2_switch`: in formulation "paper", |q2| below which the
    consistent law takes over (the paper: "switch near the path")."""

    singular_margin: float = 1e-2
    tube: float = 0.9
    kappa_min: float = 1e-6
    q2_switch: float = 1e-3

    def describe(self, key: str, u_zero: float | None = None) -> str:
        return REASONS[key].format(
            singular_margin=float(self.singular_margin),
            tube=float(self.tube),
            kappa_min=float(self.kappa_min),
            u_zero=u_zero,
        )


#: One name per stop condition, in the order of `stop_conditions`.
STOP_KEYS = ("singular", "tube", "curvature", "curvature_zero", "curvature_zero")
#: Half-width (in u) of the band around a zero of the curvature where a run stops.
ZERO_BAND = 1e-6
_NONE = 1e300


def curvature_zeros_between(curve, u0: float, s_lo: float, s_hi: float, kappa_min: float) -> np.ndarray:
    """Zeros of the curvature between arc lengths s_lo and s_hi measured from u0."""
    from ..geometry import parameter_at_arc_length

    u_lo = float(parameter_at_arc_length(curve, u0, s_lo))
    u_hi = float(parameter_at_arc_length(curve, u0, s_hi))
    return curve.curvature_zeros(min(u_lo, u_hi), max(u_lo, u_hi), kappa_min)


def curvature_barriers(loop: ClosedLoop, y0, ts, limits: Limits, margin: float = 1.0):
    """The nearest zeros of the curvature below and above the start's u (+-1e300 if none), over
    the u-range the foot point can reach: s_d over the horizon, widened by the start's offset
    and `margin` metres. A kappa = 0 point is a touch, not a crossing, so the condition
    kappa - kappa_min can be stepped over; crossing u = u_zero cannot."""
    kin = loop.controller.kinematic
    theta, _, s0, u0 = loop.split(jnp.asarray(y0))
    s_d = np.asarray(jax.vmap(lambda t: kin.reference.xi_d(t)[0])(jnp.asarray(ts)))
    offset = float(np.linalg.norm(np.asarray(kin.arm.fk(theta) - kin.curve.frame(u0).r)))
    s_lo = min(float(s_d.min()), float(s0)) - margin - offset
    s_hi = max(float(s_d.max()), float(s0)) + margin + offset
    zeros = curvature_zeros_between(kin.curve, float(u0), s_lo - float(s0), s_hi - float(s0), float(limits.kappa_min))
    below = zeros[zeros < float(u0)]
    above = zeros[zeros > float(u0)]
    return (
        jnp.asarray(below.max() if below.size else -_NONE),
        jnp.asarray(above.min() if above.size else _NONE),
    )


def stop_conditions(loop: ClosedLoop, limits: Limits, barriers):
    """Functions (t, y, args) -> real, positive while the run may go on, in STOP_KEYS order.
    `barriers` = (u_below, u_above) from `curvature_barriers`."""
    u_below, u_above = barriers

    def geometry(y):
        theta, _, _, u = loop.split(y)
        kin = loop.controller.kinematic
        frame = kin.curve.frame(u)
        return frame, normal_offsets(frame, kin.arm.fk(theta)), theta

    def singular(t, y, args, **kw):
        return loop.plant.singularity_margin(loop.split(y)[0]) - limits.singular_margin

    def tube(t, y, args, **kw):
        frame, q, _ = geometry(y)
        return limits.tube - frame.kappa * jnp.hypot(q[1], q[2])

    def curvature(t, y, args, **kw):
        return geometry(y)[0].kappa - limits.kappa_min

    def below(t, y, args, **kw):
        return loop.split(y)[3] - (u_below + ZERO_BAND)

    def above(t, y, args, **kw):
        return (u_above - ZERO_BAND) - loop.split(y)[3]

    return [singular, tube, curvature, below, above]


def switch_condition(loop: ClosedLoop, limits: Limits):
    """Two functions, positive while q2 > q2_switch and q2 > -q2_switch respectively. The band
    |q2| < q2_switch is entered through one of its edges, a crossing that a step cannot hide
    (|q2| - q2_switch could be positive at both ends of a step that jumps over the band)."""

    def q2(y):
        theta, _, _, u = loop.split(y)
        kin = loop.controller.kinematic
        frame = kin.curve.frame(u)
        return normal_offsets(frame, kin.arm.fk(theta))[1]

    def upper(t, y, args, **kw):
        return q2(y) - limits.q2_switch

    def lower(t, y, args, **kw):
        return q2(y) + limits.q2_switch

    return [upper, lower]
