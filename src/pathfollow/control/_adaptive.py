"""The adaptive law: a Slotine-Li version of (37) that estimates the inertial parameters - the
paper's "parametric uncertainty of dynamics" (section 6) - from the tracking error alone."""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..robots import AbstractArm
from ._dynamic import AbstractDynamicController
from ._kinematic import KinematicController


@eqx.filter_jit
def regressor(model: AbstractArm, theta, dtheta, v, a) -> Float[Array, "n p"]:
    """Y(theta, theta', v, a) with Y pi = M a + C(theta, theta') v + D for the inertial parameters
    pi (`AbstractArm.inertial_parameters`): the derivative of `reference_torque` with respect to
    pi, by forward-mode automatic differentiation (exact: the torque is linear in pi) - no
    hand-written regressor per arm."""
    return jax.jacfwd(lambda pi: model.reference_torque(theta, dtheta, v, a, pi))(model.inertial_parameters())


class AdaptiveController(AbstractDynamicController):
    """u = Y(theta, theta', theta'_ref, theta''_ref) pi_hat - K_d (theta' - theta'_ref),
    pi_hat' = -Gamma Y^T (theta' - theta'_ref)   (Slotine & Li 1987).

    pi_hat, the law's state, estimates the inertial parameters of the `model` at the indices
    `adapted` (the others are taken as known, the model's own); it starts at the model's values.
    With a plant whose dynamics are the model's at the true pi, V = 1/2 e'^T M e' + 1/2 pi~^T
    Gamma^-1 pi~ (e' = theta' - theta'_ref, pi~ = pi_hat - pi) has V' = -e'^T K_d e' <= 0, so e' ->
    0 and with it the path errors of (36), whatever pi_hat converges to. Y pi_hat and Y^T e' are
    one reverse-mode pass through `AbstractArm.reference_torque` (`jax.vjp`), never Y itself.
    `gamma`: Gamma's diagonal (> 0), one entry per adapted parameter."""

    law_name: ClassVar[str] = "adaptive"

    model: AbstractArm
    kinematic: KinematicController
    kd: Float[Array, " n"]
    gamma: Float[Array, " p"]
    adapted: tuple[int, ...] = eqx.field(converter=lambda x: tuple(int(i) for i in x), static=True)
    singular_margin: Float[Array, ""] = 1e-2
    limit_margin: Float[Array, ""] = 1e-3

    def __check_init__(self):
        if np.shape(self.gamma) != (len(self.adapted),):
            raise ValueError(f"gamma needs one entry per adapted parameter ({len(self.adapted)}), got "
                             f"{np.shape(self.gamma)}")

    def parameter_names(self) -> tuple[str, ...]:
        """The names of pi_hat's entries."""
        names = self.model.inertial_parameter_names()
        return tuple(names[i] for i in self.adapted)

    def init_state(self) -> Float[Array, " p"]:
        return self.model.inertial_parameters()[jnp.asarray(self.adapted)]

    def _torque_and_transpose(self, theta, dtheta, ref, dref, pi_hat):
        """(Y pi, v -> Y^T v) at the full parameters pi: the model's, with pi_hat where adapted."""
        pi0 = self.model.inertial_parameters()
        return jax.vjp(lambda p: self.model.reference_torque(theta, dtheta, ref, dref, pi0.at[jnp.asarray(self.adapted)].set(p)),
                       pi_hat)

    def law(self, theta, dtheta, ref, dref, state=None):
        pi_hat = self.init_state() if state is None else state
        torque, _ = self._torque_and_transpose(theta, dtheta, ref, dref, pi_hat)
        return torque - self.kd * (dtheta - ref)

    def state_rate(self, theta, dtheta, ref, dref, state=None):
        """pi_hat' = -Gamma Y^T (theta' - theta'_ref)."""
        pi_hat = self.init_state() if state is None else state
        _, transpose = self._torque_and_transpose(theta, dtheta, ref, dref, pi_hat)
        return -self.gamma * transpose(dtheta - ref)[0]
