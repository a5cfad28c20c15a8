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


@eqx.filter_jit
def _solve(loop, y0, t0, t1, ts, rtol, atol, limits, barriers, with_switch, max_steps, progress):
    conds = stop_conditions(loop, limits, barriers)
    if with_switch:
        conds = conds + [switch_condition(loop, limits)]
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
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
        event=event,
        max_steps=max_steps,
        adjoint=diffrax.ForwardMode(),
        throw=False,
        progress_meter=progress,
    )
    observed = jax.vmap(loop.observe)(sol.ts[0], sol.ys[0])
    return sol.ts, sol.ys, observed, sol.event_mask, sol.result, sol.stats


@eqx.filter_jit
def _observe(loop, t, y):
    return loop.observe(t, y)


def _progress(show: bool | None):
    if show is None:
        show = sys.stderr.isatty()
    return diffrax.TqdmProgressMeter(refresh_steps=50) if show else diffrax.NoProgressMeter()


def simulate(
    loop: ClosedLoop,
    y0,
    t_end: float,
    output_dt: float,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    limits: Limits = Limits(),
    max_steps: int = 1_000_000,
    progress: bool | None = False,
) -> Result:
    """Integrate the closed loop from y0 at t = 0 to t_end, sampled every output_dt.

    In formulation "paper" the paper's law runs until |q2| < limits.q2_switch, then the
    consistent law takes over (same theta'_ref wherever both exist) and `Result.t_switch`
    records when. A stop event ends the run early with status "stopped" and its reason."""
    n_out = int(np.floor(t_end / output_dt + 1e-9)) + 1
    ts = np.arange(n_out) * output_dt
    if ts[-1] < t_end - 1e-12:
        ts = np.append(ts, t_end)
    ts = jnp.asarray(ts)
    y0 = jnp.asarray(y0, dtype=float)
    meter = _progress(progress)
    paper = loop.controller.kinematic.formulation == "paper"
    phases = []
    t0, t_switch, event, status = 0.0, None, None, "done"
    stats = {"num_steps": 0, "num_accepted_steps": 0, "num_rejected_steps": 0}
    current = loop
    barriers = curvature_barriers(loop, y0, ts, limits)
    while True:
        sol_ts, sol_ys, observed, mask, res, st = _solve(
            current, y0, jnp.asarray(t0), jnp.asarray(float(t_end)), ts, rtol, atol, limits, barriers, paper, max_steps, meter
        )
        for k in stats:
            stats[k] += int(st[k])
        keep = np.isfinite(np.asarray(sol_ts[0])) & (np.asarray(ts) >= t0)
        if phases:
            keep &= np.asarray(ts) > t0  # the switch instant belongs to the first phase's end
        phases.append((np.asarray(sol_ts[0])[keep], np.asarray(sol_ys[0])[keep], {k: np.asarray(v)[keep] for k, v in observed.items()}, float(sol_ts[1][0]), np.asarray(sol_ys[1][0])))
        fired = [bool(m) for m in (mask or [])] if res == diffrax.RESULTS.event_occurred else []
        if res != diffrax.RESULTS.successful and res != diffrax.RESULTS.event_occurred:
            status, event = "stopped", "solver"
            reason = (
                f"the ODE solver took more than max_steps = {max_steps} steps (a discontinuity or stiffness?)"
                if res == diffrax.RESULTS.max_steps_reached
                else f"the ODE solver failed ({res._value if hasattr(res, '_value') else res}); "
                "non-finite values - check the expressions and limits"
            )
            break
        if paper and len(fired) == len(STOP_KEYS) + 1 and fired[-1] and not any(fired[:-1]):
            t0 = phases[-1][3]
            t_switch = t0
            y0 = jnp.asarray(phases[-1][4])
            current = dataclasses.replace(
                loop, controller=eqx.tree_at(lambda c: c.kinematic, loop.controller, dataclasses.replace(loop.controller.kinematic, formulation="consistent"))
            )
            paper = False
            continue
        if any(fired[: len(STOP_KEYS)]):
            i = fired.index(True)
            event = STOP_KEYS[i]
            u_zero = float(barriers[i - 3]) if event == "curvature_zero" else None
            status, reason = "stopped", limits.describe(event, u_zero)
        else:
            reason = None
        break
    t_final = phases[-1][3]
    t = np.concatenate([ph[0] for ph in phases])
    y = np.concatenate([ph[1] for ph in phases])
    obs = {k: np.concatenate([ph[2][k] for ph in phases]) for k in phases[0][2]}
    if status == "stopped" and (len(t) == 0 or t[-1] < t_final):
        # also keep the state at the stop
        last = _observe(current, jnp.asarray(t_final), jnp.asarray(phases[-1][4]))
        t = np.append(t, t_final)
        y = np.vstack([y, phases[-1][4]])
        obs = {k: np.concatenate([obs[k], np.asarray(last[k])[None]]) for k in obs}
    return Result(
        columns=_columns(loop, t, y, obs),
        status=status,
        reason=reason,
        event=event,
        t_final=t_final,
        t_switch=t_switch,
        stats=stats,
    )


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
