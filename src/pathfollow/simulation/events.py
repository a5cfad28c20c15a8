"""Conditions that stop a run (or switch the paper's law), as functions that cross zero."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ..control import normal_offsets
from .closed_loop import ClosedLoop

REASONS = {
    "singular": "the arm reached a singular configuration (singularity margin below {singular_margin:g}); "
    "the paper stops the motion there (section 4.2)",
    "tube": "the end-effector left the tube where the orthogonal projection is unique "
    "(kappa*|q| reached {tube:g}; at kappa*q2 = 1 the path kinematics are singular)",
    "curvature": "the curvature vanished along the path (kappa below {kappa_min:g} 1/m): "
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

    def describe(self, key: str) -> str:
        return REASONS[key].format(
            singular_margin=self.singular_margin, tube=self.tube, kappa_min=self.kappa_min
        )


STOP_KEYS = ("singular", "tube", "curvature")


def stop_conditions(loop: ClosedLoop, limits: Limits):
    """Functions (t, y, args) -> real, positive while the run may go on, in STOP_KEYS order."""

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

    return [singular, tube, curvature]


def switch_condition(loop: ClosedLoop, limits: Limits):
    """Positive while |q2| > q2_switch."""

    def switch(t, y, args, **kw):
        theta, _, _, u = loop.split(y)
        kin = loop.controller.kinematic
        frame = kin.curve.frame(u)
        return jnp.abs(normal_offsets(frame, kin.arm.fk(theta))[1]) - limits.q2_switch

    return switch
