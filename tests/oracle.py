"""An independent reference implementation of the closed loop, for tests only.

Plain NumPy + SymPy + SciPy, written from the paper (Mazur, Plaskonka, Kaczmarek
2015), and deliberately importing nothing from `pathfollow`:

- the path is three SymPy expressions in u; r', r'', r''' are derived symbolically and
  lambdified; the Frenet frame, kappa and tau use the reparametrisation-invariant formulas with
  every norm written as sqrt(sum(v*v)) so that everything is complex-analytic;
- the RTR arm of section 5 (variant "physical": M23 = m3 l3 cos(theta3)/2, C23 = -theta3' m3 l3
  sin(theta3)/2; variant "paper": both as printed in (41), with the extra factor l2);
- the kinematic law (36) with the consistent matrix Pbar (regular on the path);
- theta''_ref by complex-step differentiation of theta'_ref(t, theta, s, u) in the direction
  (1, theta', s', u') - no finite differences, no automatic differentiation;
- the dynamic law (37), the plant (1), s' = (T, J theta')/(1 - kappa q2), u' = s'/|r'(u)|;
- scipy's DOP853 at rtol = atol = 1e-12.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

U, TT = sp.symbols("u t", real=True)
H = 1e-30  # complex step


def _cross(a, b):
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _norm(v):
    return np.sqrt(np.sum(v * v))  # analytic: no abs, no conj


def _lambdify_scalar(expr, var):
    f = sp.lambdify(var, expr, modules="numpy")
    return lambda x: f(x) + 0 * x  # constants broadcast, dtype follows x


class SympyCurve:
    """r(u) = (x, y, z) from three SymPy expressions in `u`, with r', r'', r''' symbolic."""

    def __init__(self, x, y, z):
        exprs = [sp.sympify(e) for e in (x, y, z)]
        derivs = [exprs]
        for _ in range(3):
            derivs.append([sp.diff(e, U) for e in derivs[-1]])
        self._f = [[_lambdify_scalar(e, U) for e in d] for d in derivs]

    def derivatives(self, u):
        return [np.array([f(u) for f in d]) for d in self._f]

    def frame(self, u):
        """(r, T, N, B, kappa, tau, speed) at u; complex u allowed."""
        r, d1, d2, d3 = self.derivatives(u)
        speed = _norm(d1)
        T = d1 / speed
        c = _cross(d1, d2)
        cn = _norm(c)
        B = c / cn
        N = _cross(B, T)
        kappa = cn / speed**3
        tau = np.sum(c * d3) / cn**2
        return r, T, N, B, kappa, tau, speed


@dataclasses.dataclass
class RTRArm:
    """The paper's RTR arm (section 5)."""

    variant: str = "physical"
    l2: float = 0.9
    l3: float = 1.0
    m2: float = 20.0
    m3: float = 20.0
    g: float = 9.81

    def __post_init__(self):
        assert self.variant in ("physical", "paper"), self.variant

    def fk(self, th):
        rho = self.l3 * np.cos(th[2]) + self.l2
        return np.array([np.cos(th[0]) * rho, np.sin(th[0]) * rho, self.l3 * np.sin(th[2]) + th[1]])

    def jac(self, th):
        l2, l3 = self.l2, self.l3
        s1, c1, s3, c3 = np.sin(th[0]), np.cos(th[0]), np.sin(th[2]), np.cos(th[2])
        rho = l3 * c3 + l2
        zero, one = 0 * s1, 0 * s1 + 1
        return np.array(
            [
                [-s1 * rho, zero, -c1 * s3 * l3],
                [c1 * rho, zero, -s1 * s3 * l3],
                [zero, one, c3 * l3],
            ]
        )

    @property
    def k23(self):
        k = 0.5 * self.m3 * self.l3
        return k * self.l2 if self.variant == "paper" else k

    def mass(self, th):
        m2, m3, l2, l3 = self.m2, self.m3, self.l2, self.l3
        c3 = np.cos(th[2])
        z = 0 * c3
        M11 = m2 * l2**2 / 3 + m3 * (l2**2 + l3**2 * c3**2 / 3 + l2 * l3 * c3)
        M23 = self.k23 * c3
        return np.array([[M11, z, z], [z, z + m2 + m3, M23], [z, M23, z + m3 * l3**2 / 3]])

    def coriolis(self, th, dth):
        m3, l2, l3 = self.m3, self.l2, self.l3
        s3, c3 = np.sin(th[2]), np.cos(th[2])
        a = 0.5 * m3 * l2 * l3 * s3 + m3 * l3**2 * s3 * c3 / 3
        z = 0 * s3
        return np.array(
            [
                [-dth[2] * a, z, -dth[0] * a],
                [z, z, -dth[2] * self.k23 * s3],
                [dth[0] * a, z, z],
            ]
        )

    def gravity(self, th):
        c3 = np.cos(th[2])
        return np.array([0 * c3, 0 * c3 + (self.m2 + self.m3) * self.g, 0.5 * self.g * self.m3 * self.l3 * c3])

    def ik(self, p):
        """Closed-form inverse kinematics, elbow up (theta3 in (0, pi))."""
        x, y, z = (float(v) for v in p)
        c3 = (np.hypot(x, y) - self.l2) / self.l3
        assert -1 < c3 < 1, f"unreachable start point {p}"
        t3 = np.arccos(c3)
        return np.array([np.arctan2(y, x), z - self.l3 * np.sin(t3), t3])


