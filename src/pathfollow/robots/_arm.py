"""The arm model: what a controller needs to know of a non-redundant manipulator (1), (33)-(34)."""

from __future__ import annotations

import abc
import dataclasses
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from .._kinds import GRAVITY  # noqa: F401  (re-exported: robots.GRAVITY)
from ..geometry import matmul_small, solve_small


@dataclasses.dataclass(frozen=True)
class ArmSource:
    """The file an arm was read from, resolved once where the arm is made: `file` (a path),
    `kind` ("urdf" or "mjcf"), the joints `locked` off the chain (name, position) and whether
    it was read with MuJoCo's `balance_inertia`. The MuJoCo plant simulates it, the view draws
    its meshes."""

    file: str
    kind: str
    locked: tuple[tuple[str, float], ...] = ()
    balance_inertia: bool = False


class AbstractArm(eqx.Module):
    """M(theta) theta'' + C(theta, theta') theta' + D(theta) = u   (1),   p = k(theta)   (33).

    Subclasses give `fk`, `mass_matrix`, `coriolis` and `gravity`; `jacobian` defaults to
    forward-mode differentiation of `fk`, and `singularity_margin` to the inverse condition
    number of J (override it with a closed form where one is known). The same model serves as a controller's model
    and, wrapped in `plants.RigidBodyPlant`, as the simulated arm.

    What an arm can do beyond that is said by its class: `limited` (it has joint limits: the
    loop stops at them), `takes_mass_scale` / `takes_payload` (`with_mass_scale`, `with_payload`:
    a plant's model error), `closed_form_ik` (`inverse_kinematics(p, elbow)`: the start's seed)."""

    limited: ClassVar[bool] = False
    takes_mass_scale: ClassVar[bool] = False
    takes_payload: ClassVar[bool] = False
    closed_form_ik: ClassVar[bool] = False

    @property
    @abc.abstractmethod
    def n_joints(self) -> int: ...

    @property
    def n_coordinates(self) -> int:
        """The length of the position vector theta: `n_joints` for an arm; more for a model whose
        velocities are auxiliary ones (a mobile base: q = (x, y, phi, wheels, joints), theta' = eta)."""
        return self.n_joints

    def configuration_rate(self, theta, dtheta):
        """d(theta)/dt for the velocities dtheta: dtheta itself for an arm; G(q) eta for a model
        with nonholonomic constraints (the tangent of the jvp that gives theta''_ref)."""
        return dtheta

    def advance(self, theta, delta):
        """theta moved by a velocity step `delta` (to first order; inverse kinematics' step)."""
        return theta + delta

    def pullback(self, theta, gradient):
        """A gradient with respect to theta as a direction of the velocities (G^T grad with
        constraints): the null-space objectives' z."""
        return gradient

    def velocity_weights(self):
        """w (n_joints,) or None: redundancy resolution minimises |theta' / w| instead of |theta'|
        (None: unweighted, every arm from a file; a mobile base weights each input by its velocity
        limit, so that the wheels and the joints share the motion by their ranges)."""
        return None

    def observables(self, theta, dtheta) -> dict:
        """Signals of the model for trajectory.csv beyond the joints' (a mobile base's pose,
        speeds and constraint residual): name -> scalar. None by default."""
        return {}

    @property
    def source(self) -> ArmSource | None:
        """The file this arm comes from (`ArmSource`), None for an arm without one (a DH table, a
        class of its own). An arm read from a file carries it as a static field."""
        return None

    @abc.abstractmethod
    def fk(self, theta: Float[Array, " n"]) -> Float[Array, "3"]:
        """End-effector position p = k(theta) (33)."""

    def jacobian(self, theta: Float[Array, " n"]) -> Float[Array, "3 n"]:
        """J = dk/dtheta (34)."""
        return jax.jacfwd(self.fk)(theta)

    def body_poses(self, theta) -> tuple[Float[Array, "b 3 3"], Float[Array, "b 3"]]:
        """(R, p) of each body the 3-D view moves a mesh with, in the base frame. By default one:
        the tool point (base axes), for an arm that knows no more of its bodies; `TreeArm` and
        `RTR` give every body."""
        return jnp.eye(3)[None], self.fk(theta)[None]

    @abc.abstractmethod
    def mass_matrix(self, theta) -> Float[Array, "n n"]:
        """Inertia matrix M(theta), symmetric positive definite."""

    @abc.abstractmethod
    def coriolis(self, theta, dtheta) -> Float[Array, "n n"]:
        """C(theta, theta') with dM/dt = C + C^T (2)."""

    def coriolis_times(self, theta, dtheta, v) -> Float[Array, " n"]:
        """C(theta, theta') v, the term of (37); arms whose C comes from derivatives of M compute
        it without forming C."""
        return self.coriolis(theta, dtheta) @ v

    @abc.abstractmethod
    def gravity(self, theta) -> Float[Array, " n"]:
        """Gravity vector D(theta)."""

    def joint_limits(self) -> tuple[Float[Array, " n"], Float[Array, " n"]]:
        """(lower, upper) joint limits in rad or m; unlimited by default."""
        inf = jnp.full(self.n_joints, jnp.inf)
        return -inf, inf

    def singularity_margin(self, theta) -> Float[Array, ""]:
        """How far theta is from a configuration where the position Jacobian J (3 x n) loses rank:
        sigma_min(J) / sigma_max(J), dimensionless, in [0, 1], 0 at a singularity (the inverse
        condition number; for n > 3 the task's). Arms with a known closed form override it."""
        J = self.jacobian(theta)
        sigma2 = jnp.linalg.eigvalsh(matmul_small(J, J.T))
        return jnp.sqrt(jnp.maximum(sigma2[0], 0.0) / sigma2[-1])

    def bias(self, theta, dtheta) -> Float[Array, " n"]:
        """C(theta, theta') theta' + D(theta): the torque needed at zero acceleration."""
        return self.coriolis(theta, dtheta) @ dtheta + self.gravity(theta)

    def with_mass_scale(self, scale) -> AbstractArm:
        """This arm with each link's mass and inertia times `scale[i]` (one per joint; `takes_mass_scale`)."""
        raise NotImplementedError(f"{type(self).__name__} has no mass scale")

    def with_payload(self, mass, com=(0.0, 0.0, 0.0)) -> AbstractArm:
        """This arm carrying a point mass at `com` in the tool frame (`takes_payload`)."""
        raise NotImplementedError(f"{type(self).__name__} carries no payload")

    # -- the inertial parameters: (1) is linear in them ------------------------------------------

    def inertial_parameter_names(self) -> tuple[str, ...]:
        """One name per entry of `inertial_parameters` (e.g. for a parameters.csv)."""
        raise NotImplementedError(f"{type(self).__name__} has no linear parametrization of its dynamics; an adaptive "
                                  "law needs an arm from a file, a DH table, a bundled arm or the RTR")

    def inertial_parameters(self) -> Float[Array, " p"]:
        """pi: the parameters in which the dynamics (1) are linear, as one vector."""
        raise NotImplementedError(self.inertial_parameter_names.__doc__)

    def with_inertial_parameters(self, pi) -> AbstractArm:
        """This arm with the inertial parameters `pi` (the kinematics unchanged)."""
        raise NotImplementedError(self.inertial_parameter_names.__doc__)

    def reference_torque(self, theta, dtheta, v, a, pi=None) -> Float[Array, " n"]:
        """M(theta) a + C(theta, theta') v + D(theta): the torque of (37) and of the Slotine-Li law
        for a reference velocity v and acceleration a, with the inertial parameters `pi` (None:
        the arm's own). Linear in pi: Y(theta, theta', v, a) pi, the regressor Y = d/dpi of it
        (`control.regressor`)."""
        arm = self if pi is None else self.with_inertial_parameters(pi)
        return arm.mass_matrix(theta) @ a + arm.coriolis_times(theta, dtheta, v) + arm.gravity(theta)

    def forward_dynamics(self, theta, dtheta, torque) -> Float[Array, " n"]:
        """theta'' from (1)."""
        return solve_small(self.mass_matrix(theta), torque - self.bias(theta, dtheta))
