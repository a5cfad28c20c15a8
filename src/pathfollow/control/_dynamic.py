"""The dynamic controllers: torques that make theta' follow theta'_ref of (36) - the paper's
computed-torque law (37) and, in `_adaptive.py`, a Slotine-Li law that estimates the inertial
parameters it does not know."""

from __future__ import annotations

import abc
import dataclasses
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, PyTree

from ..robots import AbstractArm
from ._kinematic import KinematicController

#: the dynamic control laws by their scenario names ([controller] law)
LAWS = ("computed", "adaptive")


class AbstractDynamicController(eqx.Module):
    """A law u(theta, theta', theta'_ref, theta''_ref) that realises the kinematic controller (36).

    `model` is the controller's model of the arm - kinematics for (36), dynamics for the law - and
    may differ from the plant. theta''_ref is the exact time derivative of theta'_ref(t, theta, s,
    u) along the motion: a forward-mode derivative (jax.jvp) in the direction (1, theta', s', u').
    `singular_margin`: the model's singularity margin below which the run stops (the paper stops
    the motion at a singular configuration, section 4.2); `limit_margin`: how near a joint limit
    of the model (rad or m) the run stops. A law may have a state of its own (`init_state`,
    integrated with the loop at the rate `state_rate`; None when it has none). `law_name` is the
    scenario's `controller.law` of the class; `parameter_names()` names an estimate in the law's
    state (none by default)."""

    law_name: ClassVar[str] = "custom"  # a law of its own (not a scenario's controller.law)

    model: eqx.AbstractVar[AbstractArm]
    kinematic: eqx.AbstractVar[KinematicController]
    kd: eqx.AbstractVar[Float[Array, " n"]]
    # and, with defaults, after a law's own fields: singular_margin, limit_margin

    def reference(self, t, theta, dtheta, s, u, frame_state, rates):
        """(theta'_ref, theta''_ref); `rates` = (s', u', frame_state') of the foot point."""
        ds, du, dframe = rates
        t = jnp.asarray(t, dtype=float)
        return jax.jvp(
            lambda *a: self.kinematic.theta_dot_ref(self.model, *a),
            (t, theta, s, u, frame_state),
            (jnp.ones_like(t), self.model.configuration_rate(theta, dtheta), ds, du, dframe),
        )

    def parameter_names(self) -> tuple[str, ...]:
        """One name per entry of the law's estimate (empty: the law estimates nothing)."""
        return ()

    def init_state(self) -> PyTree:
        """The law's own state at the start (None: it has none)."""
        return None

    @abc.abstractmethod
    def law(self, theta, dtheta, ref, dref, state=None) -> Float[Array, " n"]:
        """The commanded torque for given theta'_ref, theta''_ref and the law's state."""

    def state_rate(self, theta, dtheta, ref, dref, state=None) -> PyTree:
        """d(state)/dt of the law's own state (None: it has none)."""
        return None

    def switched(self):
        return dataclasses.replace(self, kinematic=self.kinematic.switched())


class DynamicController(AbstractDynamicController):
    """The paper's computed-torque law (37):
    u = M theta''_ref + C(theta, theta') theta'_ref + D - K_d (theta' - theta'_ref),
    M, C, D of the controller's `model` (`AbstractArm.reference_torque`)."""

    law_name: ClassVar[str] = "computed"

    model: AbstractArm
    kinematic: KinematicController
    kd: Float[Array, " n"]
    singular_margin: Float[Array, ""] = 1e-2
    limit_margin: Float[Array, ""] = 1e-3

    def law(self, theta, dtheta, ref, dref, state=None):
        """(37) for given theta'_ref and theta''_ref."""
        return self.model.reference_torque(theta, dtheta, ref, dref) - self.kd * (dtheta - ref)
