"""The driver: a closed loop integrated by diffrax, `jax.jit` around the whole solve. Every
numerical choice is an argument (solver, step-size controller, root finder for events,
max_steps), with today's values as defaults; the conditions that end a run or switch the
controller's mode come from the loop itself."""

from __future__ import annotations

import dataclasses
import sys

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jax.flatten_util import ravel_pytree

from .._jax import device_array
from .._programs import cached_program
from ..geometry import frame_range
from ._closed_loop import ClosedLoop
from ._outcome import code_of, describe
from ._result import Result
from ._state import LoopState


def default_solver() -> diffrax.AbstractSolver:
    """Dopri8: eighth order, so that rtol = atol = 1e-10 takes ~500 steps on the paper's cases."""
    return diffrax.Dopri8()


def default_stepsize_controller(rtol: float = 1e-10, atol: float = 1e-10) -> diffrax.AbstractStepSizeController:
    """PI control (diffrax's suggestion for high-order solvers): ~10 % fewer steps than pure I
    control and a fifth of the rejected steps on the paper's cases, same accuracy."""
    return diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=0.3, icoeff=0.3)


def default_root_finder():
    """Newton to 1e-12 locates the event (the stop) on the solver's dense output."""
    return optx.Newton(rtol=1e-12, atol=1e-12)


def _numerics(solver, stepsize_controller, root_finder):
    """The numerical choices, with the defaults where None."""
    return (default_solver() if solver is None else solver,
            default_stepsize_controller() if stepsize_controller is None else stepsize_controller,
            default_root_finder() if root_finder is None else root_finder)


def with_step_points(stepsize_controller, loops) -> diffrax.AbstractStepSizeController:
    """The controller, told to step exactly onto the times where a reference's s_d'' jumps (a
    `Profile`'s switching times, a `TimeOptimal`'s grid times), so that no step straddles a jump of the torque."""
    times = sorted({t for l in loops for t in step_points(l)})
    if not times:
        return stepsize_controller
    return diffrax.ClipStepSizeController(stepsize_controller, jump_ts=jnp.asarray(times, dtype=float))


def step_points(loop: ClosedLoop) -> list[float]:
    """Times where the loop's vector field is discontinuous (host floats)."""
    s_d = loop.controller.kinematic.reference.s_d
    return s_d.switching_times()


def describe_solver(solver, stepsize_controller) -> str:
    """The numerical choices in words, for summary.json and the report."""
    text = f"{type(solver).__name__} (diffrax)"
    c = stepsize_controller
    clipped = isinstance(c, diffrax.ClipStepSizeController)
    if clipped:
        c = c.controller
    if isinstance(c, diffrax.PIDController):
        p, i, d = (float(np.asarray(x)) for x in (c.pcoeff, c.icoeff, c.dcoeff))
        kind = "I" if p == 0 and d == 0 else ("PI" if d == 0 else "PID")
        gains = ", ".join(f"{k} = {v:g}" for k, v in (("pcoeff", p), ("icoeff", i), ("dcoeff", d)) if v != 0)
        text += (f", {kind} step-size control ({gains}), rtol = {float(np.asarray(c.rtol)):g}, "
                 f"atol = {float(np.asarray(c.atol)):g}")
    else:
        text += f", {type(c).__name__}"
    if clipped:
        text += ", stepping onto the reference's switching times"
    return text


def _grouped_event(loop: ClosedLoop, conds, unravel, t0, y0, root_finder) -> tuple[diffrax.Event, list[bool]]:
    """The stop conditions as (at most) two diffrax conditions: the minimum of the real-valued
    ones (it changes sign where the first of them does, and is root-found there) and any of the
    boolean ones; both on one evaluation of the loop's kinematics (`ClosedLoop.condition_values`),
    not one per condition. Also which of `conds` are boolean."""
    values = lambda t, y: loop.condition_values(conds, t, unravel(y))  # noqa: E731
    shapes = jax.eval_shape(values, t0, y0)
    boolean = [jnp.issubdtype(v.dtype, jnp.bool_) for v in shapes]
    real = [i for i, b in enumerate(boolean) if not b]
    fns = []
    if real:
        fns.append(lambda t, y, args, **kw: jnp.min(jnp.stack([jnp.asarray(values(t, y)[i], float) for i in real])))
    if len(real) < len(conds):
        fns.append(lambda t, y, args, **kw: jnp.any(jnp.stack([v for v, b in zip(values(t, y), boolean) if b])))
    return diffrax.Event(fns, root_finder=root_finder), boolean


