"""The panda-helix closed loop written by hand in plain Python + NumPy + Pinocchio + SciPy: the
program a user would write instead of pathfollow (issue 21's anchor, timed by bench/arm.py).

    .venv/bin/python bench/pinocchio_closed_loop.py [--set key=value ...]   # solve, time, check

The same loop as bench/native/panda_closed_loop.c (the native floor) and pathfollow's
`ClosedLoop` of src/pathfollow/scenario/bundled/panda-helix.toml, with Pinocchio for the arm:

- arm: example-robot-data's panda.urdf (`pin.buildModelFromUrdf`), the two finger joints locked at
  0 m (`pin.buildReducedModel`: their bodies carried by link 7), the tool point 0.1034 m along
  panda_hand's z (between the fingertips, the URDF's panda_hand_tcp), as `pathfollow.robots.panda()`;
  p, J (LOCAL_WORLD_ALIGNED, position rows) and J' = dJ/dt by `pin.computeJointJacobiansTimeVariation`;
- path: the helix r(u) = (cx + a cos u, cy + a sin u, cz + b u) of the scenario's [path] x, y, z,
  its Frenet frame from r', r'', r''' (T = r'/|r'|, B = r' x r''/|r' x r''|, N = B x T,
  kappa = |r' x r''|/|r'|^3, tau = (r' x r'').r'''/|r' x r''|^2);
- kinematic law (36), consistent form, redundant: A = Pbar J (3 x 7),
  theta'_ref = z + A^T (A A^T + lambda^2 I)^-1 (v - A z), v = xi'_d - K_p (xi - xi_d),
  lambda^2 = damping^2 clip(1 - max(sigma_min^2, 0)/threshold^2, 0, 1)^2 (the damped pseudo-inverse),
  z = -gain (theta - c)/h^2 (away from the joint limits: c, h the middle and half-width of each range);
- theta''_ref: the derivative of theta'_ref(t, theta, s, u) along the motion (1, theta', s', u'), by one
  complex step of size 1e-30 (exact to rounding, as the C): theta'_ref is analytic in t, s, u and in
  (p, J); the arm's part enters as p + i h J theta' and J + i h J' (first order in h is exact in double),
  so Pinocchio is called on real numbers only; sigma_min^2's derivative is v^T Im(A A^T) v;
- dynamic law (37): u = M theta''_ref + C(theta, theta') theta'_ref + D - K_d (theta' - theta'_ref),
  M by `pin.crba`, C by `pin.computeCoriolisMatrix` (the Christoffel C: C(theta, a) b is symmetric in a, b),
  D by `pin.computeGeneralizedGravity`;
- plant (1): theta'' = M^-1 (u - C theta' - D) by `pin.aba`; s' = (T, J theta')/(1 - kappa q2), u' = s'/|r'(u)|;
- start: the tool at r(u_s) + q2 N(u_s) + q3 B(u_s) (the scenario's [initial] offset), at rest, theta by
  damped least squares from the SRDF's home posture (60 damped steps with a line search, then 3 Gauss-Newton
  steps: the same iteration as pathfollow's `robots.damped_least_squares`, written here with Pinocchio);
- integrated by `scipy.integrate.solve_ivp(method="DOP853")` with the scenario's rtol, atol (1e-10),
  sampled on its output grid.

Every number is the scenario file's (read by `pathfollow.scenario.load_scenario`: TOML and defaults
only; no JAX code of pathfollow's is called to build or evaluate this loop). State
y = (theta[7], theta'[7], s, u). `check` compares theta(t) and e(t) with pathfollow's `simulate`.

bench/controller_step.py's anchors of the controller's step use the same `Loop` for more arms and
laws: the paper's RTR (`rtr_model`, built with Pinocchio's own API), where the task is square and
(36) is the exact solve theta'_ref = A^-1 v; the helix (42) in its arc length (`Numbers.u_scale`);
and the 6-D task (`Loop.orientation`): the rows J_omega theta' = omega_ref,
omega_ref = R_e omega_d - ko log(R_e)^vee, R_e = R (Q R_t)^T, omega_d = s'_c (tau T + kappa B) - the
orientation part of (36) as pathfollow's control/_orientation.py writes it.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from helix_fit import helix_of
from scipy.integrate import solve_ivp

SCENARIO = "panda-helix"
H = 1e-30  # complex step
AGREE = 1e-8  # theta [rad] and e [m] against pathfollow's simulate, on the output grid
URDF = "panda_description/urdf/panda.urdf"  # under example-robot-data's robots/ folder
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")  # locked closed (0 m)
TOOL_OFFSET = (0.0, 0.0, 0.1034)  # from panda_hand to the point between the fingertips
HOME = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)  # the SRDF's "default"


@dataclass(frozen=True)
class Numbers:
    """What the loop reads from the scenario file."""

    kp: np.ndarray  # K_p, 3
    kd: np.ndarray  # K_d, 7
    gain: float  # the null-space objective's gain
    rate: float  # s_d = rate t
    q2d: float
    q3d: float
    threshold: float  # the damped pseudo-inverse
    max_damping: float
    helix: tuple  # cx, cy, cz, a, b
    s0: float
    u0: float
    offset: tuple  # q2, q3 at the start
    t_end: float
    output_dt: float
    rtol: float
    atol: float
    u_scale: float = 1.0  # the curve parameter per radian of the helix: 1 in its angle, sqrt(a^2 + b^2) in arc length


def _helix(path) -> tuple:
    """(cx, cy, cz, a, b) of the path's three expressions of u, evaluated on the host with the
    scenario's own parser (`Formula.numpy`, no JAX) and read off as a helix (`helix_fit`)."""
    from pathfollow.scenario import parse_expression

    formulas = [parse_expression(e, "u") for e in (path.x, path.y, path.z)]
    return helix_of(lambda u: np.array([float(f.numpy(u)) for f in formulas]), "this loop")


