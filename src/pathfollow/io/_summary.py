"""summary.json: status, reason, final and peak errors, switch time, solver statistics, versions."""

from __future__ import annotations

import platform

import numpy as np

from .._version import __version__
from ..simulation import Result
from ._columns import ERRORS, parameter_columns, time_to_tolerance, trajectory_columns

#: summary.json's keys in words (Markdown), in the order they are written (the last ones only where
#: they apply); docs/reference/summary-json.md is generated from this (`make docs`)
SUMMARY_DOCS: dict[str, str] = {
    "scenario": "the scenario's `name` (or the file's stem)",
    "status": '`"done"`, `"stopped"` or `"invalid"` (the outcome\'s `Kind.status`)',
    "reason": "the outcome's message with the run's numbers, `null` when completed",
    "event": "the outcome's event name (outcomes.md), `null` when completed",
    "t_final": 's, where the run ended (t_end, or the stop)',
    "t_switch": "s, when the paper's form handed over to the consistent form (`null` if never)",
    "rows": 'number of rows of trajectory.csv',
    "final": '`{e_s, e_2, e_3}` at the last row, m',
    "peak": '`{e_s, e_2, e_3}`: max |e| over the rows, m',
    "time_to_1e-3": '`{e_s, e_2, e_3}`: first time after which |e| < 1e-3 m stays, s (`null` if never)',
    "peak_torque": '`{u1, …, un}`: max |u| over the rows',
    "min_q2": 'minimum of q2 over the rows, m',
    "min_q3": 'minimum of q3 over the rows, m',
    "initial_state": '`{theta, dtheta, s, u}`: the checked start (lists per joint)',
    "solver": (
        '`{num_steps, num_accepted_steps, num_rejected_steps, solver}`: statistics summed over the phases, '
        'and the numerical choices in words'
    ),
    "versions": '`{pathfollow, python, jax, diffrax, equinox, numpy}`',
    "saturated_fraction": (
        "`{u1, …, un}`: with `[plant] torque_limit`, the fraction of the run's time each joint's torque was "
        'clipped'
    ),
    "path": (
        "`{type, frame, closed, length}`: the curve's class, the frame in use, whether the path is closed, "
        'its length L in m (`null`: unbounded) — written by the command line'
    ),
    "reference": (
        '`{s_d, …}`: s_d as the scenario writes it (`linear`, `quadratic`, `profile` or the formula\'s text) and '
        'its numbers (linear: `rate`; quadratic: `c0`, `c1`, `c2`; a profile: `s0`, `s1`, `v_max`, `a_max`, '
        '`tolerance`, `t_final`) — written by the command line'
    ),
    "time_optimal": (
        's_d = "time-optimal" only (written by the command line): `{duration, s0, s1, safety, limits, segments}`: '
        "the optimal duration in s (TOPP-RA's, on its grid), the span in m, the safety factor, the limits as given "
        "(`{velocity, acceleration, torque}` per joint, `null` where not constrained, `v_max`), and `segments`: "
        "`[{constraint, joint, s_from, s_to, t_from, t_to}]`, the constraint active on each stretch of the plan "
        '(`velocity`, `acceleration`, `torque`, `path_speed` or `none`; joint 1-based)'
    ),
    "limit_fraction": (
        's_d = "time-optimal" only (written by the command line): the closed loop\'s peak fraction of each limit '
        "over the rows, `{velocity: {theta1, …}, acceleration: {…}, torque: {u1, …}, path_speed}` (`null` where not "
        "constrained; the limits as given, not scaled by the safety factor; the acceleration by the controller "
        "model's forward dynamics at each row's θ, θ̇, u)"
    ),
    "law": '`"computed"` or `"adaptive"`: the dynamic law (`controller.law`) — written by the command line',
    "base": (
        "only with `[robot] base`: `{distance, peak_v, peak_omega, peak_wheel_rate, peak_constraint_residual, "
        "peak_lateral_slip}`: the length of the base's trace on the floor (m), its peak forward speed |v| (m/s), yaw "
        "rate |ω| (rad/s), wheel rate |ψ̇| (rad/s), the peak |A(q) q̇| (m/s) and the peak lateral slip (m/s; with "
        '`engine = "mujoco"`: how far its contact departs from the ideal constraints)'
    ),
    "estimate": (
        'adaptive only: `{<parameter>: {initial, final}}`, the estimate π̂ at the start and the end (its '
        'history: parameters.csv)'
    ),
    "wall_s": 's, wall time of the solve, compilation included (written by the command line)',
    "program_cache": ('how the run\'s compiled solves were served by the program cache (written by the command '
                      'line where the cache is on): `hit` read from the cache (neither traced nor compiled), '
                      '`exported` traced once and written for the next process, `traced` not cacheable (a '
                      'progress bar)'),
}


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