def _fired_index(loop: ClosedLoop, conds, boolean, mask, t, state):
    """The index in `conds` of the condition that ended a solve whose grouped event (`_grouped_event`)
    fired with `mask`, from the conditions' values at its final (t, state): the first boolean one
    that holds, else the real one that is the grouped minimum there (-1 when none fired; traceable)."""
    if not conds:
        return jnp.asarray(-1)
    vals = loop.condition_values(conds, t, state)
    mask = list(mask)
    real_fired = mask.pop(0) if not all(boolean) else jnp.asarray(False)
    bool_fired = mask.pop(0) if any(boolean) else jnp.asarray(False)
    lowest = jnp.argmin(jnp.stack([jnp.inf if b else jnp.asarray(v, float) for v, b in zip(vals, boolean)]))
    holds = jnp.stack([jnp.asarray(v) if b else jnp.asarray(False) for v, b in zip(vals, boolean)])
    return jnp.where(bool_fired & jnp.any(holds), jnp.argmax(holds), jnp.where(real_fired, lowest, -1))


def _solve_impl(loop: ClosedLoop, state0, u_start, t0, t1, ts, solver, stepsize_controller, root_finder,
                max_steps, progress):
    # diffrax integrates the flat vector of the state's leaves (its error norm is then one sum
    # over one array); the loop sees the typed LoopState
    y0, unravel = ravel_pytree(state0)
    conds = loop.stop_conditions(u_start)
    event, boolean = _grouped_event(loop, conds, unravel, t0, y0, root_finder)
    saveat = diffrax.SaveAt(subs=[diffrax.SubSaveAt(ts=jnp.maximum(ts, t0)), diffrax.SubSaveAt(t1=True)])
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lambda t, y, args: ravel_pytree(loop(t, unravel(y)))[0]),
        solver,
        t0,
        t1,
        None,
        y0,
        saveat=saveat,
        stepsize_controller=stepsize_controller,
        event=event,
        max_steps=max_steps,
        adjoint=diffrax.ForwardMode(),
        throw=False,
        progress_meter=progress,
    )
    ys = [jax.vmap(unravel)(y) for y in sol.ys]
    observed = jax.vmap(loop.signals)(sol.ts[0], ys[0])
    fired = _fired_index(loop, conds, boolean, sol.event_mask, sol.ts[1][0], jax.tree.map(lambda x: x[0], ys[1]))
    return sol.ts, ys, observed, fired, sol.result, sol.stats


_solve = eqx.filter_jit(_solve_impl)
# many closed loops of one structure in one compiled solve: batched over the loop, its start and
# u_start; time grid and numerical choices are shared
_solve_batch = eqx.filter_jit(
    eqx.filter_vmap(_solve_impl, in_axes=(0, 0, 0, None, None, None, None, None, None, None, None))
)


@eqx.filter_jit
def _signals(loop, t, state):
    return loop.signals(t, state)


def outcome_code(names, fired, result):
    """The RESULTS code of a solve (traceable): the condition that fired (its index in `names`,
    the condition names of `ClosedLoop.stop_conditions`, no "switch"), or the solver's verdict."""
    codes = jnp.asarray([code_of(n) for n in names] or [code_of("completed")])
    fired = jnp.maximum(fired, 0)
    r = result._value
    return jnp.where(
        r == diffrax.RESULTS.successful._value, code_of("completed"),
        jnp.where(r == diffrax.RESULTS.event_occurred._value, codes[fired],
                  jnp.where(r == diffrax.RESULTS.max_steps_reached._value, code_of("max_steps"),
                            code_of("solver_failed"))),
    )


def _progress(show: bool | None):
    if show is None:
        show = sys.stderr.isatty()
    return diffrax.TqdmProgressMeter(refresh_steps=50) if show else diffrax.NoProgressMeter()


def _tree_np(tree):
    return jax.tree.map(np.asarray, tree)


def _rows(tree, keep):
    return jax.tree.map(lambda x: x[keep], tree)


