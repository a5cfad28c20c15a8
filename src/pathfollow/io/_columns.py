"""Column names for files: trajectory.csv and trajectories.parquet name the signals of a run
here, and only here. SI units, the paper's symbols; n joints give theta1..n, dtheta1..n, u1..n."""

from __future__ import annotations

import numpy as np

from ..simulation import Result

ERRORS = ("e_s", "e_2", "e_3")
POSITION = ("x", "y", "z")
FOOT = ("r_x", "r_y", "r_z")


def contract_columns(n: int) -> list[str]:
    """The trajectory-file contract (docs/design.md): these columns first, in this order."""
    return (["t"] + [f"theta{i}" for i in range(1, n + 1)] + [f"dtheta{i}" for i in range(1, n + 1)]
            + ["s", "s_d", *ERRORS, *POSITION] + [f"u{i}" for i in range(1, n + 1)])


def more_columns(n: int, frame_observables=("kappa", "det_P", "det_Pbar")) -> list[str]:
    """The columns after the contract's (some depend on the path frame: `frame_observables`)."""
    return (["q2", "q3", "q1", *FOOT, "u_path", "ds"] + [f"dtheta{i}_ref" for i in range(1, n + 1)]
            + ["V", "dV_expected", "kappa_q", *frame_observables, "singularity_margin", "w_nullspace"])


def trajectory_columns(result: Result) -> dict[str, np.ndarray]:
    """One array per column, contract columns first (see `contract_columns`, `more_columns`)."""
    sig, k = result.signals, result.signals.kinematics
    n = k.theta.shape[1]
    cols = {"t": result.t}
    cols.update({f"theta{i + 1}": k.theta[:, i] for i in range(n)})
    cols.update({f"dtheta{i + 1}": k.dtheta[:, i] for i in range(n)})
    cols["s"] = result.states.s
    cols["s_d"] = sig.s_d
    cols.update({name: sig.e[:, j] for j, name in enumerate(ERRORS)})
    cols.update({name: k.p[:, j] for j, name in enumerate(POSITION)})
    cols.update({f"u{i + 1}": sig.torque[:, i] for i in range(n)})
    cols["q2"], cols["q3"], cols["q1"] = k.q[:, 1], k.q[:, 2], k.q[:, 0]
    cols.update({name: k.point.r[:, j] for j, name in enumerate(FOOT)})
    cols["u_path"] = result.states.u
    cols["ds"] = sig.ds
    cols.update({f"dtheta{i + 1}_ref": sig.theta_dot_ref[:, i] for i in range(n)})
    cols["V"], cols["dV_expected"], cols["kappa_q"] = sig.V, sig.dV_expected, sig.tube
    cols.update(sig.frame_observables)
    cols["singularity_margin"] = sig.singularity_margin
    cols["w_nullspace"] = sig.w_nullspace
    if sig.e_rot is not None:  # an orientation task
        cols["e_rot"] = sig.e_rot
    if sig.saturated is not None:  # a plant with torque limits: 1 where joint i received less than commanded
        cols.update({f"saturated{i + 1}": np.asarray(sig.saturated[:, i], dtype=np.int8) for i in range(n)})
    return cols


def parameter_columns(result: Result, loop) -> dict[str, np.ndarray] | None:
    """parameters.csv of an adaptive law: t and its estimate pi_hat, one column per inertial
    parameter by the model's names (`AdaptiveController.parameter_names`; SI units: kg, kg m,
    kg m^2). None when the controller has no estimate."""
    estimate = result.states.controller
    if estimate is None or not hasattr(loop.controller, "parameter_names"):
        return None
    estimate = np.asarray(estimate)
    return {"t": result.t, **{name: estimate[:, j] for j, name in enumerate(loop.controller.parameter_names())}}


def time_to_tolerance(t, e, tol: float) -> float | None:
    """The first time after which |e| stays below tol (None if it never does)."""
    above = np.nonzero(np.abs(e) >= tol)[0]
    if len(above) == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return None
    return float(t[above[-1] + 1])
