"""The ODE solve: diffrax, adaptive, high order, events; `jax.jit` around the whole solve."""

from __future__ import annotations

import dataclasses
import sys

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .closed_loop import ClosedLoop
from .events import STOP_KEYS, Limits, curvature_barriers, stop_conditions, switch_condition
from .result import Result


def _solve_impl(loop, y0, t0, t1, ts, rtol, atol, limits, barriers, with_switch, max_steps, progress):
    conds = stop_conditions(loop, limits, barriers)
    if with_switch:
        conds = conds + switch_condition(loop, limits)
    event = diffrax.Event(conds, root_finder=optx.Newton(rtol=1e-12, atol=1e-12))
    saveat = diffrax.SaveAt(subs=[diffrax.SubSaveAt(ts=jnp.maximum(ts, t0)), diffrax.SubSaveAt(t1=True)])
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(loop),
        diffrax.Dopri8(),
        t0,
        t1,
        None,
        y0,
        saveat=saveat,
        # PI control (diffrax's suggestion for high-order solvers): ~10 % fewer steps than pure I
        # control and a fifth of the rejected steps on the paper's cases, same accuracy
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=0.3, icoeff=0.3),
        event=event,
        max_steps=max_steps,
        adjoint=diffrax.ForwardMode(),
        throw=False,
        progress_meter=progress,
    )
    observed = jax.vmap(loop.observe)(sol.ts[0], sol.ys[0])
    return sol.ts, sol.ys, observed, sol.event_mask, sol.result, sol.stats


_solve = eqx.filter_jit(_solve_impl)
# many closed loops of one structure in one compiled solve: batched over the loop, y0, limits
# and barriers; time grid, tolerances and the rest are shared
_solve_batch = eqx.filter_jit(
    eqx.filter_vmap(_solve_impl, in_axes=(0, 0, None, None, None, None, None, 0, 0, None, None, None))
)


@eqx.filter_jit
def _observe(loop, t, y):
    return loop.observe(t, y)


def _progress(show: bool | None):
    if show is None:
        show = sys.stderr.isatty()
    return diffrax.TqdmProgressMeter(refresh_steps=50) if show else diffrax.NoProgressMeter()


@dataclasses.dataclass
class _Phase:
    """One diffeqsolve: the kept output rows, where it ended and why."""

    t: np.ndarray
    y: np.ndarray
    observed: dict
    t_final: float
    y_final: np.ndarray
    ended_by: str | None  # None (reached t_end), a STOP_KEYS index as "stop:i", "switch" or "solver:<why>"
    stats: dict


def _run_phase(loop, y0, t0, t_end, ts, rtol, atol, limits, barriers, with_switch, max_steps, meter, first):
    raw = _solve(
        loop, jnp.asarray(y0), jnp.asarray(t0), jnp.asarray(float(t_end)), ts, rtol, atol, limits, barriers,
        with_switch, max_steps, meter,
    )
    return _phase(raw, ts, t0, max_steps, first)


def _phase(raw, ts, t0, max_steps, first) -> _Phase:
    """Keep the rows of one solve and say how it ended."""
    sol_ts, sol_ys, observed, mask, res, st = raw
    ts_np = np.asarray(ts)
    # rows of this phase: solved (finite) and, after a switch, strictly later than its start
    keep = np.isfinite(np.asarray(sol_ts[0])) & ((ts_np >= t0) if first else (ts_np > t0))
    ended_by = None
    if res == diffrax.RESULTS.event_occurred:
        fired = [bool(m) for m in mask]
        stop = fired[: len(STOP_KEYS)]
        ended_by = f"stop:{stop.index(True)}" if any(stop) else "switch"
    elif res == diffrax.RESULTS.max_steps_reached:
        ended_by = f"solver:the ODE solver took more than max_steps = {max_steps} steps (a discontinuity or stiffness?)"
    elif res != diffrax.RESULTS.successful:
        ended_by = "solver:the ODE solver failed (non-finite values?) - check the expressions and the limits"
    return _Phase(
        t=np.asarray(sol_ts[0])[keep],
        y=np.asarray(sol_ys[0])[keep],
        observed={k: np.asarray(v)[keep] for k, v in observed.items()},
        t_final=float(sol_ts[1][0]),
        y_final=np.asarray(sol_ys[1][0]),
        ended_by=ended_by,
        stats={k: int(st[k]) for k in ("num_steps", "num_accepted_steps", "num_rejected_steps")},
    )


def output_times(t_end: float, output_dt: float) -> np.ndarray:
    """0, dt, 2 dt, ... and t_end itself."""
    n_out = int(np.floor(t_end / output_dt + 1e-9)) + 1
    ts = np.arange(n_out) * output_dt
    return np.append(ts, t_end) if ts[-1] < t_end - 1e-12 else ts


def with_formulation(loop: ClosedLoop, formulation: str) -> ClosedLoop:
    kinematic = dataclasses.replace(loop.controller.kinematic, formulation=formulation)
    return eqx.tree_at(lambda l: l.controller.kinematic, loop, kinematic)


