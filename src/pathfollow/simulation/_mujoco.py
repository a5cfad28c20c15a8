"""Sampled control on MuJoCo: the loop of `simulate_sampled` with `plants.MuJoCoPlant` as the
plant. MuJoCo runs one case at a time on the CPU, so this is one Python loop over the control
periods (a sweep of MuJoCo runs would distribute the cases, e.g. with Dask, not vmap them); the
controller, the foot point and the stop conditions are one jitted function called once a period."""

from __future__ import annotations

import dataclasses
import functools
import sys

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..plants import JointState, MuJoCoPlant, NoisyMeasurement
from ._closed_loop import ClosedLoop
from ._outcome import code_of, describe
from ._result import Result
from ._sampled import DEFAULT_SUBSTEPS, _fired, checked_rows, control_sample, initial_values
from ._solve import prepared
from ._state import LoopState


def _engine(plant) -> MuJoCoPlant:
    """The MuJoCo plant inside the loop's plant (itself, or seen through noisy sensors)."""
    inner = plant.plant if isinstance(plant, NoisyMeasurement) else plant
    if not isinstance(inner, MuJoCoPlant):
        raise ValueError(f"simulate_mujoco needs a MuJoCoPlant (or one in NoisyMeasurement), got {type(inner).__name__}; "
                         "the JAX plants run with simulate or simulate_sampled")
    return inner


def _joints_of(plant, plant_state) -> JointState:
    """The MuJoCo plant's own state inside the loop's plant state."""
    return plant_state.inner if isinstance(plant, NoisyMeasurement) else plant_state


def _with_joints(plant, plant_state, joints: JointState):
    """The loop's plant state with MuJoCo's (theta, theta') in it (a noisy plant keeps its noise)."""
    return dataclasses.replace(plant_state, inner=joints) if isinstance(plant, NoisyMeasurement) else joints


def _hermite_midpoint(a: JointState, b: JointState, h) -> JointState:
    """(theta, theta') halfway through a step of length h, by the cubic through theta and theta'
    at both ends (error O(h^4) in theta, O(h^3) in theta')."""
    theta = (a.theta + b.theta) / 2 + h * (a.dtheta - b.dtheta) / 8
    dtheta = 1.5 * (b.theta - a.theta) / h - (a.dtheta + b.dtheta) / 4
    return JointState(theta=theta, dtheta=dtheta)


def path_over_period(loop: ClosedLoop, state: LoopState, thetas, dthetas, h, t0=None):
    """(s, u, frame state) at the end of a period: the foot point's and the frame state's rates
    (`ClosedLoop.velocities`, from the measured joint velocities, as the JAX sampled loop)
    integrated by classical RK4, one step per MuJoCo step h, driven by MuJoCo's (theta, theta')
    at its steps (`thetas`, `dthetas`: (steps + 1) x n) and the cubic Hermite midpoint between
    them. The measurement noise held over the period (a noisy plant) is added as the controller
    would see it. `t0`: the time at the period's start (a free foot point's law needs it)."""

    def rates(path, joints, t):
        s, u, frame = path
        st = LoopState(plant=_with_joints(loop.plant, state.plant, joints), s=s, u=u, frame=frame,
                       controller=state.controller)
        return loop.velocities(loop.kinematics(st), st, t)

    add = lambda y, k, c: jax.tree.map(lambda a, b: a + c * b, y, k)  # noqa: E731

    def one_step(i, path):
        a, b = JointState(thetas[i], dthetas[i]), JointState(thetas[i + 1], dthetas[i + 1])
        mid = _hermite_midpoint(a, b, h)
        t = None if t0 is None else t0 + i * h
        half, end = (None, None) if t0 is None else (t + h / 2, t + h)
        k1 = rates(path, a, t)
        k2 = rates(add(path, k1, h / 2), mid, half)
        k3 = rates(add(path, k2, h / 2), mid, half)
        k4 = rates(add(path, k3, h), b, end)
        return jax.tree.map(lambda y, p, q, r, w: y + h * (p + 2 * q + 2 * r + w) / 6, path, k1, k2, k3, k4)

    return jax.lax.fori_loop(0, thetas.shape[0] - 1, one_step, (state.s, state.u, state.frame))


