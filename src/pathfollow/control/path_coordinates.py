"""The end-effector relative to the path: q = Q^T (p - r) (9) and the rates of xi = (s, q2, q3).

Two forms of the same physics:
- the paper's (29)-(32), xi' = P p' + R, with r' kept as a separate symbol; det P = -1/(kappa q2)
  is singular on the path itself (q2 = 0);
- the consistent form, from the derivative of (7) with r' = T s' and T' = kappa N s':
  s' = (T, p')/(1 - kappa q2), q2' = (N, p') + tau q3 s', q3' = (B, p') - tau q2 s', i.e.
  xi' = Pbar p' with det Pbar = 1/(1 - kappa q2), regular on the path."""

from __future__ import annotations

import jax.numpy as jnp

from ..geometry import Frame


def normal_offsets(frame: Frame, p):
    """q = Q^T (p - r) = ((T, p - r), (N, p - r), (B, p - r)) (9); q1 = 0 at the projection (7)."""
    return frame.Q.T @ (p - frame.r)


def consistent_matrix(frame: Frame, q):
    """Pbar with xi' = Pbar p' (regular wherever kappa q2 != 1)."""
    a = 1.0 / (1.0 - frame.kappa * q[1])
    T, N, B = frame.T, frame.N, frame.B
    return jnp.stack([a * T, N + frame.tau * q[2] * a * T, B - frame.tau * q[1] * a * T])


def paper_matrix(frame: Frame, q):
    """The paper's P of (29)-(32): rows P1, P2, P3 (singular at q2 = 0)."""
    k, t, T = frame.kappa, frame.tau, frame.T
    kq2 = k * q[1]
    return jnp.stack([-T / kq2, frame.N - t * q[2] / kq2 * T, frame.B + t / k * T])


def paper_drift(frame: Frame, q, dr):
    """The paper's R of (29)-(32) for a path velocity r' = dr: R1 = (T, r')/(kappa q2),
    R2 = -(P2, r'), R3 = -(P3, r')."""
    P = paper_matrix(frame, q)
    return jnp.stack([-P[0] @ dr, -P[1] @ dr, -P[2] @ dr])


def path_rates(frame: Frame, q, dp):
    """(s', u') of the moving foot point for an end-effector velocity p': s' = (T, p')/(1 - kappa q2)
    and u' = s' / |r'(u)|."""
    ds = jnp.dot(frame.T, dp) / (1.0 - frame.kappa * q[1])
    return ds, ds / frame.speed
