"""How a run ended: one enumeration (as diffrax's RESULTS), carried as an integer array through
single and batched runs, and the only source of summary.json's status / event / reason,
metrics.parquet's status / event / reason, the command line's exit code and the report."""

from __future__ import annotations

import dataclasses

import equinox as eqx
import numpy as np

from .._exit import EXIT_BAD_INPUT, EXIT_DONE, EXIT_ENVIRONMENT, EXIT_INTERNAL, EXIT_STOPPED


class RESULTS(eqx.Enumeration):
    """Every way a run can end. A message may quote the run's limits ({tube}, {kappa_min}, ...)."""

    completed = ""
    singular = (
        "the arm reached a singular configuration (singularity margin below {singular_margin:g}); "
        "the paper stops the motion there (section 4.2)"
    )
    tube = (
        "the end-effector left the tube where the orthogonal projection is unique "
        "(kappa*|q| reached {tube:g}; at kappa*q2 = 1 the path kinematics are singular)"
    )
    curvature = (
        "the curvature vanished along the path (kappa below {kappa_min:g} 1/m): "
        "the Serret-Frenet frame does not exist there"
    )
    curvature_zero = (
        "the foot point reached {where}, where the curvature of the path vanishes: "
        "the Serret-Frenet frame does not exist there"
    )
    joint_limit = (
        "a joint reached its position limit (within limit_margin = {limit_margin:g} rad or m of it); "
        "the controller's model gives the limits"
    )
    velocity_limit = "a joint velocity exceeded the model's velocity limit"
    paper_singular = (
        "|q2| fell below q2_switch: the paper's form (29)-(32) is singular on the path "
        "(det P = -1/(kappa q2)), and near_path = \"stop\""
    )
    path_end = (
        "the reference s_d reached the end of the path (L = {length:g} m), where the foot point would "
        "leave it; use s_d = \"profile\" to arrive there at rest, or a shorter t_end"
    )
    max_steps = "the ODE solver took more than max_steps = {max_steps} steps{likely}"
    solver_failed = "the ODE solver failed (non-finite values?) - check the expressions and the limits"
    invalid_start = (
        "the start is not valid: out of reach, outside the tube, not a unique projection, no frame "
        "(zero curvature) or a singular arm (run the case alone for the exact reason)"
    )
    acceleration_limit = "the mobile base's commanded acceleration exceeded its limit (base_accel_limit, " \
                         "base_yaw_accel_limit)"


@dataclasses.dataclass(frozen=True)
class Kind:
    """What an outcome means outside: status, the event name written to files, the exit code."""

    status: str  # "done", "stopped" or "invalid"
    event: str | None
    exit_code: int