def _sample(loop: ClosedLoop, state: LoopState, t, period, k):
    """Sample k: the plant read (its noise drawn), the torque to hold and the controller's next
    state (`control_sample`)."""
    state = eqx.tree_at(lambda s: s.plant, state, loop.plant.sample(state.plant, k))
    torque, controller = control_sample(loop, t, state, period)
    return state, torque, controller


@eqx.filter_jit
def _start(loop: ClosedLoop, state0: LoopState, u_start, period):
    """Sample 0: the stop conditions' values there, and `_sample`."""
    conds = loop.stop_conditions(u_start)
    t0 = jnp.zeros(())
    g0 = initial_values(loop, conds, state0)
    return g0, *_sample(loop, state0, t0, period, 0)


def _next(loop: ClosedLoop, state: LoopState, controller, thetas, dthetas, g_prev, u_start, period, k):
    """Sample k after a period that started from `state` (sample k - 1 as read) with MuJoCo's
    (theta, theta') at its steps: the foot point and frame state integrated over the period
    (`path_over_period`), the stop conditions evaluated at the state before the new sample is
    read (as `simulate_sampled`), then `_sample`. Returns (flags, their values, sample k as read,
    torque, the controller's next state)."""
    s, u, frame = path_over_period(loop, state, thetas, dthetas, period / (thetas.shape[0] - 1), (k - 1) * period)
    joints = JointState(theta=thetas[-1], dtheta=dthetas[-1])
    state = LoopState(plant=_with_joints(loop.plant, state.plant, joints), s=s, u=u, frame=frame, controller=controller)
    t = k * period
    flags, g_now = _fired(loop, loop.stop_conditions(u_start), t, state, g_prev)
    return jnp.stack(flags), g_now, *_sample(loop, state, t, period, k)


_signals = eqx.filter_jit(lambda loop, t, states: jax.vmap(loop.signals)(t, states))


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


@functools.partial(jax.jit, static_argnums=(0, 1))
def _next_flat(treedef, static: _Static, leaves, *args):
    return _next(eqx.combine(jax.tree.unflatten(treedef, leaves), static.static), *args)


class _Flat:
    """A loop partitioned once into its structure (static) and its arrays (flat), for `_next`:
    the Python loop over the periods calls it ~1e5 times, and eqx.filter_jit would partition the
    loop anew at every call (~0.3 ms, more than the call itself)."""

    def __init__(self, loop: ClosedLoop):
        dynamic, static = eqx.partition(loop, eqx.is_array)
        self.leaves, self.treedef = jax.tree.flatten(dynamic)
        self.static = _Static.of(static)

    def next(self, *args):
        return _next_flat(self.treedef, self.static, self.leaves, *args)


def describe_mujoco(plant: MuJoCoPlant, period: float, steps: int) -> str:
    """The numerical choices of a MuJoCo run in words."""
    import mujoco

    return (f"MuJoCo {mujoco.__version__} mj_step, {plant.integrator}, fixed step h = {period / steps:g} s ({steps} per "
            f"period), torque held over period = {period:g} s (zero-order hold, joint forces); foot point and frame "
            "by RK4 on MuJoCo's states at its steps")


