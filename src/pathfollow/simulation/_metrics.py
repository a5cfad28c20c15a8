"""Metrics of one run computed inside the compiled solve, so a sweep of many cases keeps only a
row of numbers per case: final and peak errors, time to |e| < tol, peak torques, steps, outcome."""

from __future__ import annotations

import diffrax
import jax
import jax.numpy as jnp

from ._closed_loop import ClosedLoop
from ._outcome import code_of
from ._sampled import _run_impl
from ._solve import _solve_impl, outcome_code

ERRORS = ("e_s", "e_2", "e_3")


def run_metrics(loop: ClosedLoop, state0, t_end, ts, solver, stepsize_controller, root_finder, max_steps: int,
                tol: float, keep: tuple[str, ...] = ()):
    """Solve one closed loop (traceable: vmap it over cases) and reduce it to metrics; the loop's
    frame must be prepared (`simulation.prepared`). `outcome` is a RESULTS code.

    `keep` names signals (fields of `Signals`) to return too, sampled on `ts` (NaN after a stop)."""
    conds = loop.stop_conditions(state0.u)
    sol_ts, sol_ys, observed, fired, res, stats = _solve_impl(
        loop, state0, state0.u, jnp.asarray(0.0), t_end, ts, solver, stepsize_controller, root_finder, max_steps,
        diffrax.NoProgressMeter(),
    )
    t = sol_ts[0]
    final_state = jax.tree.map(lambda x: x[0], sol_ys[1])
    final = loop.signals(sol_ts[1][0], final_state)
    counts = {"outcome": outcome_code([c[0] for c in conds], fired, res), "num_steps": stats["num_steps"],
              "num_rejected_steps": stats["num_rejected_steps"]}
    return _reduce(t, jnp.isfinite(t), observed, sol_ts[1][0], final, counts, tol, keep)


def run_metrics_sampled(loop: ClosedLoop, state0, period, rows, substeps: int, tol: float,
                        keep: tuple[str, ...] = ()):
    """`run_metrics` for sampled control (`simulate_sampled`'s scan, traceable: vmap it over
    cases); `rows` are the output rows' sample indices (`sample_rows`). After a stop the rows are
    NaN (as a continuous run's past its stop), the stop sample is the final one."""
    conds = loop.stop_conditions(state0.u)
    _, signals, stopped, which, k_stop, _, stop_signals = _run_impl(loop, state0, state0.u, period, rows, substeps)
    t = rows * period
    valid = ~stopped | (rows < k_stop)
    codes = jnp.asarray([code_of(name) for name, _, _ in conds] or [code_of("completed")])
    n_done = jnp.where(stopped, k_stop, rows[-1])
    counts = {"outcome": jnp.where(stopped, codes[which], code_of("completed")), "num_steps": n_done * substeps,
              "num_rejected_steps": jnp.zeros_like(n_done)}
    return _reduce(jnp.where(valid, t, jnp.nan), valid, signals, k_stop * period, stop_signals, counts, tol, keep)


def _reduce(t, valid, observed, t_final, final, counts: dict, tol: float, keep: tuple[str, ...]):
    """The metrics of rows `observed` (Signals at times t, `valid` before the stop) and the final
    state's signals `final`."""
    e = jnp.where(valid[:, None], observed.e, 0.0)
    out = {"t_final": t_final}
    idx = jnp.arange(t.shape[0])
    n_valid = jnp.sum(valid)
    for j, name in enumerate(ERRORS):
        a = jnp.abs(e[:, j])
        out[f"final_{name}"] = final.e[j]
        out[f"peak_{name}"] = jnp.maximum(jnp.max(a), jnp.abs(final.e[j]))
        last_above = jnp.max(jnp.where(valid & (a >= tol), idx, -1))
        out[f"t_tol_{name}"] = jnp.where(
            last_above < 0, t[0], jnp.where(last_above + 1 < n_valid, t[jnp.minimum(last_above + 1, t.shape[0] - 1)], jnp.nan)
        )
    torque = jnp.where(valid[:, None], jnp.abs(observed.torque), 0.0)
    for i in range(torque.shape[1]):
        out[f"peak_u{i + 1}"] = jnp.maximum(jnp.max(torque[:, i]), jnp.abs(final.torque[i]))
    out.update(counts)
    kept = {}
    for k in keep:
        v = getattr(observed, k) if hasattr(observed, k) else getattr(observed.kinematics, k)
        kept[k] = jnp.where(valid[:, None] if v.ndim == 2 else valid, v, jnp.nan)
    return out, kept