def simulate(
    loop: ClosedLoop,
    y0,
    t_end: float,
    output_dt: float,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    limits: Limits = Limits(),
    max_steps: int = 100_000,
    progress: bool | None = False,
    near_path: str = "switch",
) -> Result:
    """Integrate the closed loop from y0 at t = 0 to t_end, sampled every output_dt.

    In formulation "paper" the paper's law runs until |q2| < limits.q2_switch, then the
    consistent law takes over (same theta'_ref wherever both exist) and `Result.t_switch`
    records when - or, with near_path = "stop", the run stops there (the paper's form is
    singular at q2 = 0). A stop event ends the run early with status "stopped" and its reason;
    the state at the stop is the last row."""
    if near_path not in ("switch", "stop"):
        raise ValueError(f"near_path must be 'switch' or 'stop', got {near_path!r}")
    ts = jnp.asarray(output_times(t_end, output_dt))
    y0 = jnp.asarray(y0, dtype=float)
    barriers = curvature_barriers(loop, y0, ts, limits)
    common = (t_end, ts, rtol, atol, limits, barriers)
    paper = loop.controller.kinematic.formulation == "paper"
    meter = _progress(progress)
    phases = [_run_phase(loop, y0, 0.0, *common, paper, max_steps, meter, True)]
    t_switch, current = None, loop
    if phases[0].ended_by == "switch" and near_path == "switch":
        t_switch, current = phases[0].t_final, with_formulation(loop, "consistent")
        phases.append(_run_phase(current, phases[0].y_final, t_switch, *common, False, max_steps, meter, False))
    return _result(current, phases, barriers, limits, t_switch)


def _result(loop, phases, barriers, limits, t_switch) -> Result:
    last = phases[-1]
    status, event, reason = "done", None, None
    if last.ended_by == "switch":  # near_path = "stop"
        status, event = "stopped", "paper_singular"
        reason = limits.describe(event)
    elif last.ended_by is not None and last.ended_by.startswith("stop:"):
        i = int(last.ended_by[5:])
        event = STOP_KEYS[i]
        u_zero = float(barriers[i - 3]) if event == "curvature_zero" else None
        status, reason = "stopped", limits.describe(event, u_zero)
    elif last.ended_by is not None:
        status, event, reason = "stopped", "solver", last.ended_by[len("solver:"):]
    t = np.concatenate([ph.t for ph in phases])
    y = np.concatenate([ph.y for ph in phases])
    obs = {k: np.concatenate([ph.observed[k] for ph in phases]) for k in phases[0].observed}
    if status == "stopped" and (len(t) == 0 or t[-1] < last.t_final):
        final = _observe(loop, jnp.asarray(last.t_final), jnp.asarray(last.y_final))
        t = np.append(t, last.t_final)
        y = np.vstack([y, last.y_final])
        obs = {k: np.concatenate([obs[k], np.asarray(final[k])[None]]) for k in obs}
    stats = {k: sum(ph.stats[k] for ph in phases) for k in phases[0].stats}
    return Result(
        columns=_columns(loop, t, y, obs),
        status=status,
        reason=reason,
        event=event,
        t_final=last.t_final,
        t_switch=t_switch,
        stats=stats,
    )


def stack(trees):
    """Stack modules of one structure (same static fields) along a new leading axis."""
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *trees)


def simulate_batch(
    loops: list[ClosedLoop],
    y0s,
    t_end: float,
    output_dt: float,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    limits: list[Limits] | Limits = Limits(),
    max_steps: int = 100_000,
) -> list[Result]:
    """Many closed loops of one structure (they differ in numbers only: gains, s_d coefficients,
    masses, offsets, ...) in one compiled, vmapped solve on a shared time grid.
    Formulation "paper" is not batched (its switch makes runs of different phases)."""
    if any(l.controller.kinematic.formulation != "consistent" for l in loops):
        raise ValueError("simulate_batch runs formulation 'consistent' only; use simulate for 'paper'")
    limits = list(limits) if isinstance(limits, list | tuple) else [limits] * len(loops)
    ts = jnp.asarray(output_times(t_end, output_dt))
    y0s = [jnp.asarray(y, dtype=float) for y in y0s]
    barriers = [curvature_barriers(l, y, ts, lim) for l, y, lim in zip(loops, y0s, limits)]
    raw = _solve_batch(
        stack(loops), jnp.stack(y0s), jnp.asarray(0.0), jnp.asarray(float(t_end)), ts, rtol, atol,
        stack(limits), stack(barriers), False, max_steps, diffrax.NoProgressMeter(),
    )
    results = []
    for i, (loop, lim, bar) in enumerate(zip(loops, limits, barriers)):
        one = jax.tree.map(lambda x: x[i] if getattr(x, "ndim", 0) > 0 else x, raw)
        results.append(_result(loop, [_phase(one, ts, 0.0, max_steps, True)], bar, lim, None))
    return results


def _columns(loop: ClosedLoop, t, y, obs) -> dict[str, np.ndarray]:
    n = loop.n
    cols = {"t": t}
    for i in range(n):
        cols[f"theta{i + 1}"] = y[:, i]
    for i in range(n):
        cols[f"dtheta{i + 1}"] = y[:, n + i]
    cols["s"] = y[:, 2 * n]
    cols["s_d"] = obs["s_d"]
    cols["e_s"], cols["e_2"], cols["e_3"] = obs["e"].T
    cols["x"], cols["y"], cols["z"] = obs["p"].T
    for i in range(n):
        cols[f"u{i + 1}"] = obs["torque"][:, i]
    cols["q2"], cols["q3"] = obs["q"][:, 1], obs["q"][:, 2]
    cols["q1"] = obs["q"][:, 0]
    cols["u_path"] = y[:, 2 * n + 1]
    cols["ds"] = obs["ds"]
    for i in range(n):
        cols[f"dtheta{i + 1}_ref"] = obs["theta_dot_ref"][:, i]
    for k in ("V", "dV_expected", "kappa", "kappa_q", "det_P", "det_Pbar", "singularity_margin"):
        cols[k] = obs[k]
    return cols