@dataclasses.dataclass
class _Phase:
    """One diffeqsolve: the kept output rows, where it ended and why."""

    t: np.ndarray
    states: LoopState
    signals: object
    t_final: float
    state_final: LoopState
    ended_by: str  # a condition's name ("switch" for a mode switch), "completed", "max_steps" or "solver_failed"
    values: dict  # what the outcome's message quotes
    stats: dict


def _phase(raw, conds, ts, t0, first) -> _Phase:
    """Keep the rows of one solve and say how it ended."""
    sol_ts, sol_ys, observed, fired, res, st = raw
    ts_np = np.asarray(ts)
    # rows of this phase: solved (finite) and, after a switch, strictly later than its start; the
    # padding of the output grid (`padded_times`) past the real rows is dropped
    keep = np.zeros(np.shape(sol_ts[0]), dtype=bool)
    keep[: len(ts_np)] = np.isfinite(np.asarray(sol_ts[0])[: len(ts_np)]) & ((ts_np >= t0) if first else (ts_np > t0))
    values = {}
    if res == diffrax.RESULTS.event_occurred:
        i = int(fired)
        ended_by, values = conds[i][0], {k: float(np.asarray(v)) for k, v in conds[i][2].items()}
    elif res == diffrax.RESULTS.successful:
        ended_by = "completed"
    elif res == diffrax.RESULTS.max_steps_reached:
        ended_by = "max_steps"
    else:
        ended_by = "solver_failed"
    return _Phase(
        t=np.asarray(sol_ts[0])[keep],
        states=_rows(_tree_np(sol_ys[0]), keep),
        signals=_rows(_tree_np(observed), keep),
        t_final=float(sol_ts[1][0]),
        state_final=jax.tree.map(lambda x: jnp.asarray(x[0]), sol_ys[1]),
        ended_by=ended_by,
        values=values,
        stats={k: int(st[k]) for k in ("num_steps", "num_accepted_steps", "num_rejected_steps")},
    )


def output_times(t_end: float, output_dt: float) -> np.ndarray:
    """0, dt, 2 dt, ... and t_end itself."""
    n_out = int(np.floor(t_end / output_dt + 1e-9)) + 1
    ts = np.arange(n_out) * output_dt
    return np.append(ts, t_end) if ts[-1] < t_end - 1e-12 else ts


def padded_times(ts) -> jnp.ndarray:
    """The output grid padded with its last time to `padded_length`: runs whose grids differ in
    length (another t_end or output_dt) then share one compiled solve; `_phase` drops the padding."""
    ts = np.asarray(ts, dtype=float)
    return device_array(np.concatenate([ts, np.full(padded_length(len(ts)) - len(ts), ts[-1])]))


def padded_length(n: int) -> int:
    """The padded length of an output grid of n rows: 2^k >= max(n, 128) up to 1024, then the next
    multiple of 1024 (the paper's 3001 rows: 3072, not 4096; each padded row is observed)."""
    n = max(n, 1)
    return max(128, 1 << int(np.ceil(np.log2(n)))) if n <= 1024 else 1024 * int(np.ceil(n / 1024))


def prepared(loop: ClosedLoop, state0: LoopState, ts, margin: float = 1.0) -> ClosedLoop:
    """The loop with its frame prepared for the u-range the foot point can reach (s_d over the
    horizon and the start's s, widened by the start's distance from the path and `margin` metres)
    and its reference told where an open path ends (`with_path_end`)."""
    frame = loop.frame
    s_min, s_max, offset = (float(x) for x in _reach(loop, state0, jnp.asarray(ts)))
    s0, u0 = float(state0.s), float(state0.u)
    lo, hi = frame_range(frame, u0, min(s_min, s0) - margin - offset - s0, max(s_max, s0) + margin + offset - s0)
    loop = eqx.tree_at(lambda l: l.controller.kinematic.frame, loop, frame.prepare(lo, hi))
    return with_path_end(loop)


@cached_program
def _reach(loop: ClosedLoop, state0: LoopState, ts):
    """(min s_d, max s_d over ts, the start's distance from its foot point on the curve), in one
    compiled call (eager, these small operations cost more than the paper case's solve)."""
    s_d = jax.vmap(lambda t: loop.controller.kinematic.reference.xi_d(t)[0])(ts)
    theta, _ = loop.plant.measure(state0.plant)
    offset = jnp.linalg.norm(loop.controller.model.fk(theta) - loop.frame.curve.position(state0.u))
    return jnp.min(s_d), jnp.max(s_d), offset


