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

from ..plants import JointState, MuJoCoPlant, NoisyMeasurement, WheeledMuJoCoPlant
from ._closed_loop import ClosedLoop
from ._controller import ControllerState, _Static, controller_state, controller_step, measured
from ._outcome import code_of, describe
from ._result import Result
from ._sampled import DEFAULT_SUBSTEPS, checked_rows
from ._solve import prepared
from ._state import LoopState


def _engine(plant) -> MuJoCoPlant | WheeledMuJoCoPlant:
    """The MuJoCo plant inside the loop's plant (itself, or seen through noisy sensors)."""
    inner = plant.plant if isinstance(plant, NoisyMeasurement) else plant
    if not isinstance(inner, (MuJoCoPlant, WheeledMuJoCoPlant)):
        raise ValueError(f"simulate_mujoco needs a MuJoCoPlant (or one in NoisyMeasurement), got {type(inner).__name__}; "
                         "the JAX plants run with simulate or simulate_sampled")
    return inner


def _joints_of(plant, plant_state) -> JointState:
    """The MuJoCo plant's own state inside the loop's plant state."""
    return plant_state.inner if isinstance(plant, NoisyMeasurement) else plant_state


def _with_joints(plant, plant_state, joints):
    """The loop's plant state with MuJoCo's (theta, theta') in it (a noisy plant keeps its noise)."""
    return dataclasses.replace(plant_state, inner=joints) if isinstance(plant, NoisyMeasurement) else joints


def _read(loop: ClosedLoop, plant_state, joints, k):
    """Sample k: MuJoCo's state (`JointState`, or the mobile base's `WheeledState`) in the loop's
    plant state, read as the controller sees it (the sample's noise drawn). Returns (the plant
    state as read, the measurement)."""
    read = loop.plant.sample(_with_joints(loop.plant, plant_state, joints), k)
    return read, loop.plant.measure(read)


def _next(loop: ClosedLoop, plant_state, c: ControllerState, joints, period, k):
    """Sample k after a period with MuJoCo's state `joints` at its end: the plant read and the
    controller's step there (`controller_step`, as `simulate_sampled`). Returns (the plant state
    as read, torque, the controller's next state, the stop flags)."""
    read, (th, dth) = _read(loop, plant_state, joints, k)
    torque, c, signals = controller_step(measured(loop), c, k * period, th, dth)
    return read, torque, c, signals["stop"]


@eqx.filter_jit
def _start(loop: ClosedLoop, state0: LoopState, u_start, period):
    """Sample 0: the controller's state from the start, and its step there."""
    read = loop.plant.sample(state0.plant, 0)
    c = controller_state(loop, jnp.zeros(()), dataclasses.replace(state0, plant=read), u_start)
    torque, c, _ = controller_step(measured(loop), c, jnp.zeros(()), *loop.plant.measure(read))
    return read, torque, c


_signals = eqx.filter_jit(lambda loop, t, states: jax.vmap(loop.signals)(t, states))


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
            f"period), torque held over period = {period:g} s (zero-order hold, joint forces); the controller's "
            "step at each sample")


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
    torque is computed by the controller's step (`controller_step`, the one `simulate_sampled`
    and a robot run: it advances the foot point (s, u) and the frame's state from the measured
    joints at the samples) and held for period / timestep mj_steps (the plant's timestep;
    without one, period / `DEFAULT_SUBSTEPS`). Everything else is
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
    plant_state, torque, c = _start(loop, state0, u_start, jperiod)
    kept, name, values, k, bar, flat = [], "completed", {}, 0, _Bar(progress, n_periods), _Flat(loop)
    wanted = set(rows.tolist())

    def keep(k, plant_state, c, torque):
        row = LoopState(plant=plant_state, s=c.s, u=c.u, frame=c.frame, controller=c.law)
        kept.append((k, jax.device_get(row), np.asarray(torque)))

    try:
        while True:
            if k in wanted:
                keep(k, plant_state, c, torque)
            if k == n_periods:
                break
            thetas, dthetas, ok = sim.hold(np.asarray(torque), steps)
            if not ok:
                name = "solver_failed"
                break
            joints = sim.state() if hasattr(sim, "state") else JointState(theta=thetas[-1], dtheta=dthetas[-1])
            plant_state, torque, c, flags = flat.next(plant_state, c, joints, jperiod, k + 1)
            k += 1
            flags = np.asarray(flags)
            if flags.any():
                name, _, vals = conds[int(np.argmax(flags))]
                values = {key: float(np.asarray(v)) for key, v in vals.items()}
                break
            bar.update(k)
    finally:
        bar.close()
    if kept[-1][0] != k:
        keep(k, plant_state, c, torque)
    t = np.array([i for i, _, _ in kept]) * period
    states = jax.tree.map(lambda *xs: np.stack(xs), *(s for _, s, _ in kept))
    signals = jax.tree.map(np.asarray, _signals(loop, jnp.asarray(t), jax.tree.map(jnp.asarray, states)))
    # the torque MuJoCo received, bit for bit (the recomputed one may differ in the last digit)
    signals = eqx.tree_at(lambda s: s.torque, signals, np.stack([u for _, _, u in kept]))
    code = code_of(name)
    stats = {"num_steps": k * steps, "num_accepted_steps": k * steps, "num_rejected_steps": 0, "num_periods": k}
    return Result(t=t, states=states, signals=signals, outcome=code, reason=describe(code, {**loop.limit_values(), **values}),
                  t_final=float(t[-1]), t_switch=None, stats=stats, solver=describe_mujoco(plant, period, steps))
