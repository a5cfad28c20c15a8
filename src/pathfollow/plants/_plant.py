"""The plant: what the world does. It has a state of its own, is advanced under a joint torque -
continuously (a vector field) or over a control period with the torque held (a step) - and is
seen by a controller only through `measure`."""

from __future__ import annotations

import abc

import equinox as eqx
import jax
from jaxtyping import Array, Float


class AbstractPlant(eqx.Module):
    """The simulated arm. Subclasses give `n_joints`, `init`, `measure` and `vector_field`;
    `actuate` is where the plant turns a commanded torque into the one it receives (identity by
    default: torque limits belong here), and `step` advances the state over a period with the
    torque held (classical Runge-Kutta on `vector_field` by default; an engine with its own
    integrator overrides it)."""

    @property
    @abc.abstractmethod
    def n_joints(self) -> int: ...

    @abc.abstractmethod
    def init(self, theta, dtheta):
        """The plant's state at joint positions theta and velocities dtheta."""

    @abc.abstractmethod
    def measure(self, state) -> tuple[Float[Array, " n"], Float[Array, " n"]]:
        """(theta, theta') as a controller sees them."""

    def sample(self, state, k):
        """The plant's state as a sampled controller reads it at sample k (`simulate_sampled`):
        unchanged by default; a noisy measurement draws sample k's noise here."""
        return state

    def observables(self, state) -> dict:
        """Signals of the plant's own state for trajectory.csv, name -> scalar, overriding the
        model's of the same name (`AbstractArm.observables`): what the plant measures beyond
        (theta, theta') - a mobile base's lateral slip in MuJoCo. None by default."""
        return {}

    def actuate(self, torque) -> Float[Array, " n"]:
        """The torque the plant receives for a commanded `torque`."""
        return torque

    @abc.abstractmethod
    def vector_field(self, t, state, torque):
        """d(state)/dt under the received `torque`."""

    def step(self, t, state, torque, dt, substeps: int = 1):
        """The state after `dt` with `torque` held (zero-order hold), by `substeps` classical
        fourth-order Runge-Kutta steps."""
        return rk4_steps(lambda ti, y: self.vector_field(ti, y, torque), t, state, dt, substeps)


def rk4_steps(f, t, y, dt, substeps: int):
    """y after `dt` under y' = f(t, y) (any pytree), by `substeps` classical fourth-order
    Runge-Kutta steps of h = dt / substeps (a fori_loop: traceable)."""
    h = dt / substeps
    add = lambda a, b, c: jax.tree.map(lambda x, z: x + c * z, a, b)  # noqa: E731

    def rk4(i, y):
        ti = t + i * h
        k1 = f(ti, y)
        k2 = f(ti + h / 2, add(y, k1, h / 2))
        k3 = f(ti + h / 2, add(y, k2, h / 2))
        k4 = f(ti + h, add(y, k3, h))
        k = jax.tree.map(lambda a, b, c, d: (a + 2 * b + 2 * c + d) / 6, k1, k2, k3, k4)
        return add(y, k, h)

    return jax.lax.fori_loop(0, substeps, rk4, y)
