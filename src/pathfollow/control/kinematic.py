"""The kinematic controller (36): joint velocities that make e_xi decay as exp(-K_p t)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..geometry import Curve
from ..robots import Arm
from .path_coordinates import consistent_matrix, normal_offsets, paper_drift, paper_matrix
from .reference import Reference

FORMULATIONS = ("consistent", "paper")


class KinematicController(eqx.Module):
    """theta'_ref = (Pbar J)^-1 (xi'_d - K_p e_xi) ("consistent"), or the paper's
    theta'_ref = J^-1 P^-1 (xi'_d - K_p e_xi - R) (36) with R evaluated at r' = T s'_ref,
    s'_ref being the first component of xi'_d - K_p e_xi ("paper"). Both give the same
    theta'_ref wherever q2 != 0; the paper's is singular at q2 = 0.

    The arguments (t, theta, s, u) are time, joints, arc length of the foot point and the
    curve parameter there (u = s for curves given by arc length)."""

    arm: Arm
    curve: Curve
    reference: Reference
    kp: Float[Array, "3"]
    formulation: str = eqx.field(static=True, default="consistent")

    def __check_init__(self):
        if self.formulation not in FORMULATIONS:
            raise ValueError(f"formulation must be one of {FORMULATIONS}, got {self.formulation!r}")

    def path_state(self, t, theta, s, u):
        """(frame, p, q, e_xi, v) with v = xi'_d - K_p e_xi, the commanded rate of xi."""
        frame = self.curve.frame(u)
        p = self.arm.fk(theta)
        q = normal_offsets(frame, p)
        xi = jnp.stack([s, q[1], q[2]])
        xi_d, dxi_d = self.reference.xi_d_and_rate(t)
        e = xi - xi_d
        return frame, p, q, e, dxi_d - self.kp * e

    def theta_dot_ref(self, t, theta, s, u):
        frame, _, q, _, v = self.path_state(t, theta, s, u)
        J = self.arm.jacobian(theta)
        if self.formulation == "consistent":
            return jnp.linalg.solve(consistent_matrix(frame, q) @ J, v)
        R = paper_drift(frame, q, frame.T * v[0])
        return jnp.linalg.solve(J, jnp.linalg.solve(paper_matrix(frame, q), v - R))
