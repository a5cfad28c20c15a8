"""The paper's RTR manipulator (section 5, Fig. 4) in closed form, with the erratum in (41)."""

from __future__ import annotations

from importlib import resources
from typing import ClassVar, Literal

import equinox as eqx
import jax
import jax.numpy as jnp

from .._kinds import PAPER_RTR
from ._arm import AbstractArm, ArmSource
from ._energy import EnergyArm, stick_kinetic_energy

VARIANTS = ("physical", "paper")
#: the MJCF of the paper's RTR, its physical variant, with the numbers of PAPER_RTR
RTR_MJCF = resources.files("pathfollow.robots").joinpath("models/rtr.xml")


class RTR(AbstractArm):
    """Rotation theta1 about the vertical axis, translation theta2 along it, rotation theta3 of the
    last link in the vertical plane; links are homogeneous sticks of lengths l2, l3 and masses
    m2, m3 (paper's values l2 = 0.9 m, l3 = 1 m, m2 = m3 = 20 kg, g = 9.81 m/s^2).

    variant="physical" (default): the Lagrangian of the sticks, M23 = (1/2) m3 l3 cos(theta3),
    C23 = -(1/2) theta3' m3 l3 sin(theta3). variant="paper": (41) exactly as printed,
    M23 = (1/2) m3 l2 l3 cos(theta3), C23 = -(1/2) theta3' m3 l2 l3 sin(theta3) - off by a
    factor l2 and dimensionally wrong (kg m^2 where kg m belongs); kept to reproduce the paper."""

    takes_mass_scale: ClassVar[bool] = True
    closed_form_ik: ClassVar[bool] = True

    variant: Literal["physical", "paper"] = eqx.field(static=True, default="physical")
    l2: float = PAPER_RTR["l2"]
    l3: float = PAPER_RTR["l3"]
    m2: float = PAPER_RTR["m2"]
    m3: float = PAPER_RTR["m3"]
    g: float = PAPER_RTR["g"]

    def __check_init__(self):
        if self.variant not in VARIANTS:
            raise ValueError(f"RTR variant must be one of {VARIANTS}, got {self.variant!r}")

    @property
    def n_joints(self) -> int:
        return 3

    @property
    def source(self) -> ArmSource | None:
        """robots/models/rtr.xml for the physical variant (the printed (41) has no physical counterpart)."""
        return ArmSource(str(RTR_MJCF), "mjcf") if self.variant == "physical" else None

    def with_mass_scale(self, scale) -> RTR:
        """m2, m3 times the scale of joints 2, 3 (the sticks' masses; joint 1 moves no mass of its own)."""
        scale = jnp.asarray(scale, dtype=float)
        return eqx.tree_at(lambda a: (a.m2, a.m3), self, (self.m2 * scale[1], self.m3 * scale[2]))

    @property
    def _k23(self):
        """The coefficient of cos(theta3) in M23: m3 l3 / 2, or m3 l2 l3 / 2 as printed."""
        k = 0.5 * self.m3 * self.l3
        return k * self.l2 if self.variant == "paper" else k

    def fk(self, theta):
        t1, t2, t3 = theta
        rho = self.l3 * jnp.cos(t3) + self.l2
        return jnp.array([jnp.cos(t1) * rho, jnp.sin(t1) * rho, self.l3 * jnp.sin(t3) + t2])

    def body_poses(self, theta):
        """(R, p) of the three bodies in the base frame: the column turned by theta1, link 2
        (theta2 up the column, along its x to the elbow) and link 3 (turned by theta3 about -y at
        the elbow, along its x to the end effector) - the frames of robots/models/rtr.xml."""
        t1, t2, t3 = theta
        c1, s1, c3, s3 = jnp.cos(t1), jnp.sin(t1), jnp.cos(t3), jnp.sin(t3)
        z, o = jnp.zeros_like(t1), jnp.ones_like(t1)
        R1 = jnp.array([[c1, -s1, z], [s1, c1, z], [z, z, o]])
        R3 = R1 @ jnp.array([[c3, z, -s3], [z, o, z], [s3, z, c3]])
        p2 = jnp.stack([z, z, t2])
        elbow = p2 + self.l2 * R1[:, 0]
        return jnp.stack([R1, R1, R3]), jnp.stack([jnp.zeros(3) + z, p2, elbow])

    def jacobian(self, theta):
        t1, _, t3 = theta
        rho = self.l3 * jnp.cos(t3) + self.l2
        s1, c1, s3, c3 = jnp.sin(t1), jnp.cos(t1), jnp.sin(t3), jnp.cos(t3)
        z = jnp.zeros_like(t1)
        return jnp.array(
            [
                [-s1 * rho, z, -c1 * s3 * self.l3],
                [c1 * rho, z, -s1 * s3 * self.l3],
                [z, z + 1.0, c3 * self.l3],
            ]
        )

    def mass_matrix(self, theta):
        t3 = theta[2]
        m2, m3, l2, l3 = self.m2, self.m3, self.l2, self.l3
        c3 = jnp.cos(t3)
        z = jnp.zeros_like(t3)
        M11 = m2 * l2**2 / 3 + m3 * (l2**2 + l3**2 * c3**2 / 3 + l2 * l3 * c3)
        M23 = self._k23 * c3
        return jnp.array(
            [[M11, z, z], [z, z + m2 + m3, M23], [z, M23, z + m3 * l3**2 / 3]]
        )

    def coriolis(self, theta, dtheta):
        t3 = theta[2]
        d1, _, d3 = dtheta
        m3, l2, l3 = self.m3, self.l2, self.l3
        s3, c3 = jnp.sin(t3), jnp.cos(t3)
        h = 0.5 * m3 * l2 * l3 * s3 + m3 * l3**2 * s3 * c3 / 3
        z = jnp.zeros_like(t3)
        return jnp.array(
            [[-d3 * h, z, -d1 * h], [z, z, -d3 * self._k23 * s3], [d1 * h, z, z]]
        )

    def gravity(self, theta):
        t3 = theta[2]
        return jnp.array(
            [0.0 * t3, (self.m2 + self.m3) * self.g + 0.0 * t3, 0.5 * self.g * self.m3 * self.l3 * jnp.cos(t3)]
        )

    def inertial_parameter_names(self) -> tuple[str, ...]:
        return ("m2", "m3")

    def inertial_parameters(self):
        """(m2, m3) [kg]: M, C and D are linear in the link masses (the lengths are kinematics)."""
        return jnp.stack([jnp.asarray(self.m2, dtype=float), jnp.asarray(self.m3, dtype=float)])

    def with_inertial_parameters(self, pi) -> RTR:
        pi = jnp.asarray(pi)
        return eqx.tree_at(lambda a: (a.m2, a.m3), self, (pi[0], pi[1]))

    def singularity_margin(self, theta):
        """min(|sin theta3|, |l3 cos theta3 + l2| / (l2 + l3)): zero exactly at the two singular
        configurations named in section 5 (det J = -(l3 cos theta3 + l2) l3 sin theta3)."""
        t3 = theta[2]
        return jnp.minimum(
            jnp.abs(jnp.sin(t3)), jnp.abs(self.l3 * jnp.cos(t3) + self.l2) / (self.l2 + self.l3)
        )

    def inverse_kinematics(self, p, elbow: Literal["up", "down"] = "up"):
        """theta with fk(theta) = p; elbow "up" takes theta3 in (0, pi), "down" in (-pi, 0).

        Returns theta and whether p is reachable: |rho - l2| <= l3 with rho = sqrt(x^2 + y^2)
        (the branch rho > 0 of theta1 = atan2(y, x))."""
        p = jnp.asarray(p, dtype=float)
        rho = jnp.hypot(p[0], p[1])
        c3 = (rho - self.l2) / self.l3
        reachable = (jnp.abs(c3) <= 1.0) & (rho > 0)
        sign = 1.0 if elbow == "up" else -1.0
        t3 = sign * jnp.arccos(jnp.clip(c3, -1.0, 1.0))
        t1 = jnp.arctan2(p[1], p[0])
        t2 = p[2] - self.l3 * jnp.sin(t3)
        return jnp.array([t1, t2, t3]), reachable


