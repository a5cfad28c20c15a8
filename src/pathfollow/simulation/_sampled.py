"""Sampled control on the plant: the controller is evaluated every `period` seconds at the sample
time t_k from the plant as read there, and its torque is held (zero-order hold) while the plant
is integrated to t_{k+1} (a fixed-step classical RK4 of `substeps` steps, h = period / substeps:
`AbstractPlant.step`). The controller is `controller_step`, the step a robot runs
(`simulation.Controller`, docs/controller.md): it advances its own state - the foot point (s, u),
the frame's transported state, the law's estimate - from the measured joints at the samples, and
evaluates the stop conditions there, so a run stops at a sample. The whole run is one
`jax.lax.scan` (over the output rows, each a `fori_loop` over its periods) inside
`eqx.filter_jit`, no Python loop over time."""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._closed_loop import ClosedLoop
from ._controller import check_sampleable, controller_state, controller_step, measured
from ._outcome import code_of, describe
from ._result import Result
from ._solve import padded_length, prepared
from ._state import LoopState

#: RK4 steps per period unless told otherwise
DEFAULT_SUBSTEPS = 10


def _run_impl(loop: ClosedLoop, state0: LoopState, u_start, period, rows, substeps: int):
    """One scan over the output rows (sample indices `rows`, traced: runs that differ in the
    period or in output_dt / period share one compilation when they have as many rows); inside
    each row a `fori_loop` over its periods: the plant integrated k-1 -> k with the torque of
    sample k-1 held (`AbstractPlant.step`), read at sample k (its noise drawn), and the
    controller's `controller_step` there - the same step a robot runs (`Controller`), which
    advances the foot point from the measurements and reports the stop conditions. After a stop
    the state is frozen."""
    m = measured(loop)
    read0 = loop.plant.sample(state0.plant, 0)
    c0 = controller_state(loop, jnp.zeros(()), dataclasses.replace(state0, plant=read0), u_start)
    torque0, c0, signals0 = controller_step(m, c0, jnp.zeros(()), *loop.plant.measure(read0))
    no_stop = jnp.zeros_like(signals0["stop"])

    def one_period(k, carry):
        plant, c, torque, stopped, which, k_stop = carry

        def advance(args):
            plant, c, torque = args
            read = loop.plant.sample(loop.plant.step((k - 1) * period, plant, torque, period, substeps), k)
            torque, c, signals = controller_step(m, c, k * period, *loop.plant.measure(read))
            return read, c, torque, signals["stop"]

        plant, c, torque, flags = jax.lax.cond(stopped, lambda a: (*a, no_stop), advance, (plant, c, torque))
        if flags.shape[0]:
            fires = ~stopped & jnp.any(flags)
            which = jnp.where(fires, jnp.argmax(flags), which)
            k_stop = jnp.where(fires, k, k_stop)
            stopped = stopped | fires
        return plant, c, torque, stopped, which, k_stop

    def row_state(carry) -> LoopState:
        plant, c = carry[0], carry[1]
        return LoopState(plant=plant, s=c.s, u=c.u, frame=c.frame, controller=c.law)

    def one_row(carry, bounds):
        lo, hi = bounds
        carry = jax.lax.fori_loop(lo + 1, hi + 1, one_period, carry)
        return carry, (row_state(carry), carry[2])

    carry0 = (read0, c0, torque0, jnp.asarray(False), jnp.asarray(0), rows[-1])
    last, (states, torques) = jax.lax.scan(one_row, carry0, (jnp.concatenate([rows[:1], rows[:-1]]), rows))
    _, _, stop_torque, stopped, which, k_stop = last
    stop_state = row_state(last)
    # the torque each row's sample computed (held over the next period), bit for bit
    signals = eqx.tree_at(lambda s: s.torque, jax.vmap(loop.signals)(rows * period, states), torques)
    stop_signals = eqx.tree_at(lambda s: s.torque, loop.signals(k_stop * period, stop_state), stop_torque)
    return states, signals, stopped, which, k_stop, stop_state, stop_signals


_run = eqx.filter_jit(_run_impl)


def _check(cond: bool, message: str):
    if not cond:
        raise ValueError(message)


