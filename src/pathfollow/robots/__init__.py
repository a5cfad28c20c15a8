"""Arm models: the base class (1), (33)-(34), the paper's RTR in closed form (section 5), and a
generic arm whose dynamics come from its kinetic and potential energy by automatic
differentiation."""

from ._arm import AbstractArm
from ._energy import EnergyArm, stick_kinetic_energy
from ._rtr import RTR, rtr_as_sticks

__all__ = ["AbstractArm", "EnergyArm", "RTR", "rtr_as_sticks", "stick_kinetic_energy"]
