"""The controller as a component of someone else's control loop: `init(t0, theta, theta') -> state`
and `step(state, t, theta, theta') -> (torque, state, signals)`, one compiled call a sample
(docs/controller.md).

The step sees only what a robot's interface gives it - the time and the measured joints at the
samples - and advances the controller's own state over the elapsed time h = t - t_prev:

1. the foot point (s, u) and the frame's transported state, by classical RK4 of their rates
   (`ClosedLoop.velocities`, the consistent path kinematics from the measured joint velocities)
   along the cubic Hermite interpolant of the joints between the two samples (theta, theta' at
   both ends: O(h^4) in theta), `path_substeps` steps;
2. then one Newton step of the orthogonal projection (7): q1 = (T, p - r) -> 0 at the measured
   p = k(theta), which moves u by q1 / (|r'| (1 - k1 q2 - k2 q3)) and s by |r'| times that - the
   path rates of an end-effector displacement q1 T (`AbstractPathFrame.path_rates`), the frame's
   state moved with it. The integration keeps q1 at O(h^5) per sample, the Newton step removes
   what is left quadratically, so the foot point stays on the projection to rounding however
   long the loop runs (tests/test_controller.py: 1e5 steps);
3. the law's own state (the adaptive estimate) by one Euler step of the rate it had at the
   previous sample (as a discrete-time implementation updates it);
4. the torque: `ClosedLoop.actuation` at (t, measured joints, the new foot point) - (36)
   differentiated along the motion, then the law, then the plant's `actuate` (a torque limit);
5. the stop conditions (`ClosedLoop.stop_conditions`) as flags: a real condition fires when its
   sign differs from the previous sample's, a boolean one when it holds. The step never raises;
   it reports (`signals["stop"]`, one flag per `Controller.stop_names`, latched in
   `signals["stopped"]`).

`simulate_sampled` and `simulate_mujoco` run this same `controller_step` at each sample, so a
robot driven by the step behaves as the offline sampled run of its scenario. The step is generic
over the `ClosedLoop`: it reads the loop only through its stages (`kinematics`, `velocities`,
`actuation`, `stop_conditions`), with the plant replaced by `MeasuredJoints` (the measurement is
given; only the plant's `actuate` is kept)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, PyTree

from ..control import FreeOrientation
from ..plants import AbstractPlant, JointState
from ._closed_loop import ClosedLoop
from ._start import InitialStateError, check_start
from ._state import LoopState

#: RK4 steps of the foot point over one sample interval unless told otherwise
PATH_SUBSTEPS = 1


class MeasuredJoints(AbstractPlant):
    """The plant as a controller on a robot sees it: (theta, theta') given by the robot's
    sensors (the state is `JointState`, measured as it is), the torque received through the
    wrapped plant's `actuate` (its torque limit). It is never integrated."""

    plant: AbstractPlant

    @property
    def n_joints(self) -> int:
        return self.plant.n_joints

    @property
    def torque_limit(self):
        return getattr(self.plant, "torque_limit", None)

    def init(self, theta, dtheta) -> JointState:
        return JointState(theta=theta, dtheta=dtheta)

    def measure(self, state: JointState):
        return state.theta, state.dtheta

    def actuate(self, torque):
        return self.plant.actuate(torque)

    def vector_field(self, t, state, torque):
        raise NotImplementedError("MeasuredJoints is a robot's measurement; it is not simulated")


def measured(loop: ClosedLoop) -> ClosedLoop:
    """`loop` with its plant seen through `MeasuredJoints` (idempotent)."""
    if isinstance(loop.plant, MeasuredJoints):
        return loop
    return eqx.tree_at(lambda l: l.plant, loop, MeasuredJoints(loop.plant))


class ControllerState(eqx.Module):
    """The controller's own state after a sample: its time t and measurement (theta, theta'),
    the foot point (s, u), the frame's transported state, the law's state and its rate there,
    the real stop conditions' values (for the next sample's sign test), whether a stop has
    fired, and the start's curve parameter (where the conditions look for the next zero of
    the curvature)."""

    t: Float[Array, ""]
    theta: Float[Array, " n"]
    dtheta: Float[Array, " n"]
    s: Float[Array, ""]
    u: Float[Array, ""]
    frame: PyTree
    law: PyTree
    law_rate: PyTree
    g: tuple
    stopped: Bool[Array, ""]
    u_start: Float[Array, ""]

    def loop_state(self, plant_state=None) -> LoopState:
        """The closed loop's state at this sample (the plant's state: the measured joints unless given)."""
        plant = JointState(self.theta, self.dtheta) if plant_state is None else plant_state
        return LoopState(plant=plant, s=self.s, u=self.u, frame=self.frame, controller=self.law)


def _values(loop: ClosedLoop, conds, t, k, state: LoopState) -> list:
    return [jnp.asarray(g(t, k, state)) for _, g, _ in conds]


def _real(vals) -> list:
    return [v.astype(float) for v in vals if not jnp.issubdtype(v.dtype, jnp.bool_)]


def controller_state(loop: ClosedLoop, t0, state: LoopState, u_start=None) -> ControllerState:
    """The controller's state at t0 from a loop state (its plant state read as the controller
    sees it): measured joints, foot point, frame and law state as given, the stop conditions'
    values there. Traceable; `loop` may be the simulated one or `measured`."""
    theta, dtheta = loop.plant.measure(state.plant)
    u_start = state.u if u_start is None else u_start
    m = measured(loop)
    st = LoopState(plant=JointState(theta, dtheta), s=state.s, u=state.u, frame=state.frame, controller=state.controller)
    conds = m.stop_conditions(u_start)
    g = tuple(_real(_values(m, conds, t0, m.kinematics(st), st)))
    law = state.controller
    return ControllerState(t=jnp.asarray(t0, dtype=float), theta=theta, dtheta=dtheta, s=jnp.asarray(state.s),
                           u=jnp.asarray(state.u), frame=state.frame, law=law,
                           law_rate=jax.tree.map(jnp.zeros_like, law), g=g, stopped=jnp.asarray(False),
                           u_start=jnp.asarray(u_start, dtype=float))


def _hermite(a: JointState, b: JointState, h, tau) -> JointState:
    """The cubic through (theta, theta') at both ends of an interval of length h, at fraction tau."""
    t2, t3 = tau * tau, tau * tau * tau
    theta = ((2 * t3 - 3 * t2 + 1) * a.theta + (t3 - 2 * t2 + tau) * h * a.dtheta + (3 * t2 - 2 * t3) * b.theta
             + (t3 - t2) * h * b.dtheta)
    dtheta = ((6 * t2 - 6 * tau) * (a.theta - b.theta) / h + (3 * t2 - 4 * tau + 1) * a.dtheta
              + (3 * t2 - 2 * tau) * b.dtheta)
    return JointState(theta=theta, dtheta=dtheta)


def advance_foot_point(loop: ClosedLoop, c: ControllerState, t, theta, dtheta, path_substeps: int = PATH_SUBSTEPS):
    """(s, u, frame state) at t: RK4 of the foot point's rates along the Hermite interpolant of the
    joints from c's sample to (t, theta, theta'), then one Newton step of the projection (the
    module's docstring). h = 0 (a second call at the same time) leaves the integral unchanged."""
    m = measured(loop)
    h = t - c.t
    hs = jnp.where(h > 0, h, 1.0)  # the Hermite slope divides by h; its rates are then multiplied by h = 0
    a, b = JointState(c.theta, c.dtheta), JointState(theta, dtheta)
    add = lambda y, k, w: jax.tree.map(lambda x, z: x + w * z, y, k)  # noqa: E731

    def rates(path, tau):
        s, u, frame = path
        st = LoopState(plant=_hermite(a, b, hs, tau), s=s, u=u, frame=frame)
        return m.velocities(m.kinematics(st), st)

    dt = h / path_substeps

    def rk4(i, path):
        tau0, dtau = i / path_substeps, 1.0 / path_substeps
        k1 = rates(path, tau0)
        k2 = rates(add(path, k1, dt / 2), tau0 + dtau / 2)
        k3 = rates(add(path, k2, dt / 2), tau0 + dtau / 2)
        k4 = rates(add(path, k3, dt), tau0 + dtau)
        return jax.tree.map(lambda y, p, q, r, w: y + dt * (p + 2 * q + 2 * r + w) / 6, path, k1, k2, k3, k4)

    s, u, frame = jax.lax.fori_loop(0, path_substeps, rk4, (c.s, c.u, c.frame))
    # one Newton step of (7) at the measured p: the path rates of the displacement q1 T
    st = LoopState(plant=b, s=s, u=u, frame=frame)
    k = m.kinematics(st)
    ds, du = m.frame.path_rates(k.point, k.q, k.point.T * k.q[0])
    dframe = m.frame.state_rate(k.point, frame, du)
    return s + ds, u + du, add(frame, dframe, 1.0)


def controller_step(loop: ClosedLoop, c: ControllerState, t, theta, dtheta, path_substeps: int = PATH_SUBSTEPS):
    """One sample of the controller (the module's docstring): (torque, next state, signals).
    `signals`: e (e_s, e_2, e_3) [m], q1 (the projection's residual (T, p - r) [m]), s, u,
    singularity_margin, tube (the tube measure), e_rot [rad] (with an orientation task), saturated
    (per joint, with a torque limit), stop (one flag per condition of `loop.stop_conditions`, fired
    at this sample), stopped (any fired at this sample or before). Traceable; never raises."""
    m = measured(loop)
    t = jnp.asarray(t, dtype=float)
    theta, dtheta = jnp.asarray(theta, dtype=float), jnp.asarray(dtheta, dtype=float)
    s, u, frame = advance_foot_point(m, c, t, theta, dtheta, path_substeps)
    h = t - c.t
    law = jax.tree.map(lambda x, r: x + h * r, c.law, c.law_rate)
    st = LoopState(plant=JointState(theta, dtheta), s=s, u=u, frame=frame, controller=law)
    k, _, ref, dref, torque = m.actuation(t, st)
    ctrl = m.controller
    law_rate = ctrl.state_rate(k.theta, k.dtheta, ref, dref, law)
    if law_rate is None:
        law_rate = jax.tree.map(jnp.zeros_like, law)
    conds = m.stop_conditions(c.u_start)
    vals = _values(m, conds, t, k, st)
    flags, real, j = [], [], 0
    for v in vals:
        if jnp.issubdtype(v.dtype, jnp.bool_):
            flags.append(v)
        else:
            v = v.astype(float)
            flags.append(jnp.sign(v) != jnp.sign(c.g[j]))
            real.append(v)
            j += 1
    stop = jnp.stack(flags) if flags else jnp.zeros(0, dtype=bool)
    stopped = c.stopped | jnp.any(stop)
    xi_d = ctrl.kinematic.reference.xi_d(t)
    signals = {
        "e": jnp.stack([s, k.q[1], k.q[2]]) - xi_d,
        "q1": k.q[0],
        "s": s,
        "u": u,
        "singularity_margin": ctrl.kinematic.orientation.singularity_margin(ctrl.model, k.theta),
        "tube": m.frame.tube_measure(k.point, k.q),
        "stop": stop,
        "stopped": stopped,
    }
    if not isinstance(ctrl.kinematic.orientation, FreeOrientation):
        signals["e_rot"] = jnp.linalg.norm(ctrl.kinematic.orientation.error(ctrl.model, k.theta, k.point))
    limit = m.plant.torque_limit
    if limit is not None:
        signals["saturated"] = jnp.abs(ctrl.law(k.theta, k.dtheta, ref, dref, law)) > limit
    nxt = ControllerState(t=t, theta=theta, dtheta=dtheta, s=s, u=u, frame=frame, law=law, law_rate=law_rate,
                          g=tuple(real), stopped=stopped, u_start=c.u_start)
    return torque, nxt, signals


def check_sampleable(loop: ClosedLoop) -> None:
    """ValueError (one line) for a loop the step cannot run: the paper's mode switch."""
    if any(name == "switch" for name, _ in loop.controller.kinematic.mode_conditions()):
        raise ValueError("sampled control does not support the paper's mode switch (near_path = 'switch'); use "
                         "formulation 'consistent' (or the paper's with near_path = 'stop')")


# -- the host-side object ---------------------------------------------------------------------------

class _Static:
    """The loop's non-array part as a static argument of `jax.jit`, hashed once and interned (one
    instance per distinct part, the last few kept): jit hashes its static arguments at every call
    and compares them with the cached ones, and an equinox module's hash and == walk the module."""

    _interned: list[_Static] = []

    def __init__(self, static):
        self.static, self.hash = static, hash(static)

    @classmethod
    def of(cls, static) -> _Static:
        new = cls(static)
        for old in cls._interned:
            if old == new:
                return old
        cls._interned = [*cls._interned[-7:], new]
        return new

    def __hash__(self):
        return self.hash

    def __eq__(self, other):
        return self is other or (isinstance(other, _Static) and self.hash == other.hash and self.static == other.static)


#: how many times the step was traced in this process (tests/test_controller.py: once per structure)
TRACES = {"step": 0, "init": 0}


def _flat_step(treedef, static, path_substeps, state_def, numbers, state, t, theta, dtheta):
    """`controller_step` on flat lists (the loop's arrays, the state's leaves): what is jitted
    and what `export_controller` exports."""
    TRACES["step"] += 1
    loop = eqx.combine(jax.tree.unflatten(treedef, numbers), static.static)
    torque, nxt, signals = controller_step(loop, jax.tree.unflatten(state_def, state), t, theta, dtheta,
                                           path_substeps)
    return torque, jax.tree.leaves(nxt), signals


def _flat_init(treedef, static, s0, u0, search_window, numbers, t0, theta, dtheta):
    """The start check and the controller's state at t0 from the measured joints: the foot point
    by the global projection of k(theta) (`check_start` with theta), on flat lists."""
    TRACES["init"] += 1
    loop = eqx.combine(jax.tree.unflatten(treedef, numbers), static.static)
    c = check_start(loop, s0=s0, u0=u0, theta=theta, dtheta=dtheta, search_window=search_window)
    state = controller_state(loop, t0, c.state, u_start=c.u_start)
    checks = {name: getattr(c, name) for name in CHECKS}
    return jax.tree.leaves(state), c.ok, checks


#: the start's conditions (`StartCheck`) that `init` checks, by name
CHECKS = ("regular", "frame_exists", "reachable", "inside_tube", "unique_projection", "within_limits", "arm_margin")

_step_jit = jax.jit(_flat_step, static_argnums=(0, 1, 2, 3))
_init_jit = jax.jit(_flat_init, static_argnums=(0, 1))


class Controller:
    """A closed loop's controller as a component: `init(t0, theta, theta') -> state`,
    `step(state, t, theta, theta') -> (torque, state, signals)`, each one compiled call (traced
    at the first call, never again for the same structure: `TRACES`). `loop`: the closed loop
    (its plant's `actuate` is kept: a torque limit), prepared for the run's range
    (`simulation.prepared`); `s0`, `u0`, `search_window`: where `init` looks for the foot point of
    the measured start (`check_start` with theta). `path_substeps`: RK4 steps of the foot point per
    sample interval. `stop_names`: the name of each flag of `signals["stop"]`."""

    def __init__(self, loop: ClosedLoop, *, s0=0.0, u0=0.0, search_window=5.0, path_substeps: int = PATH_SUBSTEPS):
        check_sampleable(loop)
        self.loop = measured(loop)
        self.path_substeps = int(path_substeps)
        self.s0, self.u0, self.search_window = (jnp.asarray(float(x)) for x in (s0, u0, search_window))
        dynamic, static = eqx.partition(self.loop, eqx.is_array)
        self.numbers, self.treedef = jax.tree.flatten(dynamic)
        self.static = _Static.of(static)
        self.n = self.loop.n
        self.stop_names = tuple(name for name, _, _ in self.loop.stop_conditions(self.u0))
        self._state_def = None

    def _check(self, t0, theta, dtheta):
        arr = lambda x: jnp.asarray(x, dtype=float)  # noqa: E731
        return _init_jit(self.treedef, self.static, self.s0, self.u0, self.search_window, self.numbers, arr(t0),
                         arr(theta), arr(dtheta))

    def check(self, t0, theta, dtheta) -> dict:
        """The start's conditions at the measured joints (name -> bool; `CHECKS`)."""
        _, _, checks = self._check(t0, theta, dtheta)
        return {k: bool(v) for k, v in checks.items()}

    def init(self, t0, theta, dtheta) -> ControllerState:
        """The controller's state at t0 from the measured joints (before the loop starts: it raises
        `InitialStateError` naming the failed start conditions, the one place that raises)."""
        theta, dtheta = np.asarray(theta, dtype=float), np.asarray(dtheta, dtype=float)
        if theta.shape != (self.n,) or dtheta.shape != (self.n,):
            raise InitialStateError("initial.theta", f"init needs {self.n} joint positions and velocities, got {theta.shape} and "
                                       f"{dtheta.shape}")
        leaves, ok, checks = self._check(t0, theta, dtheta)
        if not bool(ok):
            failed = ", ".join(k for k, v in checks.items() if not bool(v))
            raise InitialStateError("initial.theta", f"the measured start fails its check: {failed}")
        return self.state_from_leaves(leaves)

    def state_def(self):
        """The tree structure of the controller's state."""
        if self._state_def is None:
            z, zero = jnp.zeros(self.n), jnp.zeros(())
            loop = self.loop
            state = jax.eval_shape(lambda: controller_state(loop, zero, LoopState(
                plant=JointState(z, z), s=zero, u=zero, frame=loop.frame.init_state(zero),
                controller=loop.controller.init_state())))
            self._state_def = jax.tree.structure(state)
        return self._state_def

    def state_from_leaves(self, leaves) -> ControllerState:
        return jax.tree.unflatten(self.state_def(), list(leaves))

    def from_loop_state(self, t0, state: LoopState) -> ControllerState:
        """The controller's state at t0 from a closed loop's state (as `simulate_sampled` starts)."""
        return _from_loop_state(self.loop, jnp.asarray(t0, dtype=float), state)

    def step(self, state: ControllerState, t, theta, dtheta):
        """One sample: (torque, next state, signals) (`controller_step`)."""
        torque, leaves, signals = self.step_flat(jax.tree.leaves(state), t, theta, dtheta)
        return torque, jax.tree.unflatten(self.state_def(), leaves), signals

    def step_flat(self, leaves, t, theta, dtheta):
        """`step` on the state's leaves (a list of arrays): what the exported file runs."""
        return _step_jit(self.treedef, self.static, self.path_substeps, self.state_def(), self.numbers, list(leaves),
                         jnp.asarray(t, dtype=float), jnp.asarray(theta, dtype=float),
                         jnp.asarray(dtheta, dtype=float))


@eqx.filter_jit
def _from_loop_state(loop, t0, state):
    return controller_state(loop, t0, state)
