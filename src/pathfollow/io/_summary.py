"""summary.json: status, reason, final and peak errors, switch time, solver statistics, versions."""

from __future__ import annotations

import platform

import numpy as np

from .. import __version__
from ..simulation import Result
from ._columns import ERRORS, parameter_columns, time_to_tolerance, trajectory_columns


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


def describe_path(loop) -> dict:
    """The path and the reference of a loop, for summary.json: the curve's type, the frame in
    use, the path's length L [m] (None: unbounded), whether it is closed, and s_d's kind with its
    numbers (a profile: v_max, a_max, its end time t_final and the tolerance of arrival)."""
    frame, curve = loop.frame, loop.frame.curve
    length = curve.length()
    s_d = loop.controller.kinematic.reference.s_d
    reference = {"s_d": type(s_d).__name__.lower()}
    for key in ("rate", "c0", "c1", "c2", "s0", "s1", "v_max", "a_max", "tolerance", "t_final"):
        value = getattr(s_d, key, None)
        if value is not None and np.ndim(value) == 0:
            reference[key] = float(np.asarray(value))
    return {"path": {"type": type(curve).__name__, "frame": frame.name, "closed": bool(curve.closed),
                     "length": None if length is None else float(np.asarray(length))},
            "reference": reference}


def summarize(result: Result, *, scenario_name: str, state0, wall_s: float | None = None, loop=None) -> dict:
    r, cols = result, trajectory_columns(result)
    n = r.signals.torque.shape[1]
    final = lambda k: float(cols[k][-1])  # noqa: E731
    peak = lambda k: float(np.max(np.abs(cols[k])))  # noqa: E731
    start = loop.plant.measure(state0.plant) if loop is not None else (state0.plant.theta, state0.plant.dtheta)
    theta0, dtheta0 = (np.asarray(x) for x in start)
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
    if r.signals.saturated is not None:  # the fraction of the run's time each joint was saturated
        sat, t = np.asarray(r.signals.saturated, dtype=float), np.asarray(r.t)
        span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
        summary["saturated_fraction"] = {
            f"u{i + 1}": float(np.sum(0.5 * (sat[1:, i] + sat[:-1, i]) * np.diff(t)) / span) if span > 0 else 0.0
            for i in range(n)}
    if loop is not None:
        summary.update(describe_path(loop))
        summary["law"] = "adaptive" if hasattr(loop.controller, "parameter_names") else "computed"
        params = parameter_columns(r, loop)
        if params is not None:  # the adaptive law's estimate at the start and at the end
            summary["estimate"] = {k: {"initial": float(v[0]), "final": float(v[-1])}
                                   for k, v in params.items() if k != "t"}
    if wall_s is not None:
        summary["wall_s"] = wall_s
    return summary