class _Bar:
    """A rich progress bar over the periods (or nothing), updated every 1 % of them."""

    def __init__(self, show: bool | None, total: int):
        if show is None:
            show = sys.stderr.isatty()
        self.every, self.done, self.progress = max(total // 100, 1), 0, None
        if show:
            from rich.progress import Progress

            self.progress = Progress(transient=True)
            self.task = self.progress.add_task("MuJoCo", total=total)
            self.progress.start()

    def update(self, k: int) -> None:
        if self.progress is not None and k - self.done >= self.every:
            self.progress.update(self.task, completed=k)
            self.done = k

    def close(self) -> None:
        if self.progress is not None:
            self.progress.stop()


def simulate_mujoco(
    loop: ClosedLoop,
    state0: LoopState,
    t_end: float,
    output_dt: float,
    *,
    period: float,
    progress: bool | None = False,
) -> Result:
    """Sampled control with MuJoCo as the plant (`loop.plant` a `plants.MuJoCoPlant`, or one in
    `NoisyMeasurement`). At each sample t_k = k period: MuJoCo's (theta, theta') is read into the
    loop's state (the sample's measurement noise drawn), the stop conditions are checked, the
    torque is computed (`control_sample`: (37), or the controller's own law and its next state)
    and held for period / timestep mj_steps (the plant's timestep; without one, period /
    `DEFAULT_SUBSTEPS`). The foot point (s, u) and the frame's own state are
    integrated over the period from MuJoCo's states at its steps (`path_over_period`) - as the
    JAX sampled loop integrates them from the measured theta' (re-projecting p onto the path
    instead would need the rotation-minimizing frame's N1 transported along u separately, and
    would differ from the JAX loop by its integration error). Everything else is
    `simulate_sampled`'s: floor(t_end / period) periods, output rows at multiples of `output_dt`
    and the last sample, a stop condition ends the run at the sample where it fires (the last
    row), `Signals.torque` at a row is the torque held over the next period. A MuJoCo state that
    is not finite (MuJoCo resets on a bad acceleration) ends the run `solver_failed` at the last
    good sample. One case at a time, on the host CPU; `progress`: a rich progress bar (None: when
    stderr is a terminal)."""
    plant = _engine(loop.plant)
    period = float(period)
    rows = checked_rows(loop, t_end, output_dt, period)
    steps = plant.steps(period, DEFAULT_SUBSTEPS)
    n_periods = int(rows[-1])
    state0 = jax.tree.map(lambda x: jnp.asarray(x, dtype=float), state0)
    loop = prepared(loop, state0, jnp.asarray(rows * period))
    u_start = jnp.asarray(state0.u)
    conds = loop.stop_conditions(u_start)
    sim = plant.simulator(period / steps)
    joints0 = _joints_of(loop.plant, state0.plant)
    sim.reset(np.asarray(joints0.theta), np.asarray(joints0.dtheta))

    jperiod = jnp.asarray(period)
    g, state, torque, controller = _start(loop, state0, u_start, jperiod)
    kept, name, values, k, bar, flat = [], "completed", {}, 0, _Bar(progress, n_periods), _Flat(loop)
    wanted = set(rows.tolist())
    try:
        while True:
            if k in wanted:
                kept.append((k, jax.device_get(state), np.asarray(torque)))
            if k == n_periods:
                break
            thetas, dthetas, ok = sim.hold(np.asarray(torque), steps)
            if not ok:
                name = "solver_failed"
                break
            flags, g, read, next_torque, next_controller = flat.next(state, controller, thetas, dthetas, g, u_start,
                                                                     jperiod, k + 1)
            k += 1
            state, torque, controller = read, next_torque, next_controller
            flags = np.asarray(flags)
            if flags.any():
                name, _, vals = conds[int(np.argmax(flags))]
                values = {key: float(np.asarray(v)) for key, v in vals.items()}
                break
            bar.update(k)
    finally:
        bar.close()
    if kept[-1][0] != k:
        kept.append((k, jax.device_get(state), np.asarray(torque)))
    t = np.array([i for i, _, _ in kept]) * period
    states = jax.tree.map(lambda *xs: np.stack(xs), *(s for _, s, _ in kept))
    signals = jax.tree.map(np.asarray, _signals(loop, jnp.asarray(t), jax.tree.map(jnp.asarray, states)))
    # the torque MuJoCo received, bit for bit (the recomputed one may differ in the last digit)
    signals = eqx.tree_at(lambda s: s.torque, signals, np.stack([u for _, _, u in kept]))
    code = code_of(name)
    stats = {"num_steps": k * steps, "num_accepted_steps": k * steps, "num_rejected_steps": 0, "num_periods": k}
    return Result(t=t, states=states, signals=signals, outcome=code, reason=describe(code, {**loop.limit_values(), **values}),
                  t_final=float(t[-1]), t_switch=None, stats=stats, solver=describe_mujoco(plant, period, steps))
