"""The fastest s_d(t) along a path under joint velocity, acceleration and torque limits: time-optimal
path parametrization by reachability analysis (TOPP-RA: Pham & Pham, IEEE T-RO 2018, the `toppra`
package) on the nominal joint path theta(s) of the kinematic law at zero error (docs/time-optimal.md).

Three steps, on the host, once per built scenario:

1. `nominal_path`: theta(s) on a grid of arc length, the kinematic law (36) at zero error with
   s_d = s (the reference's rate 1): d theta / ds = theta'_ref(s, theta, ...), integrated with the
   foot point's u(s) and the frame's own state; theta'' = d/ds of it by a jvp along the solution.
   The secondary objective of a redundant arm is left out (its null-space velocity does not scale
   with s', so it is no part of a path theta(s)); the damped inverse and the orientation rows are
   the controller's.
2. `plan`: TOPP-RA on that path (a quintic Hermite interpolant of theta, theta', theta'' at the
   grid points) under the limits, the torque by the controller model's inverse dynamics
   M a + C(theta, v) v + D (`AbstractArm.reference_torque`, jitted), times a safety factor; the
   path at rest at both ends.
3. `TimeOptimal`: s_d(t) from toppra's grid: s'' constant on each grid interval, so s_d(t) is
   piecewise quadratic, C^1, with the exact derivatives a jvp takes; the grid times are the
   solver's step points (`switching_times`)."""

from __future__ import annotations

import dataclasses
import logging
from typing import ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._errors import PathfollowError
from ..robots import AbstractArm
from ._redundancy import NoSecondary
from ._reference import AbstractDesiredMotion, Linear, Reference

#: the kinds of constraint, as `TimeOptimal.active_kind` codes (0: none)
CONSTRAINT_KINDS = ("none", "velocity", "acceleration", "torque", "path_speed")
#: a constraint is active at a grid point where its fraction of the (scaled) limit is at least this
ACTIVE_FRACTION = 0.999


def _per_joint(values) -> list[float] | None:
    values = np.asarray(values, dtype=float)
    return None if not np.all(np.isfinite(values)) else [float(v) for v in values]


