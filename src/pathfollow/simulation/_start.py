"""The start of a run, checked once and traceably: the initial `LoopState` and one boolean per
condition. `initial_state` raises from it (one message naming the scenario key); a sweep marks
its invalid rows from the same booleans."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float

from .._errors import PathfollowError
from .._jax import device_array
from .._programs import cached_program
from ..control import FreeOrientation
from ..geometry import arc_length, parameter_at_arc_length, project
from ..robots import damped_least_squares
from ._closed_loop import ClosedLoop
from ._state import LoopState


class InitialStateError(PathfollowError, ValueError):
    """A start that cannot be simulated; `key` names the scenario key to change."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


class StartCheck(eqx.Module):
    """The initial state and each condition of a valid start, with the numbers behind them:
    regular (|r'| > 0 at the start), frame_exists (e.g. kappa > kappa_min for Frenet), reachable
    (inverse kinematics), inside_tube (tube measure < the frame's tube), unique_projection (the
    start projects to one foot point - the intended one for an offset start; both True for a
    free foot point, which needs neither), within_limits (the
    joints inside the model's joint limits), arm_margin (the model's singularity margin > the
    controller's)."""

    state: LoopState
    regular: Bool[Array, ""]
    frame_exists: Bool[Array, ""]
    reachable: Bool[Array, ""]
    inside_tube: Bool[Array, ""]
    unique_projection: Bool[Array, ""]
    within_limits: Bool[Array, ""]
    arm_margin: Bool[Array, ""]
    # the numbers the messages quote
    p: Float[Array, "3"]
    u_start: Float[Array, ""]
    speed: Float[Array, ""]
    curvature: Float[Array, ""]
    tube_measure: Float[Array, ""]
    distance: Float[Array, ""]
    runner_up: Float[Array, ""]
    u_projected: Float[Array, ""]
    margin: Float[Array, ""]
    theta: Float[Array, " n"]

    @property
    def ok(self) -> Bool[Array, ""]:
        return (self.regular & self.frame_exists & self.reachable & self.inside_tube & self.unique_projection
                & self.within_limits & self.arm_margin)


def check_start(loop: ClosedLoop, *, s0=0.0, u0=0.0, offset=None, theta=None, dtheta=None, elbow: str = "up",
                seed=None, search_window: float = 5.0) -> StartCheck:
    """Check a start and build its state (traceable; `offset` or `theta` chosen statically).

    With `offset` = (q2, q3) the end-effector starts at r(s0) + q2 N1(s0) + q3 N2(s0), the arm
    placed by the model's closed-form inverse kinematics on the `elbow` branch where it has one
    (the RTR), else by damped least squares from `seed` (default: the model's home posture, or
    zeros) - with an orientation task on the tool's rotation too, the desired one at r(s0); with
    `theta` it starts there and s0 only centres the projection search (+-
    search_window in u): the foot point is the nearest point of the curve there. With a free
    foot point (`geometry.FreeFoot`) neither the tube nor a unique projection is required: an
    offset start's foot point is s0 as given, a theta start's the nearest point in the window
    (q1 = 0 unless it is at the window's end). u0 is the curve parameter where s = 0; theta' = `dtheta` (zero if None)."""
    frame, ctrl = loop.frame, loop.controller
    model, curve = ctrl.model, frame.curve
    u_start = parameter_at_arc_length(curve, u0, s0)
    start_point = frame.point(u_start, frame.init_state(u_start))
    if theta is None:
        q2, q3 = jnp.asarray(offset, dtype=float)
        p = start_point.r + q2 * start_point.N1 + q3 * start_point.N2
        if seed is None and type(model).closed_form_ik:
            th, reachable = model.inverse_kinematics(p, elbow)
        else:
            home = getattr(model, "home", None)
            start = seed if seed is not None else (jnp.zeros(model.n_coordinates) if home is None else home)
            orientation = ctrl.kinematic.orientation
            # with an orientation task the tool also starts at its desired rotation there
            rotation = None if isinstance(orientation, FreeOrientation) else orientation.desired(start_point)
            th, reachable = damped_least_squares(model, p, start, rotation=rotation)
    else:
        th = jnp.asarray(theta, dtype=float)
        p, reachable = model.fk(th), jnp.asarray(True)
    proj = project(curve, p, u_start - search_window, u_start + search_window, tube=frame.tube)
    if theta is None:
        u, s = u_start, jnp.asarray(s0, dtype=float)
        unique = (proj.runner_up > proj.distance * (1 + 1e-6)) & (jnp.abs(proj.u - u_start) < 1e-6)
    else:
        u = proj.u
        s = s0 + arc_length(curve, u_start, u)
        unique = proj.runner_up > proj.distance * (1 + 1e-6)
    frame_state = frame.init_state(u)
    point = frame.point(u, frame_state)
    measure = frame.tube_measure(point, frame.offsets(point, p))
    inside = measure < frame.tube
    if not ctrl.kinematic.foot.tube_bounded:  # a free foot point: no tube, any foot point will do
        inside = unique = jnp.asarray(True)
    margin = model.singularity_margin(th)
    lo, hi = model.joint_limits()
    dth = jnp.zeros(loop.n, dtype=th.dtype) if dtheta is None else jnp.asarray(dtheta, dtype=float)
    state = LoopState(plant=loop.plant.init(th, dth), s=jnp.asarray(s, dtype=float), u=jnp.asarray(u, dtype=float),
                      frame=frame_state, controller=ctrl.init_state())
    return StartCheck(
        state=state, regular=point.speed > 1e-12, frame_exists=frame.exists_at(point), reachable=reachable,
        inside_tube=inside, unique_projection=unique, within_limits=jnp.all((th >= lo) & (th <= hi)),
        arm_margin=margin > ctrl.singular_margin, p=p, u_start=u_start, speed=point.speed,
        curvature=jnp.hypot(point.k1, point.k2), tube_measure=measure, distance=proj.distance,
        runner_up=proj.runner_up, u_projected=proj.u, margin=margin, theta=th,
    )


