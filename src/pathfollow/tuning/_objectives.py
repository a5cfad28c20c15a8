"""What is minimised and what must hold. Objectives (integrals of the path error e_xi = (e_s, e2, e3),
carried as states of the solve, see `tuning._run`): `ise` = int |e|^2 dt, `itae` = int t |e| dt,
`time-to TOL` = int chi(e) dt with chi the soft indicator of being outside the tolerance
(`integrands`), a smooth surrogate of the first time after which every |e_j| < TOL stays (which
is also reported, on the samples: the sweep's max of t_tol_e_s, t_tol_e_2, t_tol_e_3).
Constraints: |u_i(t)| <= limit_i per joint and max_j |e_j(t)| <= a bound at every sample, added to
the objective (divided by its value at the start, so the weight does not depend on its units) as
the exterior quadratic penalty `weight * sum over the samples of max(r - 1, 0)^2`, r the sample
over its limit: continuously differentiable, zero inside the limits, no smoothing bias (a smooth
maximum would overstate a peak the gains cannot move, such as gravity on a plateau). The reported
constraint value is g = max r - 1 (<= 0 holds)."""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from ._parameters import TuneError
from ._run import INTEGRALS, Run

OBJECTIVES = INTEGRALS
#: the default width of the time-to surrogate's soft indicator, on log(|e_j| / TOL)
WIDTH = 0.05


@dataclasses.dataclass(frozen=True)
class Objective:
    """An objective (`OBJECTIVES`) with its tolerance TOL (time-to; also that of the reported
    true time to |e| < TOL for the others) and the surrogate's width."""

    name: str
    tol: float = 1e-3
    width: float = WIDTH

    @property
    def index(self) -> int:
        return OBJECTIVES.index(self.name)

    @property
    def label(self) -> str:
        return f"time to |e| < {self.tol:g} m (surrogate)" if self.name == "time-to" else {
            "ise": "ISE = int |e|^2 dt", "itae": "ITAE = int t |e| dt"}[self.name]


def parse_objective(text: str, width: float = WIDTH) -> Objective:
    """`ise`, `itae`, `time-to TOL` (also `time-to=TOL`, `time-to:TOL`; TOL defaults to 1e-3 m)."""
    name, _, tol = text.strip().replace("=", " ").replace(":", " ").partition(" ")
    if name not in OBJECTIVES:
        raise TuneError(f"--objective {text}: no such objective; objectives: ise, itae, time-to TOL")
    if tol.strip() and name != "time-to":
        raise TuneError(f"--objective {text}: {name} takes no tolerance")
    try:
        value = float(tol) if tol.strip() else 1e-3
    except ValueError:
        raise TuneError(f"--objective {text}: the tolerance {tol.strip()!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise TuneError(f"--objective {text}: the tolerance must be > 0 m")
    if not (math.isfinite(width) and width > 0):
        raise TuneError(f"--width {width:g}: must be > 0")
    return Objective(name, value, width)


@dataclasses.dataclass(frozen=True)
class Constraints:
    """Peak torque per joint (None: unconstrained), peak path error (m), the penalty's weight."""

    max_torque: tuple[float, ...] | None = None
    max_error: float | None = None
    weight: float = 1e3

    def names(self, n_joints: int) -> list[str]:
        out = [f"torque_u{i + 1}" for i in range(n_joints)] if self.max_torque is not None else []
        return out + (["error"] if self.max_error is not None else [])


def ratios(run: Run, constraints: Constraints):
    """One row per constraint (`Constraints.names`): each sample over its limit (0 where not
    reached), traceable."""
    rows = []
    if constraints.max_torque is not None:
        rel = jnp.abs(run.torque) / jnp.asarray(constraints.max_torque)
        rows += [rel[:, i] for i in range(rel.shape[1])]
    if constraints.max_error is not None:
        rows.append(jnp.max(jnp.abs(run.e), axis=1) / constraints.max_error)
    return jnp.where(run.valid, jnp.stack(rows), 0.0) if rows else jnp.zeros((0, run.t.shape[0]))


def constraint_values(run: Run, constraints: Constraints):
    """(g, penalty) per constraint: g = the largest sample over its limit - 1 (<= 0 holds), and
    the penalised sum over the samples of max(r - 1, 0)^2 (differentiable), traceable."""
    r = ratios(run, constraints)
    return jnp.max(r, axis=1, initial=0.0) - 1.0, jnp.sum(jnp.maximum(r - 1.0, 0.0) ** 2, axis=1)


def merit(run: Run, objective: Objective, constraints: Constraints, scale):
    """The minimised function: objective / scale + weight * the constraints' penalties. Returns
    (merit, g)."""
    g, penalty = constraint_values(run, constraints)
    return run.integrals[objective.index] / scale + constraints.weight * jnp.sum(penalty), g


def true_metrics(run: Run, tol: float) -> dict:
    """On the samples (host): the time after which every |e_j| < tol stays (NaN: never), the
    peak max_j |e_j|, the peak |u_i| per joint."""
    t, valid = np.asarray(run.t), np.asarray(run.valid)
    e, torque = np.abs(np.asarray(run.e))[valid], np.abs(np.asarray(run.torque))[valid]
    above = np.nonzero(np.max(e, axis=1) >= tol)[0]
    t_valid = t[valid]
    t_tol = t_valid[0] if len(above) == 0 else (np.nan if above[-1] == len(t_valid) - 1 else t_valid[above[-1] + 1])
    out = {"t_tol": float(t_tol), "peak_error": float(np.max(e)) if len(e) else np.nan}
    out.update({f"peak_u{i + 1}": float(np.max(torque[:, i])) if len(torque) else np.nan for i in range(torque.shape[1])})
    return out
