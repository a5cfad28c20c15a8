"""The initial state y0 = (theta, theta', s, u) from a place on the path and an offset, or from
joint angles - checked: reachable, regular, inside the tube, away from arm singularities."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..geometry import Curve, parameter_at_arc_length, project
from ..geometry.arclength import arc_length
from ..robots import Arm
from .events import Limits


class InitialStateError(ValueError):
    """A start that cannot be simulated; `key` names the scenario key to change."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


def initial_state(
    curve: Curve,
    arm: Arm,
    *,
    s0: float = 0.0,
    u0: float = 0.0,
    offset=None,
    theta=None,
    dtheta=None,
    elbow: str = "up",
    limits: Limits = Limits(),
    search_window: float = 5.0,
) -> np.ndarray:
    """y0 for `ClosedLoop`. u0 is the curve parameter where s = 0; s0 the arc length of the start.

    With `offset` = (q2, q3) the end-effector starts at r(s0) + q2 N(s0) + q3 B(s0) (the arm
    placed by inverse kinematics on the `elbow` branch); with `theta` it starts there and s0 is
    only where the projection search is centred (+- search_window in u)."""
    u_start = float(parameter_at_arc_length(curve, u0, s0))
    frame = curve.frame(u_start)
    if not float(frame.speed) > 1e-12:
        raise InitialStateError("path", f"the curve is not regular at the start (|r'(u)| = {float(frame.speed):.3g} at u = {u_start:g})")
    if not float(frame.kappa) > limits.kappa_min:
        raise InitialStateError(
            "path",
            f"the curvature is {float(frame.kappa):.3g} 1/m at the start (u = {u_start:g}): "
            "the Serret-Frenet frame does not exist where kappa = 0; choose a curved path or another s0",
        )
    if theta is None:
        q2, q3 = (float(v) for v in offset)
        if not frame.kappa * np.hypot(q2, q3) < limits.tube:
            raise InitialStateError(
                "initial.offset",
                f"offset ({q2:g}, {q3:g}) m is outside the tube: kappa*|q| = {float(frame.kappa) * np.hypot(q2, q3):.3g}, "
                f"must be < {limits.tube:g} (1/kappa = {1 / float(frame.kappa):.3g} m)",
            )
        p = frame.r + q2 * frame.N + q3 * frame.B
        if not hasattr(arm, "inverse_kinematics"):
            raise InitialStateError("initial.offset", "this arm has no inverse kinematics: give initial.theta")
        th, reachable = arm.inverse_kinematics(p, elbow)
        if not bool(reachable):
            raise InitialStateError(
                "initial.offset",
                f"the start point ({', '.join(f'{float(c):.4g}' for c in p)}) m is out of the arm's reach",
            )
        th = np.asarray(th)
        s_start, u_found = s0, u_start
        key = "initial.offset"
    else:
        th = np.asarray(theta, dtype=float)
        if th.shape != (arm.n_joints,):
            raise InitialStateError("initial.theta", f"needs {arm.n_joints} joint values, got {th.size}")
        p = arm.fk(jnp.asarray(th))
        u_found = None
        key = "initial.theta"
    proj = project(curve, p, u_start - search_window, u_start + search_window)
    if not bool(proj.inside_tube):
        raise InitialStateError(
            key,
            f"the start point is outside the tube where the orthogonal projection is unique "
            f"(kappa*distance = {float(proj.kappa_distance):.3g}, limit {limits.tube:g}; "
            f"distance {float(proj.distance):.3g} m, next foot point at {float(proj.runner_up):.3g} m)",
        )
    if u_found is None:
        u_found = float(proj.u)
        s_start = s0 + float(arc_length(curve, u_start, u_found))
    elif abs(float(proj.u) - u_found) > 1e-6:
        raise InitialStateError(key, f"the start point projects to u = {float(proj.u):.6g}, not to the start u = {u_found:.6g}: outside the tube")
    margin = float(arm.singularity_margin(jnp.asarray(th)))
    if not margin > limits.singular_margin:
        raise InitialStateError(key, f"the arm starts at a singular configuration (margin {margin:.3g} <= {limits.singular_margin:g})")
    dth = np.zeros(arm.n_joints) if dtheta is None else np.asarray(dtheta, dtype=float)
    if dth.shape != (arm.n_joints,):
        raise InitialStateError("initial.dtheta", f"needs {arm.n_joints} joint velocities, got {dth.size}")
    return np.concatenate([th, dth, [s_start, u_found]])
