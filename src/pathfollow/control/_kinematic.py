"""The kinematic controller (36): joint velocities that make e_xi decay as exp(-K_p t)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..geometry import (
    AbstractFoot,
    AbstractPathFrame,
    FrenetFrame,
    OrthogonalFoot,
    matmul_small,
    paper_drift,
    paper_matrix,
    solve_small,
)
from ..robots import AbstractArm
from ._orientation import AbstractOrientationTask, FreeOrientation
from ._redundancy import AbstractSecondaryObjective, DampedPseudoInverse, NoSecondary
from ._reference import Reference

FORMULATIONS = ("consistent", "paper")
NEAR_PATH = ("switch", "stop")


class KinematicController(eqx.Module):
    """theta'_ref = (Pbar J)^-1 (xi'_d - K_p e_xi) ("consistent", any frame), or the paper's
    theta'_ref = J^-1 P^-1 (xi'_d - K_p e_xi - R) (36) with R evaluated at r' = T s'_ref,
    s'_ref being the first component of xi'_d - K_p e_xi ("paper", Frenet frame only). Both give
    the same theta'_ref wherever q2 != 0; the paper's is singular at q2 = 0.

    The paper's form is a mode: near the path (|q2| < q2_switch) it hands over to the consistent
    form (near_path = "switch", the paper's advice) or stops the run (near_path = "stop").

    With n > 3 joints (redundant for the position task) the consistent form is
    theta'_ref = A^+ v + (I - A^+ A) z, A = Pbar J, with the damped pseudo-inverse `inverse` and the
    secondary objective z = `secondary`(arm, theta); with n = 3 it is the exact solve above. Where the
    arm gives `velocity_weights` w (a mobile base: each input's velocity limit), the minimum norm is
    of theta' / w: theta'_ref = W (A_w^+ v + (I - A_w^+ A_w) W^-1 z), A_w = A W - still A theta'_ref = v.

    `orientation` adds rows to the task (consistent form only): `FreeOrientation()` (default) none,
    `PathOrientation(tool_rotation, ko)` the tool's angular velocity, A = [Pbar J; J_omega] (6 x n),
    v = [xi'_d - K_p e_xi; omega_ref] (`control._orientation`: the orientation error decays as
    exp(-ko t)); with n = 6 the exact solve, with n > 6 the pseudo-inverse and null space as above.

    `foot` chooses the foot point (`geometry.OrthogonalFoot`, the default: the projection (7);
    `geometry.FreeFoot`: s moves by a law of its own and q1 is an error too, no tube); the
    consistent form solves its rows B J theta' = b (B = Pbar, b = v for the orthogonal foot).

    The arguments (arm, t, theta, s, u, frame_state) are the controller's arm model, time, joints,
    arc length of the foot point, the curve parameter there and the frame's own state."""

    frame: AbstractPathFrame
    reference: Reference
    kp: Float[Array, "3"]
    formulation: str = eqx.field(static=True, default="consistent")
    near_path: str = eqx.field(static=True, default="switch")
    q2_switch: Float[Array, ""] = 1e-3
    secondary: AbstractSecondaryObjective = NoSecondary()
    inverse: DampedPseudoInverse = DampedPseudoInverse()
    orientation: AbstractOrientationTask = FreeOrientation()
    foot: AbstractFoot = OrthogonalFoot()

    def __check_init__(self):
        if self.formulation not in FORMULATIONS:
            raise ValueError(f"formulation must be one of {FORMULATIONS}, got {self.formulation!r}")
        if self.near_path not in NEAR_PATH:
            raise ValueError(f"near_path must be one of {NEAR_PATH}, got {self.near_path!r}")
        if self.formulation == "paper" and not isinstance(self.frame, FrenetFrame):
            raise ValueError("formulation 'paper' needs the Serret-Frenet frame (the paper's P, R are Frenet's); "
                             "use formulation 'consistent' with this frame")
        if self.formulation == "paper" and not isinstance(self.foot, OrthogonalFoot):
            raise ValueError("formulation 'paper' is the orthogonal projection's by construction; projection "
                             f"'{self.foot.name}' needs formulation 'consistent'")
        if self.formulation == "paper" and not isinstance(self.orientation, FreeOrientation):
            raise ValueError(f"formulation 'paper' is a 3-D position task only; orientation = '{self.orientation.name}' "
                             "needs formulation 'consistent'")

    def path_state(self, arm: AbstractArm, t, theta, s, u, frame_state=None):
        """(point, p, q, e_xi, v) with v = xi'_d - K_p e_xi, the commanded rate of xi."""
        point = self.frame.point(u, frame_state)
        p = arm.fk(theta)
        q = self.frame.offsets(point, p)
        xi = jnp.stack([s, q[1], q[2]])
        xi_d, dxi_d = self.reference.xi_d_and_rate(t)
        e = xi - xi_d
        return point, p, q, e, dxi_d - self.kp * e

    def theta_dot_ref(self, arm: AbstractArm, t, theta, s, u, frame_state=None):
        point, _, q, _, v = self.path_state(arm, t, theta, s, u, frame_state)
        J = arm.jacobian(theta)
        if J.shape[1] < 3:
            raise ValueError(f"a 3-D position task needs at least 3 joints; the arm has {J.shape[1]}")
        if self.formulation == "consistent":
            B, v, ds = self.foot.task(self.frame, point, q, v, self.kp[0])
            A = matmul_small(B, J)
            J_o, v_o = self.orientation.rows(arm, theta, point, ds)
            if J_o.shape[0]:
                A, v = jnp.concatenate([A, J_o]), jnp.concatenate([v, v_o])
            if J.shape[1] == A.shape[0]:
                return solve_small(A, v)
            z = self.secondary(arm, theta, point)
            w = arm.velocity_weights()
            if w is not None:  # the weighted minimum norm: theta' = W zeta, |zeta| least (a mobile base)
                A_w = A * w[None, :]
                A_pinv = self.inverse(A_w)
                zeta = z / w
                return w * (A_pinv @ v + zeta - A_pinv @ (A_w @ zeta))
            A_pinv = self.inverse(A)
            return matmul_small(A_pinv, v) + z - matmul_small(A_pinv, matmul_small(A, z))
        if J.shape[1] != 3:
            raise ValueError("formulation 'paper' needs a non-redundant arm (3 joints); use 'consistent'")
        R = paper_drift(point, q, point.T * v[0])
        return solve_small(J, solve_small(paper_matrix(point, q), v - R))

    def commanded_rate(self, t, s):
        """s'_ref = s'_d - K_p[0] (s - s_d) at time t for a foot point at s."""
        xi_d, dxi_d = self.reference.xi_d_and_rate(t)
        return dxi_d[0] - self.kp[0] * (s - xi_d[0])

    def foot_rates(self, t, s, point, q, dp):
        """(s', u') of the foot point at s with the frame `point` there, offsets q, end-effector
        velocity p' (the foot's `rates`; t is needed by a foot with a law of its own)."""
        def commanded():
            if t is None:
                raise ValueError(f"the {self.foot.name} foot point's rate needs the time t")
            return self.commanded_rate(t, s)

        return self.foot.rates(self.frame, point, q, dp, commanded)

    def orientation_error(self, arm: AbstractArm, theta, u, frame_state=None):
        """e_R (world frame, rad) of the orientation task at the foot point u (zeros for FreeOrientation);
        its norm is the angle between the tool's rotation and the desired one."""
        return self.orientation.error(arm, theta, self.frame.point(u, frame_state))

    def mode_conditions(self) -> list[tuple[str, Callable]]:
        """(name, g(q) -> real): the edges of the band |q2| < q2_switch in the paper's form,
        entered through one of them (|q2| - q2_switch could be positive at both ends of a step
        that jumps over the band). Name "switch" (hand over) or "paper_singular" (stop)."""
        if self.formulation != "paper":
            return []
        name = "switch" if self.near_path == "switch" else "paper_singular"
        return [(name, lambda q: q[1] - self.q2_switch), (name, lambda q: q[1] + self.q2_switch)]

    def switched(self) -> KinematicController:
        """The controller after the hand-over: the consistent form."""
        return dataclasses.replace(self, formulation="consistent")
