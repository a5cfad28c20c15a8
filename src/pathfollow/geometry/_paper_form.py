"""The paper's own form of the path kinematics (29)-(32): xi' = P p' + R, with r' kept as a
separate symbol. det P = -1/(kappa q2): singular on the path itself (q2 = 0). It exists for the
Serret-Frenet frame only; the consistent form xi' = Pbar p' is `AbstractPathFrame.coordinate_matrix`."""

from __future__ import annotations

import jax.numpy as jnp


def paper_matrix(point, q):
    """The paper's P of (29)-(32) at a Frenet `PathPoint` (N1 = N, N2 = B, k1 = kappa, w = tau):
    rows P1, P2, P3 (singular at q2 = 0)."""
    k, t, T = point.k1, point.w, point.T
    kq2 = k * q[1]
    return jnp.stack([-T / kq2, point.N1 - t * q[2] / kq2 * T, point.N2 + t / k * T])


def paper_drift(point, q, dr):
    """The paper's R of (29)-(32) for a path velocity r' = dr: R1 = (T, r')/(kappa q2),
    R2 = -(P2, r'), R3 = -(P3, r')."""
    P = paper_matrix(point, q)
    return jnp.stack([-P[0] @ dr, -P[1] @ dr, -P[2] @ dr])
