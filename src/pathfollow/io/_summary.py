"""summary.json: status, reason, final and peak errors, switch time, solver statistics, versions."""

from __future__ import annotations

import platform

import numpy as np

from .. import __version__
from ..simulation import Result
from ._columns import ERRORS, time_to_tolerance, trajectory_columns


def versions() -> dict:
    """Versions of pathfollow, Python and the numerical stack."""
    import diffrax
    import equinox
    import jax

    return {
        "pathfollow": __version__,
        "python": platform.python_version(),
        "jax": jax.__version__,
        "diffrax": diffrax.__version__,
        "equinox": equinox.__version__,
        "numpy": np.__version__,
    }


def summarize(result: Result, *, scenario_name: str, state0, wall_s: float | None = None) -> dict:
    r, cols = result, trajectory_columns(result)
    n = r.signals.torque.shape[1]
    final = lambda k: float(cols[k][-1])  # noqa: E731
    peak = lambda k: float(np.max(np.abs(cols[k])))  # noqa: E731
    theta0, dtheta0 = (np.asarray(x) for x in (state0.plant.theta, state0.plant.dtheta))
    summary = {
        "scenario": scenario_name,
        "status": r.status,
        "reason": r.reason,
        "event": r.event,
        "t_final": r.t_final,
        "t_switch": r.t_switch,
        "rows": int(len(r.t)),
        "final": {k: final(k) for k in ERRORS},
        "peak": {k: peak(k) for k in ERRORS},
        "time_to_1e-3": {k: time_to_tolerance(r.t, cols[k], 1e-3) for k in ERRORS},
        "peak_torque": {f"u{i}": peak(f"u{i}") for i in range(1, n + 1)},
        "min_q2": float(np.min(cols["q2"])),
        "min_q3": float(np.min(cols["q3"])),
        "initial_state": {
            "theta": [float(v) for v in theta0],
            "dtheta": [float(v) for v in dtheta0],
            "s": float(state0.s),
            "u": float(state0.u),
        },
        "solver": dict(r.stats, solver=r.solver),
        "versions": versions(),
    }
    if wall_s is not None:
        summary["wall_s"] = wall_s
    return summary