def numbers(overrides=()) -> Numbers:
    """The scenario's numbers (panda-helix with `--set` overrides), and a refusal of anything this
    hand-written loop does not model."""
    from pathfollow.scenario import load_scenario  # TOML + schema defaults; no JAX

    sc, _ = load_scenario(SCENARIO, list(overrides))
    c, ref, path, ini, sim = sc.controller, sc.reference, sc.path, sc.initial, sc.simulation
    wanted = [(sc.robot.model, "panda"), (path.type, "parametric"), (path.frame, "frenet"), (c.formulation, "consistent"),
              (c.law, "computed"), (c.nullspace, "joint-limits"), (ref.s_d, "linear"), (ini.theta, None), (ini.dtheta, None),
              (ini.seed, None), (c.adapt, None), (c.model_variant, None)]
    for got, want in wanted:
        if got != want:
            raise ValueError(f"the hand-written loop models {want!r} here, the scenario has {got!r}")
    for section in ("plant", "control", "task"):  # the rigid-body plant as the model, continuous control, position task
        if getattr(sc, section) != type(getattr(sc, section))():
            raise ValueError(f"the hand-written loop models the default [{section}] only")
    return Numbers(kp=np.broadcast_to(np.asarray(c.kp, dtype=float), 3).copy(),
                   kd=np.broadcast_to(np.asarray(c.kd, dtype=float), 7).copy(), gain=float(c.nullspace_gain),
                   rate=float(ref.rate), q2d=float(ref.q2d), q3d=float(ref.q3d), threshold=float(c.damping_threshold),
                   max_damping=float(c.damping), helix=_helix(path), s0=float(ini.s0), u0=float(path.u0),
                   offset=tuple(float(x) for x in ini.offset), t_end=float(sim.t_end), output_dt=float(sim.output_dt),
                   rtol=float(sim.rtol), atol=float(sim.atol))


def panda_model():
    """(model, data, tool frame id): the Panda as pathfollow loads it, in Pinocchio."""
    from pathfollow.robots import example_robot_data_file  # the URDF's path in the installed package

    full = pin.buildModelFromUrdf(str(example_robot_data_file(URDF)))
    model = pin.buildReducedModel(full, [full.getJointId(n) for n in FINGERS], pin.neutral(full))
    hand = model.getFrameId("panda_hand")
    placement = model.frames[hand].placement * pin.SE3(np.eye(3), np.array(TOOL_OFFSET))
    tool = model.addFrame(pin.Frame("tool", model.frames[hand].parentJoint, hand, placement, pin.FrameType.OP_FRAME))
    return model, model.createData(), tool