class Oracle:
    """The closed loop: plant `arm`, controller model `model` (defaults to the plant)."""

    def __init__(self, curve: SympyCurve, arm: RTRArm, s_d, kp, kd, q2d=0.0, q3d=0.0, model=None):
        self.curve, self.arm = curve, arm
        self.model = arm if model is None else model
        sd = sp.sympify(s_d)
        self._sd = _lambdify_scalar(sd, TT)
        self._dsd = _lambdify_scalar(sp.diff(sd, TT), TT)
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (3,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (3,)).copy()
        self.q2d, self.q3d = float(q2d), float(q3d)

    def offsets(self, th, u):
        r, T, N, B, kappa, tau, speed = self.curve.frame(u)
        d = self.arm.fk(th) - r
        return np.sum(T * d), np.sum(N * d), np.sum(B * d)

    def theta_dot_ref(self, t, th, s, u):
        """(Pbar J)^-1 (xi'_d - K_p e_xi); analytic in all arguments (complex allowed)."""
        r, T, N, B, kappa, tau, speed = self.curve.frame(u)
        d = self.arm.fk(th) - r
        q2, q3 = np.sum(N * d), np.sum(B * d)
        e = np.array([s - self._sd(t), q2 - self.q2d, q3 - self.q3d])
        v = np.array([self._dsd(t), 0 * t, 0 * t]) - self.kp * e
        a = 1 / (1 - kappa * q2)
        Pbar = np.array([a * T, N + tau * q3 * a * T, B - tau * q2 * a * T])
        return np.linalg.solve(Pbar @ self.arm.jac(th), v)

    def path_rates(self, th, dth, u):
        r, T, N, B, kappa, tau, speed = self.curve.frame(u)
        q2 = np.sum(N * (self.arm.fk(th) - r))
        ds = np.sum(T * (self.arm.jac(th) @ dth)) / (1 - kappa * q2)
        return ds, ds / speed

    def reference(self, t, th, dth, s, u):
        """(theta'_ref, theta''_ref): complex step in the direction (1, theta', s', u')."""
        ds, du = self.path_rates(th, dth, u)
        z = self.theta_dot_ref(t + 1j * H, th + 1j * H * dth, s + 1j * H * ds, u + 1j * H * du)
        return z.real, z.imag / H, ds, du

    def control(self, t, y):
        """(torque u of (37), s', u') at time t and state y = (theta, theta', s, u)."""
        th, dth, s, u = y[0:3], y[3:6], y[6], y[7]
        ref, dref, ds, du = self.reference(t, th, dth, s, u)
        m = self.model
        torque = m.mass(th) @ dref + m.coriolis(th, dth) @ ref + m.gravity(th) - self.kd * (dth - ref)
        return torque, ds, du

    def rhs(self, t, y):
        th, dth = y[0:3], y[3:6]
        torque, ds, du = self.control(t, y)
        a = self.arm
        ddth = np.linalg.solve(a.mass(th), torque - a.coriolis(th, dth) @ dth - a.gravity(th))
        return np.concatenate([dth, ddth, [ds, du]])

    def initial_state(self, offset, u0=0.0):
        """End-effector at r(u0) + q2 N + q3 B, theta' = 0, s = 0, u = u0."""
        r, T, N, B, kappa, tau, speed = self.curve.frame(float(u0))
        p = r + offset[0] * N + offset[1] * B
        return np.concatenate([self.arm.ik(p), np.zeros(3), [0.0, float(u0)]])

    def errors(self, t, y):
        """e_s, e_2, e_3 along a sampled solution (columns of y)."""
        e = np.empty((3, len(t)))
        for k, tk in enumerate(t):
            _, q2, q3 = self.offsets(y[0:3, k], y[7, k])
            e[:, k] = (y[6, k] - self._sd(tk), q2 - self.q2d, q3 - self.q3d)
        return e

    def simulate(self, y0, t_end, t_eval, rtol=1e-12, atol=1e-12):
        sol = solve_ivp(
            self.rhs, (0.0, float(t_end)), np.asarray(y0, dtype=float), method="DOP853",
            rtol=rtol, atol=atol, t_eval=np.asarray(t_eval, dtype=float),
        )
        assert sol.success, sol.message
        e = self.errors(sol.t, sol.y)
        torque = np.array([self.control(tk, sol.y[:, k])[0] for k, tk in enumerate(sol.t)])
        return dict(
            t=sol.t, e_s=e[0], e_2=e[1], e_3=e[2], theta=sol.y[0:3].T, dtheta=sol.y[3:6].T,
            torque=torque, y=sol.y.T, nfev=sol.nfev,
        )


