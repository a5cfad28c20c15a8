"""The dynamic controller (37): torques that make theta' follow theta'_ref."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..robots import Arm
from .kinematic import KinematicController
from .path_coordinates import normal_offsets, path_rates


class DynamicController(eqx.Module):
    """u = M theta''_ref + C(theta, theta') theta'_ref + D - K_d (theta' - theta'_ref)   (37).

    `model` is the controller's model of the arm's dynamics (M, C, D); it may differ from the
    plant. theta''_ref is the exact time derivative of theta'_ref(t, theta, s, u) along the
    motion: a forward-mode derivative (jax.jvp) in the direction (1, theta', s', u')."""

    kinematic: KinematicController
    model: Arm
    kd: Float[Array, "3"]

    def path_rates(self, theta, dtheta, u):
        """(s', u') of the foot point for the measured joint velocities (consistent form)."""
        k = self.kinematic
        frame = k.curve.frame(u)
        q = normal_offsets(frame, k.arm.fk(theta))
        return path_rates(frame, q, k.arm.jacobian(theta) @ dtheta)

    def reference(self, t, theta, dtheta, s, u, rates=None):
        """(theta'_ref, theta''_ref) at the current state; `rates` = (s', u') if already known."""
        ds, du = self.path_rates(theta, dtheta, u) if rates is None else rates
        t = jnp.asarray(t, dtype=float)
        return jax.jvp(
            self.kinematic.theta_dot_ref,
            (t, theta, s, u),
            (jnp.ones_like(t), dtheta, ds, du),
        )

    def torque(self, t, theta, dtheta, s, u):
        return self.law(theta, dtheta, *self.reference(t, theta, dtheta, s, u))

    def law(self, theta, dtheta, ref, dref):
        """(37) for given theta'_ref and theta''_ref."""
        m = self.model
        return (
            m.mass_matrix(theta) @ dref
            + m.coriolis(theta, dtheta) @ ref
            + m.gravity(theta)
            - self.kd * (dtheta - ref)
        )