def rtr_model(l2: float, l3: float, m2: float, m3: float, g: float):
    """(model, data, tool frame id): the paper's RTR (section 5, Fig. 4) built with Pinocchio's own
    API from its kinematic and inertial parameters - the numbers pathfollow's `robots.RTR` uses
    (PAPER_RTR, or the scenario's [robot] l2 l3 m2 m3 g), shared; M, C, D are Pinocchio's, computed
    independently of RTR's closed form (its physical variant, robots/models/rtr.xml's frames):
    theta1 a rotation about the vertical z, theta2 a translation along it (link 2's body: a
    homogeneous thin stick of mass m2 from the axis along x to the elbow at l2), theta3 a rotation
    about -y at the elbow (link 3: a thin stick of mass m3 along x to the tool point at l3); a thin
    stick's inertia about its centre is m l^2 / 12 across it, none along it; gravity g along -z."""
    model = pin.Model()
    model.name = "rtr"
    model.gravity = pin.Motion(np.array([0.0, 0.0, -g]), np.zeros(3))
    column = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "theta1")
    lift = model.addJoint(column, pin.JointModelPZ(), pin.SE3.Identity(), "theta2")
    elbow = model.addJoint(lift, pin.JointModelRevoluteUnaligned(np.array([0.0, -1.0, 0.0])),
                           pin.SE3(np.eye(3), np.array([l2, 0.0, 0.0])), "theta3")
    for joint, m, length in ((lift, m2, l2), (elbow, m3, l3)):
        inertia = pin.Inertia(m, np.array([0.5 * length, 0.0, 0.0]), np.diag([0.0, 1.0, 1.0]) * m * length**2 / 12)
        model.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
    tool = model.addFrame(pin.Frame("tool", elbow, pin.SE3(np.eye(3), np.array([l3, 0.0, 0.0])), pin.FrameType.OP_FRAME))
    return model, model.createData(), tool


