"""Column names for files: trajectory.csv and trajectories.parquet name the signals of a run
here, and only here. SI units, the paper's symbols; n joints give theta1..n, dtheta1..n, u1..n."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..simulation import Result

ERRORS = ("e_s", "e_2", "e_3")
POSITION = ("x", "y", "z")
FOOT = ("r_x", "r_y", "r_z")


class ColumnDoc(NamedTuple):
    """Columns in words (Markdown): `names` as written, `theta1..n` one per joint, several separated
    by ", "; docs/reference/trajectory-columns.md is generated from these (`make docs`)."""

    names: str
    symbol: str
    unit: str
    meaning: str


#: the contract columns in words, in the order of `contract_columns`
CONTRACT_DOCS: tuple[ColumnDoc, ...] = (
    ColumnDoc('t', 't', 's', 'time'),
    ColumnDoc('theta1..n', 'θᵢ', 'rad or m', 'measured joint positions (RTR: θ1 rad, θ2 m, θ3 rad)'),
    ColumnDoc('dtheta1..n', 'θ̇ᵢ', 'rad/s or m/s', 'measured joint velocities'),
    ColumnDoc('s', 's', 'm', 'arc length of the foot point (integrated)'),
    ColumnDoc('s_d', 's_d', 'm', 'desired arc length'),
    ColumnDoc('e_s, e_2, e_3', 'e_ξ = ξ − ξ_d', 'm', 's − s_d, q2 − q2d, q3 − q3d'),
    ColumnDoc('x, y, z', 'p', 'm', "end-effector position (the controller's model's fk of the measured θ)"),
    ColumnDoc('u1..n', 'u', 'N·m or N', 'torques (forces) the plant receives (RTR: u1 N·m, u2 N, u3 N·m)'),
)
#: the further columns in words, in the order of `more_columns` (the Frenet frame's observables), then the optional ones
MORE_DOCS: tuple[ColumnDoc, ...] = (
    ColumnDoc(
        'q2, q3',
        'q2, q3',
        'm',
        'offsets along N1, N2 of the frame in use (Frenet: N, B; rotation-minimizing: its transported '
        'normals), = `e_2`, `e_3` + q2d, q3d',
    ),
    ColumnDoc('q1', 'q1 = (T, p − r)', 'm', 'residual of the orthogonal projection (7), ≈ 0 all along; with '
              '`path.projection = "free"` the tangential offset, an error driven to 0'),
    ColumnDoc('r_x, r_y, r_z', 'r(s)', 'm', 'the foot point on the path'),
    ColumnDoc('u_path', 'u', 'unit of u (helix: m, u = s)', 'curve parameter of the foot point'),
    ColumnDoc('ds', 'ṡ', 'm/s', 'rate of the foot point'),
    ColumnDoc('dtheta1_ref..n', 'θ̇_ref', 'rad/s or m/s', "the kinematic controller's (36) joint velocities"),
    ColumnDoc('V', 'V = ½ ėᵀMė', 'J', "Lyapunov function (39), controller's model"),
    ColumnDoc('dV_expected', '−ėᵀK_d ė', 'W', 'its rate by (40)'),
    ColumnDoc('kappa_q', '√(k1² + k2²)·|(q2, q3)|', '—', 'tube measure; 1 on the focal surface'),
    ColumnDoc('kappa', 'κ', '1/m', 'curvature at the foot point (Frenet)'),
    ColumnDoc('det_P', 'det P = −1/(κ q2)', '—', "the paper's matrix (29)–(32); infinite on the path (Frenet)"),
    ColumnDoc('det_Pbar', 'det P̄ = 1/(1 − κ q2)', '—', 'the consistent matrix'),
    ColumnDoc('singularity_margin', '—', '—', "the model's distance from an arm singularity"),
    ColumnDoc(
        'w_nullspace',
        '—',
        'see `controller.nullspace`',
        'the secondary objective w(θ) that the null-space motion climbs (0 for n = 3 or `"none"`)',
    ),
    ColumnDoc(
        'saturated1..n',
        '—',
        '0 or 1',
        "only with `[plant] torque_limit`: 1 where the joint's commanded torque exceeded its limit (the `u` "
        'columns are what the plant received, clipped)',
    ),
    ColumnDoc(
        'x_base, y_base, phi_base',
        'x, y, φ',
        'm, rad',
        'only with `[robot] base`: the base frame\'s pose on the floor (then `theta1..n`, `dtheta1..n`, `u1..n` are '
        'the right and left wheels, then the arm\'s joints)',
    ),
    ColumnDoc('v_base, omega_base', 'v = r(ψ̇_R + ψ̇_L)/2, ω = r(ψ̇_R − ψ̇_L)/b', 'm/s, rad/s',
              "only with `[robot] base`: the base's forward speed and yaw rate"),
    ColumnDoc('psi_R, psi_L, dpsi_R, dpsi_L', 'ψ_R, ψ_L, ψ̇_R, ψ̇_L', 'rad, rad/s',
              'only with `[robot] base`: the wheel angles and rates (= `theta1`, `theta2`, `dtheta1`, `dtheta2`)'),
    ColumnDoc('constraint_residual', '|A(q) q̇|', 'm/s', 'only with `[robot] base`: the nonholonomic constraints '
              '(no lateral slip, rolling) on the measured state; ≈ 1e−16 on the JAX plant (q̇ = G(q) η), '
              'with `engine = "mujoco"` MuJoCo\'s own q̇ (its contacts\' slip)'),
    ColumnDoc('lateral_slip', '−sin φ ẋ + cos φ ẏ', 'm/s', 'only with `[robot] base`: the base\'s velocity along its '
              'axle (A\'s first row); ≈ 1e−17 on the JAX plant, with `engine = "mujoco"` what its wheels\' contact '
              'with the floor lets slip'),
    ColumnDoc(
        'e_rot',
        '|e_R| = |log(R R_dᵀ)^∨|',
        'rad',
        'only with `[task] orientation = "path"`: the angle between the tool\'s rotation R and the desired R_d '
        '= Q R_t',
    ),
)


def contract_columns(n: int) -> list[str]:
    """The trajectory-file contract (docs/reference/trajectory-columns.md): these columns first, in this order."""
    return (["t"] + [f"theta{i}" for i in range(1, n + 1)] + [f"dtheta{i}" for i in range(1, n + 1)]
            + ["s", "s_d", *ERRORS, *POSITION] + [f"u{i}" for i in range(1, n + 1)])


def more_columns(n: int, frame_observables=("kappa", "det_P", "det_Pbar")) -> list[str]:
    """The columns after the contract's (some depend on the path frame: `frame_observables`)."""
    return (["q2", "q3", "q1", *FOOT, "u_path", "ds"] + [f"dtheta{i}_ref" for i in range(1, n + 1)]
            + ["V", "dV_expected", "kappa_q", *frame_observables, "singularity_margin", "w_nullspace"])


