"""Measurement noise: a plant seen through noisy sensors."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, UInt

from ._plant import AbstractPlant


class NoisyState(eqx.Module):
    """The wrapped plant's state and the noise of the current sample (constant over a period)."""

    inner: object
    noise: Float[Array, " 2n"]


class NoisyMeasurement(AbstractPlant):
    """`plant` measured with Gaussian noise of standard deviations `sigma_theta`, `sigma_dtheta`
    (one per joint) added to theta and theta'. The noise of sample k is drawn from
    fold_in(key, k) by `sample` - reproducible for a seed, independent across samples - and
    held over the period; the continuous loop has no samples, so there it stays zero. The
    controller sees only the noisy values (its torque, its foot point's rates)."""

    plant: AbstractPlant
    sigma_theta: Float[Array, " n"]
    sigma_dtheta: Float[Array, " n"]
    key: UInt[Array, "2"]

    @classmethod
    def seeded(cls, plant: AbstractPlant, sigma_theta, sigma_dtheta, seed: int = 0) -> NoisyMeasurement:
        n = plant.n_joints
        return cls(plant=plant, sigma_theta=jnp.broadcast_to(jnp.asarray(sigma_theta, dtype=float), (n,)),
                   sigma_dtheta=jnp.broadcast_to(jnp.asarray(sigma_dtheta, dtype=float), (n,)),
                   key=jax.random.key_data(jax.random.key(int(seed))))

    @property
    def n_joints(self) -> int:
        return self.plant.n_joints

    @property
    def torque_limit(self):
        return getattr(self.plant, "torque_limit", None)

    def init(self, theta, dtheta) -> NoisyState:
        return NoisyState(inner=self.plant.init(theta, dtheta), noise=jnp.zeros(2 * self.n_joints))

    def sample(self, state: NoisyState, k) -> NoisyState:
        draw = jax.random.normal(jax.random.fold_in(jax.random.wrap_key_data(self.key), k), (2 * self.n_joints,))
        return NoisyState(inner=self.plant.sample(state.inner, k),
                          noise=draw * jnp.concatenate([self.sigma_theta, self.sigma_dtheta]))

    def measure(self, state: NoisyState):
        theta, dtheta = self.plant.measure(state.inner)
        n = self.n_joints
        # on the joints (a mobile base: the wheels' and the arm's; its pose x, y, phi ahead of them exact)
        return theta.at[theta.shape[0] - n:].add(state.noise[:n]), dtheta + state.noise[n:]

    def actuate(self, torque):
        return self.plant.actuate(torque)

    def observables(self, state: NoisyState) -> dict:
        return self.plant.observables(state.inner)

    def vector_field(self, t, state: NoisyState, torque) -> NoisyState:
        return NoisyState(inner=self.plant.vector_field(t, state.inner, torque), noise=jnp.zeros_like(state.noise))