class Loop:
    """The closed loop's right-hand side `rhs(t, y)` and its start `y0()` for the given numbers.
    `orientation`: None (the 3-D position task) or (R_t, ko) of the 6-D task (`theta_dot_ref`)."""

    def __init__(self, n: Numbers):
        self.n = n
        self.model, self.data, self.tool = panda_model()
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        self.centre, self.half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        self.lo, self.hi = lo, hi
        self.nj = self.model.nv
        self.lower = np.tril_indices(self.nj, -1)
        self.nfev = 0
        self.orientation = None

    # -- the path ---------------------------------------------------------------------------------
    def frame(self, u):
        """r, T, N, B, kappa, tau, |r'| of the helix at u (complex u allowed; u / u_scale its angle)."""
        cx, cy, cz, a, b = self.n.helix
        scale = self.n.u_scale
        u = u / scale if scale != 1.0 else u
        su, cu = np.sin(u), np.cos(u)
        r = np.array([cx + a * cu, cy + a * su, cz + b * u])
        d1 = np.array([-a * su, a * cu, b + 0 * u])
        d2 = np.array([-a * cu, -a * su, 0 * u])
        d3 = np.array([a * su, -a * cu, 0 * u])
        speed = np.sqrt(d1 @ d1)
        T = d1 / speed
        c = cross(d1, d2)
        cc = c @ c
        cn = np.sqrt(cc)
        B = c / cn
        N = cross(B, T)
        return r, T, N, B, cn / speed**3, (c @ d3) / cc, (speed / scale if scale != 1.0 else speed)

    # -- the arm ----------------------------------------------------------------------------------
    def kinematics(self, th, dth, rows=3):
        """(p, J, J') of the tool point: position, position Jacobian, its time derivative; rows = 6:
        the angular rows J_omega (LOCAL_WORLD_ALIGNED: the angular velocity in base axes) below them."""
        m, d = self.model, self.data
        pin.computeJointJacobiansTimeVariation(m, d, th, dth)  # forward kinematics, J and dJ/dt of the joints
        pin.updateFramePlacement(m, d, self.tool)
        J = pin.getFrameJacobian(m, d, self.tool, pin.LOCAL_WORLD_ALIGNED)[:rows].copy()
        dJ = pin.getFrameJacobianTimeVariation(m, d, self.tool, pin.LOCAL_WORLD_ALIGNED)[:rows].copy()
        return d.oMf[self.tool].translation.copy(), J, dJ

    def rotation(self):
        """R of the tool frame in the base frame, at the last `kinematics`' joints."""
        return self.data.oMf[self.tool].rotation.copy()

    def fk(self, th):
        pin.framesForwardKinematics(self.model, self.data, th)
        return self.data.oMf[self.tool].translation.copy()

    def jacobian(self, th):
        return pin.computeFrameJacobian(self.model, self.data, th, self.tool, pin.LOCAL_WORLD_ALIGNED)[:3].copy()

    # -- law (36) ---------------------------------------------------------------------------------
    def damping(self, G):
        """lambda^2 of the damped pseudo-inverse for G = A A^T (complex: its derivative in Im)."""
        n = self.n
        Gr = G.real
        k = len(Gr) - 1  # sigma_min^2 >= det / (trace / k)^k (the other k eigenvalues at most the trace's share)
        if k**k * np.linalg.det(Gr) / np.trace(Gr) ** k >= n.threshold**2:  # a lower bound of sigma_min^2: no damping
            return 0.0
        w, V = np.linalg.eigh(Gr)
        x = 1.0 - max(w[0], 0.0) / n.threshold**2
        if x <= 0.0:
            return 0.0
        if x >= 1.0:
            return n.max_damping**2
        v = V[:, 0]
        lam = w[0] + 1j * (v @ G.imag @ v)  # the smallest eigenvalue's derivative: v^T G' v
        return n.max_damping**2 * (1.0 - lam / n.threshold**2) ** 2

    def theta_dot_ref(self, t, th, s, u, p, J, R=None):
        """(36), consistent form with the null space; analytic in all arguments (complex steps go through).
        With `orientation` (R_t, ko), J has the angular rows J_omega below the linear ones, R is the tool's
        rotation, and the task gains the rows J_omega theta' = omega_ref = R_e omega_d - ko log(R_e)^vee,
        R_e = R R_d^T, R_d = [T N B] R_t, omega_d = s'_c (tau T + kappa B) (the Frenet frame's Darboux
        vector at the commanded path rate s'_c = v[0]). A square task (n joints, n rows): A^-1 v."""
        n = self.n
        r, T, N, B, kappa, tau, _ = self.frame(u)
        d = p - r
        q2, q3 = N @ d, B @ d
        e = np.array([s - n.rate * t, q2 - n.q2d, q3 - n.q3d])
        v = np.array([n.rate + 0 * t, 0 * t, 0 * t]) - n.kp * e
        a = 1.0 / (1.0 - kappa * q2)
        A = np.array([a * T, N + tau * q3 * a * T, B - tau * q2 * a * T]) @ J[:3]
        if self.orientation is not None:
            R_t, ko = self.orientation
            R_e = R @ (np.stack([T, N, B], axis=1) @ R_t).T
            omega_ref = R_e @ (v[0] * (tau * T + kappa * B)) - ko * so3_log(R_e)
            A, v = np.concatenate([A, J[3:]]), np.concatenate([v, omega_ref])
        if len(A) == self.nj:
            return np.linalg.solve(A, v)
        G = A @ A.T
        z = -n.gain * (th - self.centre) / self.half**2
        return z + A.T @ np.linalg.solve(G + self.damping(G) * np.eye(len(G)), v - A @ z)

    # -- the vector field -------------------------------------------------------------------------
    def rhs(self, t, y):
        self.nfev += 1
        nj, n, m, data = self.nj, self.n, self.model, self.data
        th, dth, s, u = y[:nj], y[nj:2 * nj], y[2 * nj], y[2 * nj + 1]
        p, J, dJ = self.kinematics(th, dth)
        r, T, N, B, kappa, _, speed = self.frame(u)
        Jdth = J @ dth
        ds = (T @ Jdth) / (1.0 - kappa * (N @ (p - r)))
        du = ds / speed
        # theta'_ref and theta''_ref by one complex step along (1, theta', s', u')
        z = self.theta_dot_ref(t + 1j * H, th + 1j * H * dth, s + 1j * H * ds, u + 1j * H * du,
                               p + 1j * H * Jdth, J + 1j * H * dJ)
        ref, dref = z.real, z.imag / H
        # law (37), then the plant (1)
        M = pin.crba(m, data, th).copy()  # its upper triangle
        M[self.lower] = M.T[self.lower]
        C = pin.computeCoriolisMatrix(m, data, th, dth)
        D = pin.computeGeneralizedGravity(m, data, th)
        torque = M @ dref + C @ ref + D - n.kd * (dth - ref)
        ddth = pin.aba(m, data, th, dth, torque)
        return np.concatenate([dth, ddth, [ds, du]])

    # -- the start --------------------------------------------------------------------------------
    def ik(self, target, seed, iterations=60, damping=1e-3, max_step=0.5):
        """Damped least squares from seed, each step at most max_step on any joint and the best of
        its fractions 1, 1/2, 1/4, 1/8 taken; then 3 Gauss-Newton steps."""
        th = np.array(seed, dtype=float)
        err = lambda x: float(np.sum((target - self.fk(x)) ** 2))  # noqa: E731
        for _ in range(iterations):
            J = self.jacobian(th)
            d = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(3), target - self.fk(th))
            d = d * min(1.0, max_step / max(np.max(np.abs(d)), 1e-300))
            candidates = [th + f * d for f in (1.0, 0.5, 0.25, 0.125)]
            errors = [err(c) for c in candidates]
            best = int(np.argmin(errors))
            if errors[best] < err(th):
                th = candidates[best]
        for _ in range(3):
            J = self.jacobian(th)
            th = th + J.T @ np.linalg.solve(J @ J.T, target - self.fk(th))
        if np.linalg.norm(target - self.fk(th)) > 1e-9 or np.any(th < self.lo) or np.any(th > self.hi):
            raise ValueError("the start is not reachable inside the joint limits")
        return th

    def u_start(self):
        """The curve parameter at arc length s0 from u0 (the helix has constant speed)."""
        *_, a, b = self.n.helix
        return self.n.u0 + self.n.s0 * self.n.u_scale / math.hypot(a, b)

    def y0(self):
        us = self.u_start()
        r, T, N, B, *_ = self.frame(us)
        target = r + self.n.offset[0] * N + self.n.offset[1] * B
        th = self.ik(target, HOME)
        return np.concatenate([th, np.zeros(self.nj), [self.n.s0, us]])

    def errors(self, t, ys):
        """e = (s - s_d, q2 - q2d, q3 - q3d) at each column of ys (states at times t)."""
        out = np.empty((len(t), 3))
        for k, y in enumerate(ys.T):
            r, T, N, B, *_ = self.frame(y[2 * self.nj + 1])
            d = self.fk(y[:self.nj]) - r
            out[k] = (y[2 * self.nj] - self.n.rate * t[k], N @ d - self.n.q2d, B @ d - self.n.q3d)
        return out