def trajectory_columns(result: Result) -> dict[str, np.ndarray]:
    """One array per column, contract columns first (see `contract_columns`, `more_columns`)."""
    sig, k = result.signals, result.signals.kinematics
    n = k.dtheta.shape[1]  # the joints: velocities and torques (a mobile base: its wheels, then the arm's joints)
    m = k.theta.shape[1] - n  # positions ahead of the joints' (a mobile base: x, y, phi; their columns follow)
    cols = {"t": result.t}
    cols.update({f"theta{i + 1}": k.theta[:, m + i] for i in range(n)})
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
    cols.update(zip(sig.model_observable_names, sig.model_observables, strict=True))  # a mobile base's x_base ...
    if sig.e_rot is not None:  # an orientation task
        cols["e_rot"] = sig.e_rot
    if sig.saturated is not None:  # a plant with torque limits: 1 where joint i received less than commanded
        cols.update({f"saturated{i + 1}": np.asarray(sig.saturated[:, i], dtype=np.int8) for i in range(n)})
    return cols


#: parameters.csv in words (Markdown), for docs/reference/trajectory-columns.md
PARAMETERS_DOC = ("**parameters.csv** (adaptive law only, beside trajectory.csv): `t`, then one column per adapted "
                  "inertial parameter by its name (`controller.adapt`), the estimate π̂ at each output row, SI units "
                  "(kg, kg·m, kg·m²).")

def parameter_columns(result: Result, loop) -> dict[str, np.ndarray] | None:
    """parameters.csv of an adaptive law: t and its estimate pi_hat, one column per inertial
    parameter by the model's names (`AdaptiveController.parameter_names`; SI units: kg, kg m,
    kg m^2). None when the controller has no estimate."""
    estimate = result.states.controller
    if estimate is None or not loop.controller.parameter_names():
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