KINDS: dict[str, Kind] = {
    "completed": Kind("done", None, EXIT_DONE),
    "singular": Kind("stopped", "singular", EXIT_STOPPED),
    "tube": Kind("stopped", "tube", EXIT_STOPPED),
    "curvature": Kind("stopped", "curvature", EXIT_STOPPED),
    "curvature_zero": Kind("stopped", "curvature_zero", EXIT_STOPPED),
    "joint_limit": Kind("stopped", "joint_limit", EXIT_STOPPED),
    "velocity_limit": Kind("stopped", "velocity_limit", EXIT_STOPPED),
    "paper_singular": Kind("stopped", "paper_singular", EXIT_STOPPED),
    "path_end": Kind("stopped", "path_end", EXIT_STOPPED),
    "max_steps": Kind("stopped", "solver", EXIT_STOPPED),
    "solver_failed": Kind("stopped", "solver", EXIT_STOPPED),
    "invalid_start": Kind("invalid", "initial", EXIT_BAD_INPUT),
    "acceleration_limit": Kind("stopped", "acceleration_limit", EXIT_STOPPED),
}
#: when each outcome happens, in words (Markdown; docs/reference/outcomes.md is generated from this)
WHEN: dict[str, str] = {
    "completed": "reached t_end, or (a profile) arrived at the end of the path within `reference.tolerance`",
    "singular": "the arm model's singularity margin fell below `simulation.singular_margin`",
    "tube": "the tube measure reached `simulation.tube`: the projection is about to stop being unique",
    "curvature": "κ fell below `simulation.kappa_min`: no Frenet frame",
    "curvature_zero": "the foot point reached a zero of κ located before the run",
    "joint_limit": "a joint came within `simulation.limit_margin` of its position limit (arms with joint limits)",
    "velocity_limit": "a joint velocity exceeded the model's velocity limit (arms that give one)",
    "paper_singular": 'paper\'s form with near_path = "stop": |q2| fell below q2_switch',
    "path_end": "s_d passed the end L of an open path (any reference but a profile)",
    "max_steps": "more than `simulation.max_steps` solver steps",
    "solver_failed": "the solver failed (non-finite values)",
    "invalid_start": "the start is not valid (a sweep row; a single run reports it as bad input before solving)",
    "acceleration_limit": "a mobile base's forward or yaw acceleration commanded by the law (θ̈_ref) exceeded "
                          "`robot.base_accel_limit` / `base_yaw_accel_limit`",
}
#: the command line's exit codes in words (Markdown; 128 + a signal: `cli._interrupt.SIGNALS`)
EXIT_MEANINGS: dict[int, str] = {
    EXIT_DONE: "done",
    EXIT_INTERNAL: "internal failure: one `error: internal failure: ...` line on stderr (`PATHFOLLOW_DEBUG=1` shows "
                   "the traceback)",
    EXIT_BAD_INPUT: "bad input: one line on stderr starting `error:` that names the file and the key; nothing written",
    EXIT_STOPPED: "stopped by an event: results written, the reason in summary.json and on stderr",
    EXIT_ENVIRONMENT: "a fault of the environment, not of the input: a sweep's `--scheduler` does not answer or is "
                      "lost while the sweep runs; one `error:` line that says what is left (`--out` as it was, or the "
                      "finished chunks in `OUT/parts/` and the command that resumes them)",
}
_NAMES = {int(getattr(RESULTS, name)._value): name for name in KINDS}
assert set(WHEN) == set(KINDS), "every outcome needs a WHEN"
assert len(_NAMES) == len(RESULTS), "every member of RESULTS needs a Kind"


def name_of(outcome) -> str:
    """The member's name ("tube", ...) of one outcome (an item or its integer code)."""
    code = getattr(outcome, "_value", outcome)
    return _NAMES[int(np.asarray(code))]


def code_of(name: str) -> int:
    """The integer code of a member."""
    return int(getattr(RESULTS, name)._value)


def kind_of(outcome) -> Kind:
    return KINDS[name_of(outcome)]


class _Blank(dict):
    def __missing__(self, key):
        return float("nan")


def describe(outcome, values: dict | None = None) -> str | None:
    """The reason of one outcome in words, quoting `values` (None when completed)."""
    name = name_of(outcome)
    if name == "completed":
        return None
    values = _Blank(values or {})
    if name == "max_steps":
        values["likely"] = _likely_cause(values.get("stiffness"))
    if name == "curvature_zero":
        u = values.get("u_zero")
        values["where"] = "a zero of the curvature" if u is None or not np.isfinite(u) else f"u = {u:.10g}"
    return RESULTS._index_to_message[code_of(name)].format_map(values)


def _likely_cause(stiffness) -> str:
    """What a max_steps stop likely comes from: a stiff K_d against the arm's inertia, where
    `stiffness` (`control.Stiffness`, or a function giving it: `ClosedLoop.limit_values`) says so."""
    try:
        found = stiffness() if callable(stiffness) else stiffness
    except Exception:  # a hint never fails the report of a run
        found = None
    if found is not None and getattr(found, "stiff", False):
        return f"; the likely cause: {found}"
    return " (a discontinuity or stiffness?)"