def cross(a, b):
    """a x b of two 3-vectors (np.cross costs ten times more on one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def skew(w):
    """[w]x, with [w]x b = w x b."""
    return np.array([[0 * w[0], -w[2], w[1]], [w[2], 0 * w[0], -w[0]], [-w[1], w[0], 0 * w[0]]])


#: asin(x)/x as a series in y = x^2 (9 terms: exact in double for y < 1e-2, where it is used)
ASINC = tuple(math.factorial(2 * k) / (4**k * math.factorial(k) ** 2 * (2 * k + 1)) for k in range(9))


def so3_log(R):
    """phi = log(R)^vee, |phi| <= pi, analytic in R near a rotation (a complex step goes through):
    with c = (tr R - 1)/2 = cos a and v = vee(R) = sin(a) n, phi = a / sin(a) v for c >= 0 (asin(x)/x
    of x^2 = v.v: its series below 1e-2, else atan(x / c) / x); for c < 0 the axis n from the largest
    column of (R + R^T)/2 - c I = (1 - c) n n^T, turned to n.v >= 0, and a = atan(n.v / c) + pi.
    The same branches as pathfollow's control/_orientation.py `so3_log`, written here in NumPy."""
    v = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    if c.real >= 0.0:
        y = v @ v
        if y.real < 1e-2:
            f = 0 * y + ASINC[-1]
            for coefficient in ASINC[-2::-1]:
                f = f * y + coefficient
            return f * v
        x = np.sqrt(y)
        return np.arctan(x / c) / x * v
    S = 0.5 * (R + R.T) - c * np.eye(3)
    col = S[:, int(np.argmax(np.diag(S).real))]
    axis = col / np.sqrt(col @ col)
    axis = -axis if (axis @ v).real < 0.0 else axis
    return (np.arctan((axis @ v) / c) + math.pi) * axis