class TimeOptimalError(PathfollowError, ValueError):
    """A time-optimal problem that cannot be solved; `key` names the `[reference]` key to change
    (the scenario layer says the file)."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = f"[reference] {key}"


class TimeOptimal(AbstractDesiredMotion):
    """s_d(t) from s(t_0 = 0) = s[0] to s[-1], piecewise quadratic: on [t[i], t[i+1]],
    s_d = s[i] + v[i] tau + a[i] tau^2 / 2 (tau = t - t[i]), s_d' continuous, s_d'' = a[i] jumping
    at the grid times (`switching_times`, the solver's step points). At rest at both ends; after
    `t_final` s_d = s[-1] and the run ends completed once |e| < `tolerance` [m] (as a `Profile`).

    The plan's numbers ride along for summary.json (arrays, so they are numbers of the program, not
    its structure): the constraint kind active on each interval (`CONSTRAINT_KINDS` codes) and its
    joint, the limits (inf: none) and the safety factor they were scaled by."""

    kind: ClassVar[str] = "time-optimal"
    arrives: ClassVar[bool] = True
    t: Float[Array, " N1"]
    s: Float[Array, " N1"]
    v: Float[Array, " N1"]
    a: Float[Array, " N"]
    tolerance: Float[Array, ""]
    active_kind: Int[Array, " N"]
    active_joint: Int[Array, " N"]
    velocity_limit: Float[Array, " n"]
    acceleration_limit: Float[Array, " n"]
    torque_limit: Float[Array, " n"]
    v_max: Float[Array, ""]
    safety: Float[Array, ""]
    limit_curves: Float[Array, "4 N1"]

    @classmethod
    def from_grid(cls, s, x, *, tolerance=1e-6, **plan) -> TimeOptimal:
        """From grid points s (N+1) and x = s'^2 at them (toppra's output): v = sqrt(x), the
        constant s'' = (x[i+1] - x[i]) / (2 ds) on each interval, its duration 2 ds / (v[i] + v[i+1])."""
        s, x = np.asarray(s, dtype=float), np.maximum(np.asarray(x, dtype=float), 0.0)
        v, ds = np.sqrt(x), np.diff(s)
        dt = 2.0 * ds / (v[:-1] + v[1:])
        a = (x[1:] - x[:-1]) / (2.0 * ds)
        t = np.concatenate([[0.0], np.cumsum(dt)])
        f = lambda y: jnp.asarray(y, dtype=float)  # noqa: E731
        i = lambda y: jnp.asarray(y, dtype=jnp.int32)  # noqa: E731
        n = len(np.atleast_1d(plan.get("velocity_limit", [np.inf])))
        inf = np.full(n, np.inf)
        return cls(t=f(t), s=f(s), v=f(v), a=f(a), tolerance=f(tolerance),
                   active_kind=i(plan.get("active_kind", np.zeros(len(a)))),
                   active_joint=i(plan.get("active_joint", np.zeros(len(a)))),
                   velocity_limit=f(plan.get("velocity_limit", inf)),
                   acceleration_limit=f(plan.get("acceleration_limit", inf)),
                   torque_limit=f(plan.get("torque_limit", inf)), v_max=f(plan.get("v_max", np.inf)),
                   safety=f(plan.get("safety", 1.0)), limit_curves=f(plan.get("limit_curves", np.full((4, len(s)), np.inf))))

    @property
    def s0(self):
        return self.s[0]

    @property
    def s1(self):
        return self.s[-1]

    @property
    def t_final(self):
        """The optimal duration: when s_d reaches s1 (and stays)."""
        return self.t[-1]

    def switching_times(self) -> list[float]:
        """The grid times, where s_d'' jumps (host floats, for the solver's step points)."""
        return [float(x) for x in np.asarray(self.t)[1:]]

    def __call__(self, t):
        tt = jnp.clip(t, self.t[0], self.t[-1])
        i = jnp.clip(jnp.searchsorted(self.t, tt, side="right") - 1, 0, self.a.shape[0] - 1)
        tau = tt - self.t[i]
        return self.s[i] + self.v[i] * tau + 0.5 * self.a[i] * tau**2

    def describe(self) -> dict:
        return {"s0": float(np.asarray(self.s0)), "s1": float(np.asarray(self.s1)),
                "tolerance": float(np.asarray(self.tolerance)), "t_final": float(np.asarray(self.t_final))}

    def plan(self) -> dict:
        """summary.json's `time_optimal`: the plan's duration, span, limits and active constraints."""
        v_max = float(np.asarray(self.v_max))
        return {"duration": float(np.asarray(self.t_final)), "s0": float(np.asarray(self.s0)),
                "s1": float(np.asarray(self.s1)), "safety": float(np.asarray(self.safety)),
                "limits": {"velocity": _per_joint(self.velocity_limit),
                           "acceleration": _per_joint(self.acceleration_limit),
                           "torque": _per_joint(self.torque_limit), "v_max": v_max if np.isfinite(v_max) else None},
                "segments": self.segments()}

    def segments(self) -> list[dict]:
        """The active constraint on each run of grid intervals (host code, for summary.json):
        [{constraint, joint, s_from, s_to, t_from, t_to}], joint 1-based (None for the path speed
        and none)."""
        kind, joint = np.asarray(self.active_kind), np.asarray(self.active_joint)
        s, t = np.asarray(self.s), np.asarray(self.t)
        out, start = [], 0
        for i in range(1, len(kind) + 1):
            if i == len(kind) or kind[i] != kind[start] or joint[i] != joint[start]:
                name = CONSTRAINT_KINDS[int(kind[start])]
                out.append({"constraint": name,
                            "joint": int(joint[start]) + 1 if name in ("velocity", "acceleration", "torque") else None,
                            "s_from": float(s[start]), "s_to": float(s[i]), "t_from": float(t[start]),
                            "t_to": float(t[i])})
                start = i
        return out


@dataclasses.dataclass(frozen=True)
class NominalPath:
    """theta(s) and its first two derivatives in s at the grid points s (host arrays)."""

    s: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    ddtheta: np.ndarray


def nominal_path(kinematic, model: AbstractArm, theta0, u0, s0: float, s1: float, points: int) -> NominalPath:
    """theta(s) on `points` equally spaced grid points of [s0, s1], from theta0 (on the path at s0,
    curve parameter u0): the kinematic law at zero error with s_d = s, its secondary objective left
    out (module docstring)."""
    frame = kinematic.frame
    kin = dataclasses.replace(kinematic, reference=dataclasses.replace(kinematic.reference, s_d=Linear(rate=1.0)),
                              secondary=NoSecondary())
    grid = np.linspace(float(s0), float(s1), int(points))
    out = _nominal(kin, frame, model, jnp.asarray(theta0, dtype=float), jnp.asarray(u0, dtype=float),
                   jnp.asarray(grid))
    return NominalPath(*(np.asarray(x) for x in out))


@eqx.filter_jit
def _nominal(kin, frame, model, theta0, u0, grid):
    def rate(s, y, args=None):
        theta, u, fstate = y
        point = frame.point(u, fstate)
        du = 1.0 / point.speed
        return (kin.theta_dot_ref(model, s, theta, s, u, fstate), du, frame.state_rate(point, fstate, du))

    y0 = (theta0, u0, frame.init_state(u0))
    sol = diffrax.diffeqsolve(diffrax.ODETerm(rate), diffrax.Dopri8(), grid[0], grid[-1], None, y0,
                              saveat=diffrax.SaveAt(ts=grid),
                              stepsize_controller=diffrax.PIDController(rtol=1e-11, atol=1e-11, dtmin=None),
                              max_steps=200_000)

    def derivatives(s, y):
        f = rate(s, y)
        _, df = jax.jvp(rate, (s, y), (jnp.ones_like(s), f))
        return f[0], df[0]

    ys = sol.ys
    d1, d2 = jax.vmap(derivatives)(grid, ys)
    return grid, ys[0], d1, d2


def torque_coefficients(model: AbstractArm, path: NominalPath):
    """(a, b, c) with tau = a s'' + b s'^2 + c along the path, from the model's inverse dynamics
    (NumPy arrays, grid points x joints)."""
    out = _torque_coefficients(model, *(jnp.asarray(x) for x in (path.theta, path.dtheta, path.ddtheta)))
    return tuple(np.asarray(x) for x in out)


@eqx.filter_jit
def _torque_coefficients(model, theta, dtheta, ddtheta):
    def coeffs(theta, d1, d2):
        zero = jnp.zeros_like(theta)
        c = model.reference_torque(theta, zero, zero, zero)
        a = model.reference_torque(theta, zero, zero, d1) - c
        b = model.reference_torque(theta, d1, d1, d2) - c
        return a, b, c

    return jax.vmap(coeffs)(theta, dtheta, ddtheta)


@dataclasses.dataclass(frozen=True)
class Limits:
    """The limits of a time-optimal plan (one entry per joint, None: that kind not constrained),
    the path speed v_max [m/s] (None: none) and the safety factor in (0, 1] that every limit is
    multiplied by before planning."""

    velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    torque: np.ndarray | None = None
    v_max: float | None = None
    safety: float = 1.0

    def scaled(self, factor: float) -> Limits:
        """Every limit times `factor` (the theory's check: velocity-bound stretches 1/factor slower)."""
        mul = lambda x: None if x is None else np.asarray(x, dtype=float) * factor  # noqa: E731
        return Limits(velocity=mul(self.velocity), acceleration=mul(self.acceleration), torque=mul(self.torque),
                      v_max=None if self.v_max is None else self.v_max * factor, safety=self.safety)


class _HermitePath:
    """A geometric path for toppra: the quintic Hermite interpolant of theta, theta', theta'' at
    the grid points (exact there)."""

    def __init__(self, path: NominalPath):
        from scipy.interpolate import BPoly

        y = np.stack([path.theta, path.dtheta, path.ddtheta], axis=1)  # (N, 3, n)
        self._poly = BPoly.from_derivatives(path.s, y)
        self._dof = path.theta.shape[1]
        self._interval = np.array([path.s[0], path.s[-1]])

    def __call__(self, ss, order=0):
        return self._poly(ss, nu=order) if order else self._poly(ss)

    @property
    def dof(self):
        return self._dof

    @property
    def path_interval(self):
        return self._interval

    def eval(self, ss):
        return self(ss, 0)

    def evald(self, ss):
        return self(ss, 1)

    def evaldd(self, ss):
        return self(ss, 2)


def check_at_rest(model: AbstractArm, path: NominalPath, limits: Limits, names=None) -> None:
    """Raises TimeOptimalError where the arm cannot even hold still on the path within its
    (scaled) torque limits: the first grid point and joint where |D(theta(s))| > the limit."""
    if limits.torque is None:
        return
    _, _, c = torque_coefficients(model, path)
    bound = limits.safety * np.asarray(limits.torque)
    over = np.abs(c) > bound
    if over.any():
        i, j = np.argwhere(over)[0]
        name = names[j] if names else f"joint {j + 1}"
        raise TimeOptimalError(
            "torque_limit", f"infeasible: at s = {path.s[i]:.6g} m the path cannot be held at rest within the torque "
                            f"limits: {name} needs |{c[i, j]:.6g}| against gravity, its limit is {bound[j]:.6g}"
                            + (f" ({limits.torque[j]:.6g} x safety {limits.safety:g})" if limits.safety != 1 else ""))


def plan(model: AbstractArm, path: NominalPath, limits: Limits, *, tolerance=1e-6, names=None) -> TimeOptimal:
    """The time-optimal s_d along `path` under `limits` (scaled by the safety factor) by TOPP-RA
    (toppra, its Seidel solver, interpolation discretization), at rest at both ends."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    # toppra logs a failure as a warning to stderr; our error says it in one line instead (no handler added)
    logging.getLogger(toppra.__name__).setLevel(logging.CRITICAL)
    n, k = path.theta.shape[1], limits.safety
    if limits.acceleration is None and limits.torque is None:
        raise TimeOptimalError("acceleration_limit", "a time-optimal plan needs acceleration or torque limits (with "
                                                     "velocity limits alone the path speed would jump)")
    check_at_rest(model, path, limits, names)
    scheme = constraint.DiscretizationType.Interpolation
    constraints = []
    vel = np.full(n, np.inf) if limits.velocity is None else k * np.asarray(limits.velocity, dtype=float)
    if limits.velocity is not None or limits.v_max is not None:
        constraints.append(_VelocityConstraint(vel, None if limits.v_max is None else k * limits.v_max))
    if limits.acceleration is not None:
        acc = k * np.asarray(limits.acceleration, dtype=float)
        constraints.append(constraint.JointAccelerationConstraint(np.stack([-acc, acc], axis=1), scheme))
    if limits.torque is not None:
        tau = k * np.asarray(limits.torque, dtype=float)
        inverse = eqx.filter_jit(lambda m, q, qd, qdd: m.reference_torque(q, qd, qd, qdd))
        inv_dyn = lambda q, qd, qdd: np.asarray(inverse(model, q, qd, qdd))  # noqa: E731
        constraints.append(constraint.JointTorqueConstraint(inv_dyn, np.stack([-tau, tau], axis=1), np.zeros(n), scheme))
    solver = algo.TOPPRA(constraints, _HermitePath(path), gridpoints=np.asarray(path.s), solver_wrapper="seidel")
    _, sd, _, K = solver.compute_parameterization(0.0, 0.0, return_data=True)
    if sd is None or not np.all(np.isfinite(sd)):
        empty = np.flatnonzero(~np.isfinite(K[:, 1]) | (K[:, 1] < K[:, 0]) | np.isnan(K).any(axis=1)) if K is not None else []
        where = f" at s = {path.s[empty[-1]]:.6g} m" if len(empty) else ""
        raise TimeOptimalError("torque_limit", f"infeasible: TOPP-RA found no parametrization from rest to rest{where} "
                                               "within the limits")
    x = np.asarray(sd, dtype=float) ** 2
    x[0] = x[-1] = 0.0
    kind, joint = active_constraints(model, path, limits, x)
    curves = limit_curves(model, path, limits)
    inf = np.full(n, np.inf)
    f = lambda v: inf if v is None else np.asarray(v, dtype=float)  # noqa: E731
    return TimeOptimal.from_grid(path.s, x, tolerance=tolerance, active_kind=kind, active_joint=joint,
                                 velocity_limit=f(limits.velocity), acceleration_limit=f(limits.acceleration),
                                 torque_limit=f(limits.torque), v_max=np.inf if limits.v_max is None else limits.v_max,
                                 safety=limits.safety, limit_curves=curves)


def limit_curves(model: AbstractArm, path: NominalPath, limits: Limits) -> np.ndarray:
    """The largest s' each kind of (scaled) limit allows alone at each grid point, (4, N+1) in the
    order velocity, acceleration, torque, path speed (inf: unconstrained): the joint velocities'
    in closed form, the acceleration's and torque's by bisection on x = s'^2 for the largest x with
    some s'' meeting every joint's bound (the maximum velocity curve of that kind), for the figure."""
    k = limits.safety
    d1 = np.abs(path.dtheta)
    out = np.full((4, len(path.s)), np.inf)
    if limits.velocity is not None:
        with np.errstate(divide="ignore"):
            out[0] = np.min(np.where(d1 > 0, k * np.asarray(limits.velocity) / np.where(d1 > 0, d1, 1), np.inf), axis=1)
    rows = []
    if limits.acceleration is not None:
        rows.append((path.dtheta, path.ddtheta, np.zeros_like(d1), k * np.broadcast_to(limits.acceleration, d1.shape)))
    if limits.torque is not None:
        rows.append((*torque_coefficients(model, path), k * np.broadcast_to(limits.torque, d1.shape)))
    for which, (a, b, c, h) in zip([1 if limits.acceleration is not None else 2, 2], rows):
        def feasible(x):
            lo_r, hi_r = -h - c - b * x[:, None], h - c - b * x[:, None]
            tiny = np.abs(a) < 1e-12
            with np.errstate(divide="ignore", invalid="ignore"):
                lo = np.where(tiny, -np.inf, np.where(a > 0, lo_r / a, hi_r / a))
                hi = np.where(tiny, np.inf, np.where(a > 0, hi_r / a, lo_r / a))
            ok = np.all(~tiny | ((lo_r <= 0) & (hi_r >= 0)), axis=1)
            return ok & (lo.max(axis=1) <= hi.min(axis=1))

        lo_x, hi_x = np.zeros(len(path.s)), np.full(len(path.s), 1e8)
        for _ in range(100):
            mid = 0.5 * (lo_x + hi_x)
            good = feasible(mid)
            lo_x, hi_x = np.where(good, mid, lo_x), np.where(good, hi_x, mid)
        out[which] = np.where(feasible(np.full(len(path.s), 1e8)), np.inf, np.sqrt(lo_x))
    if limits.v_max is not None:
        out[3] = k * limits.v_max
    return out


def active_constraints(model: AbstractArm, path: NominalPath, limits: Limits, x):
    """(kind, joint) per grid interval: the constraint with the largest fraction of its scaled
    limit at either end of the interval, with the interval's s'' - `CONSTRAINT_KINDS` codes,
    "none" where no fraction reaches ACTIVE_FRACTION."""
    F = np.maximum(*(constraint_fractions(model, path, limits, x, end) for end in (0, 1)))  # (kinds, N, n)
    N, n = F.shape[1], F.shape[2]
    flat = F.transpose(1, 0, 2).reshape(N, -1)
    best = np.argmax(flat, axis=1)
    kind, joint = best // n, best % n
    none = flat[np.arange(N), best] < ACTIVE_FRACTION
    return np.where(none, 0, kind), np.where(none, 0, joint)


def constraint_fractions(model: AbstractArm, path: NominalPath, limits: Limits, x, end: int = 0):
    """|each constrained quantity| / its scaled limit on each grid interval, at its start (end = 0)
    or its end (1), with the interval's constant s'': shape (kinds, N, n) in `CONSTRAINT_KINDS`
    order (the path speed in joint 0's column)."""
    x = np.asarray(x, dtype=float)
    u = (x[1:] - x[:-1]) / (2 * np.diff(path.s))
    N = len(u)
    at = np.arange(N) + end
    xs, d1, d2 = x[at], path.dtheta[at], path.ddtheta[at]
    n, k = d1.shape[1], limits.safety
    inf = np.full(n, np.inf)
    vel = inf if limits.velocity is None else k * np.asarray(limits.velocity)
    acc = inf if limits.acceleration is None else k * np.asarray(limits.acceleration)
    fractions = [np.zeros((N, n)), np.abs(d1) * np.sqrt(xs)[:, None] / vel,
                 np.abs(d1 * u[:, None] + d2 * xs[:, None]) / acc]
    if limits.torque is None:
        fractions.append(np.zeros((N, n)))
    else:
        a, b, c = torque_coefficients(model, path)
        tau = a[at] * u[:, None] + b[at] * xs[:, None] + c[at]
        fractions.append(np.abs(tau) / (k * np.asarray(limits.torque)))
    vm = np.inf if limits.v_max is None else k * limits.v_max
    fractions.append(np.repeat((np.sqrt(xs) / vm)[:, None], n, axis=1) * (np.arange(n) == 0))
    return np.stack(fractions)


class _VelocityConstraint:
    """Joint velocity limits and the path speed v_max as toppra's bound on x = s'^2 at each grid
    point: x <= min_j (v_j / |theta'_j|)^2 and x <= v_max^2 (built on toppra's JointVelocityConstraint)."""

    def __new__(cls, vel, v_max):
        import toppra.constraint as constraint

        class Velocity(constraint.JointVelocityConstraint):
            def compute_constraint_params(self, path, gridpoints):
                d1 = np.abs(path(gridpoints, 1))
                with np.errstate(divide="ignore"):
                    per_joint = np.where(d1 > 0, (vel / np.where(d1 > 0, d1, 1.0)) ** 2, np.inf)
                upper = np.min(per_joint, axis=1)
                if v_max is not None:
                    upper = np.minimum(upper, v_max**2)
                upper = np.minimum(upper, 1e12)  # toppra wants finite bounds
                xbound = np.stack([np.zeros_like(upper), upper], axis=1)
                return None, None, None, None, None, None, xbound

        return Velocity(np.where(np.isfinite(vel), vel, 1e12))


def time_optimal_reference(kinematic, model: AbstractArm, theta0, u0, s0, s1, limits: Limits, *, points: int = 400,
                           tolerance=1e-6, names=None) -> tuple[Reference, NominalPath]:
    """The kinematic controller's reference with the time-optimal s_d from s0 to s1, and the
    nominal path it was planned on."""
    path = nominal_path(kinematic, model, theta0, u0, s0, s1, points)
    s_d = plan(model, path, limits, tolerance=tolerance, names=names)
    return dataclasses.replace(kinematic.reference, s_d=s_d), path