def with_path_end(loop: ClosedLoop) -> ClosedLoop:
    """The loop whose reference knows where an open, bounded path ends (s_end = L, s measured from
    the path's start), unless it already does."""
    reference, curve = loop.controller.kinematic.reference, loop.frame.curve
    length = curve.length()
    if reference.s_end is not None or length is None or curve.closed:
        return loop
    return eqx.tree_at(lambda l: l.controller.kinematic.reference.s_end, loop, jnp.asarray(float(length)),
                       is_leaf=lambda x: x is None)


def simulate(
    loop: ClosedLoop,
    state0: LoopState,
    t_end: float,
    output_dt: float,
    *,
    method=None,
    progress: bool | None = False,
    exported=None,
    **choices,
) -> Result:
    """Simulate the closed loop from `state0` at t = 0 to t_end, output every output_dt, by
    `method` (`simulation.Continuous`, `Sampled`, `MuJoCo`: the one entry point of every way to
    run a loop). Without one, `Continuous(**choices)`: the continuous loop with these numerical
    choices (solver, stepsize_controller, root_finder, max_steps; `simulate_continuous`)."""
    if method is None:
        from ._methods import Continuous

        method = Continuous(**choices)
    elif choices:
        raise TypeError("simulate: give the numerical choices in the method (Continuous(solver=...)), not beside it")
    return method.run(loop, state0, t_end, output_dt, progress=progress, exported=exported)


def simulate_continuous(
    loop: ClosedLoop,
    state0: LoopState,
    t_end: float,
    output_dt: float,
    *,
    solver: diffrax.AbstractSolver | None = None,
    stepsize_controller: diffrax.AbstractStepSizeController | None = None,
    root_finder=None,
    max_steps: int = 100_000,
    progress: bool | None = False,
    exported=None,
) -> Result:
    """Integrate the closed loop from `state0` at t = 0 to t_end, sampled every output_dt.

    A stop condition ends the run early (the state at the stop is the last row); a mode switch of
    the controller (the paper's form handing over near the path) continues the run with the
    switched loop, and `Result.t_switch` records when. Defaults: `default_solver()`,
    `default_stepsize_controller()`, `default_root_finder()`. `exported`: an
    `ExportedSolveCache` to take the compiled solve from (and add it to), for a new process that
    should not trace it again."""
    current, state0, ts, numerics = _setup(loop, state0, t_end, output_dt, solver, stepsize_controller, root_finder)
    u_start = device_array(state0.u)
    meter = _progress(progress)
    phases, t_switch, t0, state = [], None, 0.0, state0
    while True:
        conds = current.stop_conditions(u_start)
        raw = (_solve if exported is None else exported.solve)(
            *_arguments(current, state, u_start, t0, t_end, ts, numerics, max_steps, meter))
        phases.append(_phase(raw, conds, ts, t0, not phases))
        if phases[-1].ended_by != "switch":
            break
        t0, state = phases[-1].t_final, phases[-1].state_final
        t_switch = t0 if t_switch is None else t_switch
        current = current.switched()
    return _result(current, phases, t_switch, describe_solver(*numerics[:2]), max_steps)


def _setup(loop, state0, t_end, output_dt, solver, stepsize_controller, root_finder):
    """What `simulate` solves: (the loop prepared for the start, the start as float arrays, the
    output times, the numerical choices with the defaults filled in and the reference's step
    points added)."""
    solver, stepsize_controller, root_finder = _numerics(solver, stepsize_controller, root_finder)
    stepsize_controller = with_step_points(stepsize_controller, [loop])
    ts = device_array(output_times(t_end, output_dt))
    state0 = jax.tree.map(lambda x: device_array(x, float), state0)
    return prepared(loop, state0, ts), state0, ts, (solver, stepsize_controller, root_finder)


def _arguments(loop, state, u_start, t0, t_end, ts, numerics, max_steps, meter) -> tuple:
    """The arguments of the compiled solve `_solve` for one phase of a run from (t0, state)."""
    return (loop, state, u_start, device_array(t0), device_array(float(t_end)), padded_times(ts), *numerics, max_steps,
            meter)


