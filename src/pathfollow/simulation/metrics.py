"""Metrics of one run computed inside the compiled solve, so a sweep of many cases keeps only a
row of numbers per case: final and peak errors, time to |e| < tol, peak torques, steps, status."""

from __future__ import annotations

import diffrax
import jax.numpy as jnp

from .closed_loop import ClosedLoop
from .events import STOP_KEYS, Limits
from .solve import _solve_impl

#: status codes in the metrics (`reason_of` turns them into words)
DONE, INVALID, SOLVER_MAX_STEPS, SOLVER_FAILED = 0, -1, 90, 91
STOP_BASE = 10  # STOP_BASE + i for STOP_KEYS[i]
ERRORS = ("e_s", "e_2", "e_3")


def run_metrics(loop: ClosedLoop, y0, t_end, ts, rtol, atol, limits: Limits, barriers, max_steps: int, tol: float,
                keep: tuple[str, ...] = ()):
    """Solve one closed loop (traceable: vmap it over cases) and reduce it to metrics.

    `keep` names observed signals to return too, sampled on `ts` (NaN after a stop)."""
    sol_ts, sol_ys, observed, mask, res, stats = _solve_impl(
        loop, y0, jnp.asarray(0.0), t_end, ts, rtol, atol, limits, barriers, False, max_steps,
        diffrax.NoProgressMeter(),
    )
    t = sol_ts[0]
    valid = jnp.isfinite(t)
    e = jnp.where(valid[:, None], observed["e"], 0.0)
    final = loop.observe(sol_ts[1][0], sol_ys[1][0])
    out = {"t_final": sol_ts[1][0]}
    idx = jnp.arange(t.shape[0])
    n_valid = jnp.sum(valid)
    for j, name in enumerate(ERRORS):
        a = jnp.abs(e[:, j])
        out[f"final_{name}"] = final["e"][j]
        out[f"peak_{name}"] = jnp.maximum(jnp.max(a), jnp.abs(final["e"][j]))
        last_above = jnp.max(jnp.where(valid & (a >= tol), idx, -1))
        out[f"t_tol_{name}"] = jnp.where(
            last_above < 0, t[0], jnp.where(last_above + 1 < n_valid, t[jnp.minimum(last_above + 1, t.shape[0] - 1)], jnp.nan)
        )
    torque = jnp.where(valid[:, None], jnp.abs(observed["torque"]), 0.0)
    for i in range(torque.shape[1]):
        out[f"peak_u{i + 1}"] = jnp.maximum(jnp.max(torque[:, i]), jnp.abs(final["torque"][i]))
    code = res._value
    fired = jnp.argmax(jnp.stack([jnp.asarray(m) for m in mask])) if mask is not None else 0
    out["status_code"] = jnp.where(
        code == diffrax.RESULTS.successful._value, DONE,
        jnp.where(code == diffrax.RESULTS.event_occurred._value, STOP_BASE + fired,
                  jnp.where(code == diffrax.RESULTS.max_steps_reached._value, SOLVER_MAX_STEPS, SOLVER_FAILED)),
    )
    out["num_steps"] = stats["num_steps"]
    out["num_rejected_steps"] = stats["num_rejected_steps"]
    kept = {k: jnp.where(valid[:, None] if observed[k].ndim == 2 else valid, observed[k], jnp.nan) for k in keep}
    return out, kept


def status_of(code: int) -> tuple[str, str | None]:
    """(status, event) of a status code."""
    if code == DONE:
        return "done", None
    if code == INVALID:
        return "invalid", "initial"
    if code in (SOLVER_MAX_STEPS, SOLVER_FAILED):
        return "stopped", "solver"
    return "stopped", STOP_KEYS[code - STOP_BASE]