# one compiled call (the projection's global search, the inverse kinematics): run eagerly, its
# hundred small operations cost a new process about a second of compiling; from the active
# program cache (pathfollow._programs) a new process does not trace it either
_check_start = cached_program(check_start)


def initial_state(loop: ClosedLoop, *, s0: float = 0.0, u0: float = 0.0, offset=None, theta=None, dtheta=None,
                  elbow: str = "up", seed=None, search_window: float = 5.0) -> LoopState:
    """The checked initial state of `loop` (see `check_start`); raises InitialStateError naming
    the first condition that fails and the scenario key to change."""
    n = loop.n
    if (offset is None) == (theta is None):
        raise InitialStateError("initial", "give one of offset and theta")
    key = "initial.offset" if theta is None else "initial.theta"
    m = loop.controller.model.n_coordinates  # n, or more where the velocities are auxiliary ones (a mobile base)
    what = f"the arm has {n} joints" if m == n else f"the mobile manipulator has {m} coordinates: x, y, phi, 2 wheels, {m - 5} joints"
    if theta is not None and np.shape(theta) != (m,):
        raise InitialStateError("initial.theta", f"needs {m} joint values ({what}), got {np.size(theta)}")
    if dtheta is not None and np.shape(dtheta) != (n,):
        raise InitialStateError("initial.dtheta", f"needs {n} joint velocities (the arm has {n} joints), got {np.size(dtheta)}")
    if seed is not None and np.shape(seed) != (m,):
        raise InitialStateError("initial.seed", f"needs {m} joint values ({what}), got {np.size(seed)}")
    arr = lambda x: None if x is None else device_array(x, float)  # noqa: E731  (numbers traced, not static)
    c = _check_start(loop, s0=arr(s0), u0=arr(u0), offset=arr(offset), theta=arr(theta), dtheta=arr(dtheta),
                     elbow=elbow, seed=arr(seed), search_window=arr(search_window))
    f = lambda x: float(np.asarray(x))  # noqa: E731
    tube = f(loop.frame.tube)
    if not bool(c.regular):
        raise InitialStateError("path", f"the curve is not regular at the start (|r'(u)| = {f(c.speed):.3g} at u = {f(c.state.u):g})")
    if not bool(c.frame_exists):
        if loop.frame.name == "frenet":
            raise InitialStateError(
                "path",
                f"the curvature is {f(c.curvature):.3g} 1/m at the start (u = {f(c.state.u):g}): the Serret-Frenet "
                'frame does not exist where kappa = 0; choose a curved path, another s0 or frame = "rotation-minimizing"',
            )
        raise InitialStateError("path", f"the {loop.frame.name or 'path'} frame does not exist at the start "
                                        f"(u = {f(c.state.u):g}): check [path] normal")
    if theta is None and not bool(c.inside_tube):
        q2, q3 = (float(v) for v in offset)
        raise InitialStateError(
            key,
            f"offset ({q2:g}, {q3:g}) m is outside the tube: kappa*|q| = {f(c.tube_measure):.3g}, "
            f"must be < {tube:g} (1/kappa = {1 / f(c.curvature):.3g} m)",
        )
    if not bool(c.reachable):
        how = "" if theta is not None or (seed is None and type(loop.controller.model).closed_form_ik) else (
            " (damped least squares from the seed found no solution inside the joint limits; try initial.seed)")
        raise InitialStateError(key, f"the start point ({', '.join(f'{float(v):.4g}' for v in c.p)}) m is out of the "
                                     f"arm's reach{how}")
    if not bool(c.within_limits):
        lo, hi = (np.asarray(x) for x in loop.controller.model.joint_limits())
        th = np.asarray(c.theta)
        i = int(np.argmax(np.maximum(lo - th, th - hi)))
        raise InitialStateError(key, f"joint {i + 1} starts at {th[i]:.6g}, outside its limits [{lo[i]:.6g}, {hi[i]:.6g}]")
    if loop.controller.kinematic.foot.tube_bounded and not (bool(c.inside_tube)
                                                            and bool(c.runner_up > c.distance * (1 + 1e-6))):
        raise InitialStateError(
            key,
            f"the start point is outside the tube where the orthogonal projection is unique "
            f"(kappa*distance = {f(c.tube_measure):.3g}, limit {tube:g}; "
            f"distance {f(c.distance):.3g} m, next foot point at {f(c.runner_up):.3g} m)",
        )
    if not bool(c.unique_projection):
        raise InitialStateError(key, f"the start point projects to u = {f(c.u_projected):.6g}, not to the start "
                                     f"u = {f(c.u_start):.6g}: outside the tube")
    if not bool(c.arm_margin):
        raise InitialStateError(key, f"the arm starts at a singular configuration (margin {f(c.margin):.3g} <= "
                                     f"{f(loop.controller.singular_margin):g})")
    return c.state