def describe_path(loop, scenario=None) -> dict:
    """The path and the reference of a loop, for summary.json: the curve's type, the frame in
    use, the path's length L [m] (None: unbounded), whether it is closed, and s_d as `scenario`
    (the run's, where given) writes it - "linear", "quadratic", "profile" or the formula's text -
    with its numbers (linear: its rate; a profile: v_max, a_max, its end time t_final and the
    tolerance of arrival). A linear s_d is built as a quadratic (so that the two batch together):
    without the scenario it is reported as the loop has it."""
    frame, curve = loop.frame, loop.frame.curve
    length = curve.length()
    s_d = loop.controller.kinematic.reference.s_d
    written = None if scenario is None else scenario.reference.s_d
    reference = {"s_d": written if written is not None else s_d.kind}
    numbers = s_d.describe()
    if written == "linear" and s_d.kind == "quadratic":  # built as the quadratic c1 t
        numbers = {"rate": numbers["c1"]}
    reference.update(numbers)
    return {"path": {"type": type(curve).__name__, "frame": frame.name, "closed": bool(curve.closed),
                     "length": None if length is None else float(np.asarray(length))},
            "reference": reference}


def summarize(result: Result, *, scenario_name: str, state0, wall_s: float | None = None, loop=None,
              program_cache: dict | None = None, scenario=None) -> dict:
    """summary.json of a run (SUMMARY_DOCS); `loop` adds its path, reference and law, `scenario`
    (the run's resolved Scenario) says its reference as the file writes it (`describe_path`)."""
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
    if "x_base" in cols:  # a mobile base: its trace's length and its peak rates
        summary["base"] = {
            "distance": float(np.sum(np.hypot(np.diff(cols["x_base"]), np.diff(cols["y_base"])))),
            "peak_v": peak("v_base"), "peak_omega": peak("omega_base"),
            "peak_wheel_rate": max(peak("dpsi_R"), peak("dpsi_L")),
            "peak_constraint_residual": peak("constraint_residual"),
            "peak_lateral_slip": peak("lateral_slip"),
        }
    if loop is not None:
        summary.update(describe_path(loop, scenario))
        s_d = loop.controller.kinematic.reference.s_d
        plan = s_d.plan()
        if plan is not None:  # a planned s_d (control.TimeOptimal): its plan, and how near its limits the run came
            summary["time_optimal"] = plan
            summary["limit_fraction"] = limit_fractions(r, loop, s_d)
        summary["law"] = type(loop.controller).law_name
        params = parameter_columns(r, loop)
        if params is not None:  # the adaptive law's estimate at the start and at the end
            summary["estimate"] = {k: {"initial": float(v[0]), "final": float(v[-1])}
                                   for k, v in params.items() if k != "t"}
    if wall_s is not None:
        summary["wall_s"] = wall_s
    if program_cache is not None:
        summary["program_cache"] = dict(program_cache)
    return summary


def joint_accelerations(result: Result, loop) -> np.ndarray:
    """theta'' at each row by the controller model's forward dynamics at the row's theta, theta', u."""
    import equinox as eqx
    import jax

    model = loop.controller.model
    theta, dtheta = (np.asarray(x) for x in loop.plant.measure(result.states.plant))
    f = eqx.filter_jit(lambda m, *args: jax.vmap(m.forward_dynamics)(*args))
    return np.asarray(f(model, theta, dtheta, np.asarray(result.signals.torque)))


def limit_fractions(result: Result, loop, s_d) -> dict:
    """summary.json's `limit_fraction`: the closed loop's peak |value| / limit over the rows."""
    theta, dtheta = (np.asarray(x) for x in loop.plant.measure(result.states.plant))
    n = dtheta.shape[1]

    def peak(values, limits, prefix):
        limits = np.asarray(limits, dtype=float)
        if not np.all(np.isfinite(limits)):
            return None
        return {f"{prefix}{i + 1}": float(np.max(np.abs(values[:, i])) / limits[i]) for i in range(n)}

    v_max = float(np.asarray(s_d.v_max))
    acc = None
    if np.all(np.isfinite(np.asarray(s_d.acceleration_limit))):
        acc = peak(joint_accelerations(result, loop), s_d.acceleration_limit, "theta")
    return {"velocity": peak(dtheta, s_d.velocity_limit, "theta"), "acceleration": acc,
            "torque": peak(np.asarray(result.signals.torque), s_d.torque_limit, "u"),
            "path_speed": float(np.max(np.abs(np.asarray(result.signals.ds))) / v_max) if np.isfinite(v_max) else None}