def output_times(n: Numbers) -> np.ndarray:
    return np.arange(int(round(n.t_end / n.output_dt)) + 1) * n.output_dt


def solve(loop: Loop, y0=None):
    """DOP853 from the start to t_end on the output grid: dict of t, theta, y, e, nfev, wall [s] (the
    solve_ivp call alone)."""
    y0 = loop.y0() if y0 is None else y0
    t_eval = output_times(loop.n)
    loop.nfev = 0
    start = time.perf_counter()
    sol = solve_ivp(loop.rhs, (0.0, loop.n.t_end), y0, method="DOP853", t_eval=t_eval, rtol=loop.n.rtol,
                    atol=loop.n.atol)
    wall = time.perf_counter() - start
    if not sol.success:
        raise RuntimeError(sol.message)
    return dict(t=sol.t, theta=sol.y[:loop.nj].T, y=sol.y, e=loop.errors(sol.t, sol.y), nfev=sol.nfev, wall=wall,
                y0=y0)


def best_solve(loop: Loop, repeats=3):
    """The solve `repeats` times (the start computed once): the last result and the best wall time."""
    y0 = loop.y0()
    runs = [solve(loop, y0) for _ in range(repeats)]
    return runs[-1], min(r["wall"] for r in runs)


def pathfollow_run(overrides=()):
    """pathfollow's simulate of the same scenario: (t, theta, e, theta0, status)."""
    from pathfollow.scenario import build, load_scenario
    from pathfollow.simulation import simulate

    built = build(*load_scenario(SCENARIO, list(overrides)))
    result = simulate(built.loop, built.state0, **built.simulate_kwargs())
    return dict(t=np.asarray(result.t), theta=np.asarray(result.states.plant.theta), e=np.asarray(result.signals.e),
                theta0=np.asarray(built.state0.plant.theta), status=result.status, steps=int(result.stats["num_steps"]))


def compare(ours: dict, theirs: dict) -> dict:
    """max |delta| of theta0, theta(t) and e(t) between the hand-written loop and pathfollow."""
    if theirs["status"] != "done" or theirs["t"].shape != ours["t"].shape or np.max(np.abs(theirs["t"] - ours["t"])) > 1e-12:
        raise AssertionError(f"pathfollow's run ended {theirs['status']} on {theirs['t'].shape} times, ours on "
                             f"{ours['t'].shape}")
    return dict(theta0=float(np.max(np.abs(ours["y0"][:7] - theirs["theta0"]))),
                theta=float(np.max(np.abs(ours["theta"] - theirs["theta"]))),
                e=float(np.max(np.abs(ours["e"] - theirs["e"]))))


def check(overrides=()) -> dict:
    """Solve both and compare (raises AssertionError above AGREE)."""
    ours = solve(Loop(numbers(overrides)))
    diff = compare(ours, pathfollow_run(overrides))
    if not max(diff["theta"], diff["e"]) < AGREE:
        raise AssertionError(f"the Pinocchio + SciPy loop disagrees with pathfollow: {diff} (required < {AGREE:g})")
    return {**diff, "nfev": ours["nfev"], "wall": ours["wall"]}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    loop = Loop(numbers(args.overrides))
    ours, wall = best_solve(loop, args.repeats)
    print(f"Pinocchio {pin.__version__} + SciPy DOP853: {SCENARIO} to t = {loop.n.t_end:g} s in {wall:.2f} s "
          f"(best of {args.repeats}; {ours['nfev']} RHS evaluations, {wall / ours['nfev'] * 1e6:.0f} µs each)")
    diff = compare(ours, pathfollow_run(args.overrides))
    print(f"against pathfollow's simulate: max |Δθ0| = {diff['theta0']:.1e}, max |Δθ(t)| = {diff['theta']:.1e} rad, "
          f"max |Δe(t)| = {diff['e']:.1e} m (required < {AGREE:g})")
    return 0 if max(diff["theta"], diff["e"]) < AGREE else 1


if __name__ == "__main__":
    sys.exit(main())
