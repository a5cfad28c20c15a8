"""The rigid-body plant: an arm model's own dynamics (1), M theta'' + C theta' + D = u."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..robots import AbstractArm
from ._plant import AbstractPlant


class JointState(eqx.Module):
    """Joint positions theta and velocities theta'."""

    theta: Float[Array, " n"]
    dtheta: Float[Array, " n"]


class RigidBodyPlant(AbstractPlant):
    """The arm of `arm` simulated by its own equations of motion (1): state (theta, theta'),
    measured exactly. Give it a different arm than the controller's model to simulate a model
    error (e.g. `TreeArm.with_payload`). `torque_limit` (one per joint, > 0; None: none): the
    received torque is the commanded one clipped to [-limit, limit]. `damping` (one per joint,
    >= 0; None: none): viscous joint friction -damping theta' added to the received torque (e.g.
    the arm file's, `TreeArm.damping`) - a force the controller's model (1) does not have."""

    arm: AbstractArm
    torque_limit: Float[Array, " n"] | None = None
    damping: Float[Array, " n"] | None = None

    def actuate(self, torque):
        if self.torque_limit is None:
            return torque
        return jnp.clip(torque, -self.torque_limit, self.torque_limit)

    @property
    def n_joints(self) -> int:
        return self.arm.n_joints

    def init(self, theta, dtheta) -> JointState:
        return JointState(theta=theta, dtheta=dtheta)

    def measure(self, state: JointState):
        return state.theta, state.dtheta

    def vector_field(self, t, state: JointState, torque) -> JointState:
        if self.damping is not None:
            torque = torque - self.damping * state.dtheta
        # theta' = theta' for an arm; q' = G(q) eta on a mobile base (its constraints eliminated)
        return JointState(theta=self.arm.configuration_rate(state.theta, state.dtheta),
                          dtheta=self.arm.forward_dynamics(state.theta, state.dtheta, torque))
