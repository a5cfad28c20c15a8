"""summary.json: status, reason, final and peak errors, switch time, solver statistics, versions."""

from __future__ import annotations

import platform

import numpy as np

from .. import __version__
from ..simulation import Result

ERRORS = ("e_s", "e_2", "e_3")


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


def time_to_tolerance(t, e, tol: float) -> float | None:
    """The first time after which |e| stays below tol (None if it never does)."""
    above = np.nonzero(np.abs(e) >= tol)[0]
    if len(above) == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return None
    return float(t[above[-1] + 1])


def summarize(result: Result, *, scenario_name: str, y0, wall_s: float | None = None) -> dict:
    r = result
    n = sum(1 for k in r.columns if k.startswith("theta") and k[5:].isdigit())
    summary = {
        "scenario": scenario_name,
        "status": r.status,
        "reason": r.reason,
        "event": r.event,
        "t_final": r.t_final,
        "t_switch": r.t_switch,
        "rows": int(len(r.t)),
        "final": {k: r.final(k) for k in ERRORS},
        "peak": {k: r.peak(k) for k in ERRORS},
        "time_to_1e-3": {k: time_to_tolerance(r.t, r[k], 1e-3) for k in ERRORS},
        "peak_torque": {f"u{i}": r.peak(f"u{i}") for i in range(1, n + 1)},
        "min_q2": float(np.min(r["q2"])),
        "min_q3": float(np.min(r["q3"])),
        "initial_state": {
            "theta": [float(v) for v in y0[:n]],
            "dtheta": [float(v) for v in y0[n : 2 * n]],
            "s": float(y0[2 * n]),
            "u": float(y0[2 * n + 1]),
        },
        "solver": dict(r.stats, solver="Dopri8 (diffrax), PI step-size control (pcoeff = icoeff = 0.3)"),
        "versions": versions(),
    }
    if wall_s is not None:
        summary["wall_s"] = wall_s
    return summary