def rtr_lagrangian(l2=0.9, l3=1.0, m2=20.0, m3=20.0, g=9.81):
    """M, C (Christoffel symbols) and D of the RTR's homogeneous sticks, derived with SymPy.

    Stick 2 from (0, 0, theta2) to (l2 c1, l2 s1, theta2), stick 3 from there to p; a stick's
    kinetic energy is (m/6)(|va|^2 + va.vb + |vb|^2) from its end-point velocities."""
    th = sp.symbols("th1:4", real=True)
    dth = sp.symbols("dth1:4", real=True)
    t1, t2, t3 = th
    a2 = sp.Matrix([0, 0, t2])
    b2 = sp.Matrix([l2 * sp.cos(t1), l2 * sp.sin(t1), t2])
    b3 = sp.Matrix([sp.cos(t1) * (l3 * sp.cos(t3) + l2), sp.sin(t1) * (l3 * sp.cos(t3) + l2), l3 * sp.sin(t3) + t2])

    def vel(x):
        return x.jacobian(sp.Matrix(th)) * sp.Matrix(dth)

    def stick(m, va, vb):
        return sp.Rational(1, 6) * m * (va.dot(va) + va.dot(vb) + vb.dot(vb))

    K = stick(m2, vel(a2), vel(b2)) + stick(m3, vel(b2), vel(b3))
    V = g * (m2 * (a2[2] + b2[2]) / 2 + m3 * (b2[2] + b3[2]) / 2)
    M = sp.simplify(sp.hessian(K, dth))
    C = sp.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            C[i, j] = sp.simplify(
                sum(
                    sp.Rational(1, 2) * (sp.diff(M[i, j], th[k]) + sp.diff(M[i, k], th[j]) - sp.diff(M[j, k], th[i])) * dth[k]
                    for k in range(3)
                )
            )
    D = sp.Matrix([sp.diff(V, x) for x in th])
    fM = sp.lambdify([th], M, "numpy")
    fC = sp.lambdify([th, dth], C, "numpy")
    fD = sp.lambdify([th], D, "numpy")
    return (lambda q: np.array(fM(q), dtype=float)), (lambda q, dq: np.array(fC(q, dq), dtype=float)), (
        lambda q: np.array(fD(q), dtype=float).ravel()
    )
