"""The paper-linear closed loop written by hand in plain NumPy + SciPy: what a user would write
without pathfollow (the baseline of bench/run.py).

Mazur, Plaskonka, Kaczmarek (2015), section 5: the RTR arm (variant "physical": M23 =
m3 l3 cos(theta3)/2; l2 = 0.9, l3 = 1, m2 = m3 = 20, g = 9.81) follows the helix (42) with
radius = rise = 1 by arc length (kappa = tau = 1/2, closed-form frame), s_d = 0.1 t (43).

- kinematic law (36), consistent form: theta'_ref = (Pbar J)^-1 (xi'_d - K_p e_xi), Pbar rows
  T/(1 - kappa q2), N + tau q3 T/(1 - kappa q2), B - tau q2 T/(1 - kappa q2);
- theta''_ref by complex-step differentiation of theta'_ref along (1, theta', s', u');
- dynamic law (37): u = M theta''_ref + C theta'_ref + D - K_d (theta' - theta'_ref);
- plant (1): theta'' = M^-1 (u - C theta' - D); s' = (T, J theta')/(1 - kappa q2), u' = s'.

State y = (theta, theta', s, u). Start 0.1 m off the path along N(0) and B(0), at rest, elbow up.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from pathfollow.robots import PAPER_RTR  # the paper's numbers, written once

L2, L3, M2, M3, G = (PAPER_RTR[k] for k in ("l2", "l3", "m2", "m3", "g"))
RADIUS, RISE = 1.0, 1.0
C = np.hypot(RADIUS, RISE)
KAPPA, TAU = RADIUS / C**2, RISE / C**2
RATE = 0.1  # s_d = RATE t (43)
H = 1e-30  # complex step


def frame(u):
    """r, T, N, B of the helix (42) at arc length u (complex u allowed)."""
    cu, su = np.cos(u / C), np.sin(u / C)
    r = np.array([RADIUS * cu, RADIUS * su, RISE * u / C])
    T = np.array([-RADIUS * su, RADIUS * cu, RISE + 0 * u]) / C
    N = np.array([-cu, -su, 0 * u])
    B = np.array([RISE * su, -RISE * cu, RADIUS + 0 * u]) / C
    return r, T, N, B


def fk(th):
    rho = L3 * np.cos(th[2]) + L2
    return np.array([np.cos(th[0]) * rho, np.sin(th[0]) * rho, L3 * np.sin(th[2]) + th[1]])


def jac(th):
    s1, c1, s3, c3 = np.sin(th[0]), np.cos(th[0]), np.sin(th[2]), np.cos(th[2])
    rho = L3 * c3 + L2
    z = 0 * s1
    return np.array([[-s1 * rho, z, -c1 * s3 * L3], [c1 * rho, z, -s1 * s3 * L3], [z, z + 1, c3 * L3]])


def mass(th):
    c3 = np.cos(th[2])
    m11 = M2 * L2**2 / 3 + M3 * (L2**2 + L3**2 * c3**2 / 3 + L2 * L3 * c3)
    m23 = 0.5 * M3 * L3 * c3
    return np.array([[m11, 0, 0], [0, M2 + M3, m23], [0, m23, M3 * L3**2 / 3]])


def coriolis(th, dth):
    s3, c3 = np.sin(th[2]), np.cos(th[2])
    h = 0.5 * M3 * L2 * L3 * s3 + M3 * L3**2 * s3 * c3 / 3
    return np.array([[-dth[2] * h, 0, -dth[0] * h], [0, 0, -dth[2] * 0.5 * M3 * L3 * s3], [dth[0] * h, 0, 0]])


def gravity(th):
    return np.array([0.0, (M2 + M3) * G, 0.5 * G * M3 * L3 * np.cos(th[2])])


def theta_dot_ref(t, th, s, u, kp):
    """(36), consistent form; analytic in all arguments, so complex steps go through."""
    r, T, N, B = frame(u)
    d = fk(th) - r
    q2, q3 = N @ d, B @ d
    e = np.array([s - RATE * t, q2, q3])
    v = np.array([RATE + 0 * t, 0 * t, 0 * t]) - kp * e
    a = 1 / (1 - KAPPA * q2)
    pbar = np.array([a * T, N + TAU * q3 * a * T, B - TAU * q2 * a * T])
    return np.linalg.solve(pbar @ jac(th), v)


def rhs(t, y, kp, kd):
    th, dth, s, u = y[:3], y[3:6], y[6], y[7]
    r, T, N, B = frame(u)
    q2 = N @ (fk(th) - r)
    ds = T @ (jac(th) @ dth) / (1 - KAPPA * q2)
    z = theta_dot_ref(t + 1j * H, th + 1j * H * dth, s + 1j * H * ds, u + 1j * H * ds, kp)
    ref, dref = z.real, z.imag / H
    Mth, Cth, Dth = mass(th), coriolis(th, dth), gravity(th)
    torque = Mth @ dref + Cth @ ref + Dth - kd * (dth - ref)  # (37)
    ddth = np.linalg.solve(Mth, torque - Cth @ dth - Dth)  # (1)
    return np.concatenate([dth, ddth, [ds, ds]])


def initial_state(offset=(0.1, 0.1)):
    """End-effector at r(0) + q2 N(0) + q3 B(0), at rest; elbow-up inverse kinematics."""
    r, T, N, B = frame(0.0)
    x, y, z = r + offset[0] * N + offset[1] * B
    t3 = np.arccos((np.hypot(x, y) - L2) / L3)  # in (0, pi)
    return np.array([np.arctan2(y, x), z - L3 * np.sin(t3), t3, 0, 0, 0, 0.0, 0.0])


def errors(t, y):
    """e_s, e_2, e_3 along a solution sampled at t (y has one column per time)."""
    r, T, N, B = frame(y[7])
    d = fk(y[:3]) - r
    return y[6] - RATE * t, np.sum(N * d, axis=0), np.sum(B * d, axis=0)


def solve(kp=0.05, kd=50.0, t_end=300.0, dt=0.1, rtol=1e-10, atol=1e-10):
    """DOP853 from initial_state() to t_end, sampled every dt: dict of t, e_s, e_2, e_3, nfev."""
    t_eval = np.arange(int(round(t_end / dt)) + 1) * dt
    kp, kd = np.full(3, kp), np.full(3, kd)
    sol = solve_ivp(rhs, (0.0, t_end), initial_state(), method="DOP853", t_eval=t_eval,
                    rtol=rtol, atol=atol, args=(kp, kd))
    assert sol.success, sol.message
    e_s, e_2, e_3 = errors(sol.t, sol.y)
    return dict(t=sol.t, e_s=e_s, e_2=e_2, e_3=e_3, nfev=sol.nfev)