def first_solve_arguments(loop: ClosedLoop, state0: LoopState, t_end: float, output_dt: float, *, solver=None,
                          stepsize_controller=None, root_finder=None, max_steps: int = 100_000) -> tuple:
    """The arguments `simulate` hands its first compiled solve (`_solve`), without a progress
    meter: for timing the solve alone (bench/run.py) or naming it (`ExportedSolveCache`'s tests)."""
    current, state0, ts, numerics = _setup(loop, state0, t_end, output_dt, solver, stepsize_controller, root_finder)
    return _arguments(current, state0, device_array(state0.u), 0.0, t_end, ts, numerics, max_steps,
                      diffrax.NoProgressMeter())


def _result(loop, phases, t_switch, solver_text, max_steps) -> Result:
    last = phases[-1]
    code = code_of(last.ended_by)
    reason = describe(code, {**loop.limit_values(), "max_steps": max_steps, **last.values})
    cat = lambda *xs: np.concatenate(xs)  # noqa: E731
    t = np.concatenate([ph.t for ph in phases])
    states = jax.tree.map(cat, *[ph.states for ph in phases])
    signals = jax.tree.map(cat, *[ph.signals for ph in phases])
    if len(t) == 0 or t[-1] < last.t_final:  # stopped, or arrived before t_end
        final = _tree_np(_signals(loop, jnp.asarray(last.t_final), last.state_final))
        t = np.append(t, last.t_final)
        states = jax.tree.map(lambda a, b: np.concatenate([a, np.asarray(b)[None]]), states, last.state_final)
        signals = jax.tree.map(lambda a, b: np.concatenate([a, b[None]]), signals, final)
    stats = {k: sum(ph.stats[k] for ph in phases) for k in phases[0].stats}
    return Result(t=t, states=states, signals=signals, outcome=code, reason=reason, t_final=last.t_final,
                  t_switch=t_switch, stats=stats, solver=solver_text)


def stack(trees):
    """Stack modules of one structure along a new leading axis. One-dimensional leaves of
    different lengths (a frame's located points, NaN-padded by convention) are padded with NaN."""

    def one(*xs):
        xs = [jnp.asarray(x) for x in xs]
        if xs[0].ndim == 1 and len({x.shape for x in xs}) > 1:
            m = max(x.shape[0] for x in xs)
            xs = [jnp.concatenate([x, jnp.full(m - x.shape[0], jnp.nan)]) for x in xs]
        return jnp.stack(xs)

    return jax.tree.map(one, *trees)


def simulate_batch(
    loops: list[ClosedLoop],
    states0: list[LoopState],
    t_end: float,
    output_dt: float,
    *,
    solver: diffrax.AbstractSolver | None = None,
    stepsize_controller: diffrax.AbstractStepSizeController | None = None,
    root_finder=None,
    max_steps: int = 100_000,
) -> list[Result]:
    """Many closed loops of one structure (they differ in numbers only: gains, s_d coefficients,
    masses, offsets, ...) in one compiled, vmapped solve on a shared time grid and numerical
    choices. Loops whose controller switches modes (the paper's form) are not batched."""
    solver, stepsize_controller, root_finder = _numerics(solver, stepsize_controller, root_finder)
    if any(name == "switch" for l in loops for name, _ in l.controller.kinematic.mode_conditions()):
        raise ValueError("simulate_batch runs loops without mode switches (formulation 'consistent', or the "
                         "paper's with near_path = 'stop'); use simulate for the paper's hand-over")
    stepsize_controller = with_step_points(stepsize_controller, loops)
    ts = device_array(output_times(t_end, output_dt))
    states0 = [jax.tree.map(lambda x: device_array(x, float), s) for s in states0]
    loops = [prepared(l, s, ts) for l, s in zip(loops, states0)]
    u_starts = jnp.stack([jnp.asarray(s.u) for s in states0])
    raw = _solve_batch(stack(loops), stack(states0), u_starts, device_array(0.0), device_array(float(t_end)),
                       padded_times(ts), solver, stepsize_controller, root_finder, max_steps, diffrax.NoProgressMeter())
    text = describe_solver(solver, stepsize_controller)
    results = []
    for i, loop in enumerate(loops):
        one = jax.tree.map(lambda x: x[i] if getattr(x, "ndim", 0) > 0 else x, raw)
        conds = loop.stop_conditions(u_starts[i])
        results.append(_result(loop, [_phase(one, conds, ts, 0.0, True)], None, text, max_steps))
    return results