def rtr_as_sticks(l2=PAPER_RTR["l2"], l3=PAPER_RTR["l3"], m2=PAPER_RTR["m2"], m3=PAPER_RTR["m3"],
                  g=PAPER_RTR["g"]) -> EnergyArm:
    """The RTR's link geometry as an `EnergyArm`: stick 2 from the axis (0, 0, theta2) to the
    elbow, stick 3 from the elbow to the end-effector; energies from the end points only."""

    def ends(theta):
        t1, t2, t3 = theta
        a2 = jnp.array([0.0 * t1, 0.0 * t1, t2])
        b2 = jnp.array([l2 * jnp.cos(t1), l2 * jnp.sin(t1), t2])
        rho = l3 * jnp.cos(t3) + l2
        b3 = jnp.array([jnp.cos(t1) * rho, jnp.sin(t1) * rho, l3 * jnp.sin(t3) + t2])
        return a2, b2, b3

    def kinetic(theta, dtheta):
        a2, b2, b3 = jax.jvp(ends, (theta,), (dtheta,))[1]
        return stick_kinetic_energy(m2, a2, b2) + stick_kinetic_energy(m3, b2, b3)

    def potential(theta):
        a2, b2, b3 = ends(theta)
        return g * (m2 * (a2[2] + b2[2]) / 2 + m3 * (b2[2] + b3[2]) / 2)

    return EnergyArm(dof=3, position=lambda th: ends(th)[2], kinetic=kinetic, potential=potential)
