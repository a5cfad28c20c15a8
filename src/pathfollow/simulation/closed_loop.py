"""The closed-loop vector field: plant (1) driven by the dynamic controller (37), which realises
the kinematic controller (36); the foot point (s, u) moves with the consistent path kinematics."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ..control import DynamicController, consistent_matrix, paper_matrix
from ..robots import Arm


class ClosedLoop(eqx.Module):
    """State y = (theta, theta', s, u): joints, joint velocities, arc length of the foot point and
    the curve parameter there. `plant` is the simulated arm; the controller carries its own model."""

    plant: Arm
    controller: DynamicController

    @property
    def n(self) -> int:
        return self.plant.n_joints

    def split(self, y):
        n = self.n
        return y[:n], y[n : 2 * n], y[2 * n], y[2 * n + 1]

    def __call__(self, t, y, args=None):
        theta, dtheta, s, u = self.split(y)
        ds, du = self.controller.path_rates(theta, dtheta, u)
        ref, dref = self.controller.reference(t, theta, dtheta, s, u, rates=(ds, du))
        torque = self.controller.law(theta, dtheta, ref, dref)
        ddtheta = self.plant.forward_dynamics(theta, dtheta, torque)
        return jnp.concatenate([dtheta, ddtheta, jnp.stack([ds, du])])

    def observe(self, t, y) -> dict:
        """Everything worth writing down at one instant (SI units, the paper's symbols)."""
        theta, dtheta, s, u = self.split(y)
        kin = self.controller.kinematic
        frame, p, q, e, _ = kin.path_state(t, theta, s, u)
        ds, du = self.controller.path_rates(theta, dtheta, u)
        ref, dref = self.controller.reference(t, theta, dtheta, s, u, rates=(ds, du))
        torque = self.controller.law(theta, dtheta, ref, dref)
        de = dtheta - ref
        M = self.plant.mass_matrix(theta)
        return dict(
            s_d=s - e[0],
            e=e,
            p=p,
            torque=torque,
            q=q,
            ds=ds,
            theta_dot_ref=ref,
            V=0.5 * de @ M @ de,
            dV_expected=-de @ (self.controller.kd * de),
            kappa_q=frame.kappa * jnp.hypot(q[1], q[2]),
            kappa=frame.kappa,
            det_P=jnp.linalg.det(paper_matrix(frame, q)),
            det_Pbar=jnp.linalg.det(consistent_matrix(frame, q)),
            singularity_margin=self.plant.singularity_margin(theta),
        )
