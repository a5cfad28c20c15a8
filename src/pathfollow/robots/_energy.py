"""A generic arm from its energies: M = d^2 K / d theta'^2, C from Christoffel symbols,
D = dV/d theta - the Lagrangian route to (1), by automatic differentiation."""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp

from ._arm import AbstractArm


def stick_kinetic_energy(mass, v_a, v_b):
    """Kinetic energy of a homogeneous rigid stick whose end points move with v_a and v_b.

    The velocity of a rigid stick is affine along it, so (1/2)(m/L) int |v|^2 = (m/6)(|v_a|^2 +
    v_a.v_b + |v_b|^2) exactly (no rotation about the stick's own axis is stored)."""
    return mass / 6.0 * (jnp.dot(v_a, v_a) + jnp.dot(v_a, v_b) + jnp.dot(v_b, v_b))


def christoffel_coriolis(mass_matrix, theta, dtheta):
    """C(theta, theta') = sum_k c_ijk theta'_k with the Christoffel symbols of M,
    c_ijk = (1/2)(dM_ij/dtheta_k + dM_ik/dtheta_j - dM_jk/dtheta_i): M' - 2C is skew-symmetric (2)."""
    dM = jax.jacfwd(mass_matrix)(theta)  # dM[i, j, k] = dM_ij / dtheta_k
    c = 0.5 * (dM + jnp.transpose(dM, (0, 2, 1)) - jnp.transpose(dM, (2, 1, 0)))
    return c @ dtheta


def christoffel_coriolis_times(mass_matrix, theta, dtheta, v):
    """C(theta, theta') v without the Christoffel tensor: with c_ijk as in `christoffel_coriolis`,
    C v = (1/2)(M' v + (d_v M) theta' - grad_theta(v^T M theta')), M' and d_v M directional
    derivatives of M along theta' and v - two jvps and one gradient of M instead of n."""
    _, dM_dtheta = jax.jvp(mass_matrix, (theta,), (dtheta,))
    _, dM_v = jax.jvp(mass_matrix, (theta,), (v,))
    grad = jax.grad(lambda th: v @ mass_matrix(th) @ dtheta)(theta)
    return 0.5 * (dM_dtheta @ v + dM_v @ dtheta - grad)


class EnergyArm(AbstractArm):
    """An arm given by p = k(theta), kinetic energy K(theta, theta') (quadratic in theta') and
    potential energy V(theta).

    M_ij = d^2K/dtheta'_i dtheta'_j;  C_ij = sum_k c_ijk theta'_k with the Christoffel symbols
    c_ijk = (1/2)(dM_ij/dtheta_k + dM_ik/dtheta_j - dM_jk/dtheta_i), which makes M' - 2C
    skew-symmetric (2);  D = dV/dtheta."""

    dof: int = eqx.field(static=True)
    position: Callable = eqx.field(static=True)
    kinetic: Callable = eqx.field(static=True)
    potential: Callable = eqx.field(static=True)

    @property
    def n_joints(self) -> int:
        return self.dof

    def fk(self, theta):
        return self.position(theta)

    def mass_matrix(self, theta):
        zero = jnp.zeros(self.dof)
        return jax.hessian(lambda dq: self.kinetic(theta, dq))(zero)

    def coriolis(self, theta, dtheta):
        return christoffel_coriolis(self.mass_matrix, theta, dtheta)

    def coriolis_times(self, theta, dtheta, v):
        return christoffel_coriolis_times(self.mass_matrix, theta, dtheta, v)

    def gravity(self, theta):
        return jax.grad(self.potential)(theta)