def checked_rows(loop: ClosedLoop, t_end: float, output_dt: float, period: float) -> np.ndarray:
    """`sample_rows` after checking a sampled run's arguments (ValueError with one line): the
    period > 0 and not past t_end, output_dt a multiple of it, no mode switch."""
    period, t_end, output_dt = float(period), float(t_end), float(output_dt)
    _check(np.isfinite(period) and period > 0, f"period must be > 0 s, got {period:g}")
    _check(period <= t_end, f"period ({period:g} s) must not exceed t_end ({t_end:g} s)")
    ratio = output_dt / period
    m = round(ratio)
    _check(m >= 1 and abs(ratio - m) <= 1e-9 * max(ratio, 1.0),
           f"output_dt ({output_dt:g} s) must be a multiple of the control period ({period:g} s)")
    check_sampleable(loop)
    return sample_rows(t_end, output_dt, period)


def sample_rows(t_end: float, output_dt: float, period: float) -> np.ndarray:
    """The sample indices of the output rows: every output_dt / period samples (a whole number),
    and the last sample not after t_end."""
    n_periods = int(np.floor(t_end / period + 1e-9))
    rows = np.arange(0, n_periods + 1, max(round(output_dt / period), 1))
    return rows if rows[-1] == n_periods else np.append(rows, n_periods)


def describe_sampled(period: float, substeps: int) -> str:
    """The numerical choices of a sampled run in words."""
    return (f"RK4, fixed step h = {period / substeps:g} s ({substeps} per period), torque held over "
            f"period = {period:g} s (zero-order hold)")


def simulate_sampled(
    loop: ClosedLoop,
    state0: LoopState,
    t_end: float,
    output_dt: float,
    *,
    period: float,
    substeps: int = DEFAULT_SUBSTEPS,
    exported=None,
) -> Result:
    """Sampled control: the torque is computed at t_k = k period by the robot's step
    (`controller_step`, from the plant as measured there) and held over [t_k, t_k+1) while the
    plant is integrated by `substeps` RK4 steps of h = period / substeps (`AbstractPlant.step`);
    the step advances the foot point (s, u) and the frame's state from the samples. The run
    covers floor(t_end / period) periods (it ends at the last sample not after t_end). The stop
    conditions are evaluated at each sample; one that fires ends the run there (the state is
    frozen from then on and the stop sample is the last row). Output: the samples at multiples of
    `output_dt` (a multiple of `period`) and the last sample, with `Signals` whose `torque` is the
    one computed at that sample, i.e. the one held over the next period. The paper's mode switch
    (near_path = "switch") is not supported here. `exported`: an `ExportedSolveCache` to take the
    compiled run from (and add it to), for a new process that should not trace it again."""
    _check(int(substeps) == substeps and substeps >= 1, f"substeps must be an integer >= 1, got {substeps}")
    substeps = int(substeps)
    period = float(period)
    rows = checked_rows(loop, t_end, output_dt, period)
    n_periods = int(rows[-1])
    state0 = jax.tree.map(lambda x: jnp.asarray(x, dtype=float), state0)
    loop = prepared(loop, state0, jnp.asarray(rows * period))
    u_start = jnp.asarray(state0.u)
    conds = loop.stop_conditions(u_start)
    # the rows padded with the last sample (no periods in between): runs of other lengths share one compilation
    args = (loop, state0, u_start, jnp.asarray(period),
            jnp.asarray(np.pad(rows, (0, padded_length(len(rows)) - len(rows)), mode="edge")), substeps)
    raw = _run(*args) if exported is None else exported.call(_run_impl, _run, *args)
    out_states, signals, stopped, which, k_stop, stop_state, stop_signals = jax.tree.map(np.asarray, raw)
    out_states, signals = (jax.tree.map(lambda x: x[: len(rows)], tree) for tree in (out_states, signals))
    k_stop = int(k_stop)
    values = {}
    if bool(stopped):
        name, _, vals = conds[int(which)]
        values = {k: float(np.asarray(v)) for k, v in vals.items()}
        keep = rows < k_stop
        t = np.append(rows[keep] * period, k_stop * period)
        states = jax.tree.map(lambda a, b: np.concatenate([a[keep], b[None]]), out_states, stop_state)
        signals = jax.tree.map(lambda a, b: np.concatenate([a[keep], b[None]]), signals, stop_signals)
    else:
        name, t, states = "completed", rows * period, out_states
    code = code_of(name)
    reason = describe(code, {**loop.limit_values(), **values})
    n_done = k_stop if bool(stopped) else n_periods
    stats = {"num_steps": n_done * substeps, "num_accepted_steps": n_done * substeps, "num_rejected_steps": 0,
             "num_periods": n_done}
    return Result(t=t, states=states, signals=signals, outcome=code, reason=reason, t_final=float(t[-1]),
                  t_switch=None, stats=stats, solver=describe_sampled(period, substeps))
