"""The dynamic controller (37): torques that make theta' follow theta'_ref."""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..robots import AbstractArm
from ._kinematic import KinematicController


class DynamicController(eqx.Module):
    """u = M theta''_ref + C(theta, theta') theta'_ref + D - K_d (theta' - theta'_ref)   (37).

    `model` is the controller's model of the arm - kinematics for (36), dynamics M, C, D for
    (37) - and may differ from the plant. theta''_ref is the exact time derivative of
    theta'_ref(t, theta, s, u) along the motion: a forward-mode derivative (jax.jvp) in the
    direction (1, theta', s', u'). `singular_margin`: the model's singularity margin below which
    the run stops (the paper stops the motion at a singular configuration, section 4.2);
    `limit_margin`: how near a joint limit of the model (rad or m) the run stops."""

    model: AbstractArm
    kinematic: KinematicController
    kd: Float[Array, " n"]
    singular_margin: Float[Array, ""] = 1e-2
    limit_margin: Float[Array, ""] = 1e-3

    def reference(self, t, theta, dtheta, s, u, frame_state, rates):
        """(theta'_ref, theta''_ref); `rates` = (s', u', frame_state') of the foot point."""
        ds, du, dframe = rates
        t = jnp.asarray(t, dtype=float)
        return jax.jvp(
            lambda *a: self.kinematic.theta_dot_ref(self.model, *a),
            (t, theta, s, u, frame_state),
            (jnp.ones_like(t), dtheta, ds, du, dframe),
        )

    def law(self, theta, dtheta, ref, dref):
        """(37) for given theta'_ref and theta''_ref."""
        m = self.model
        return (
            m.mass_matrix(theta) @ dref
            + m.coriolis_times(theta, dtheta, ref)
            + m.gravity(theta)
            - self.kd * (dtheta - ref)
        )

    def switched(self) -> DynamicController:
        return dataclasses.replace(self, kinematic=self.kinematic.switched())
