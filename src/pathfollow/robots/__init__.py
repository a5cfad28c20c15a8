"""Arms: the protocol (1), the paper's RTR in closed form (section 5), and a generic arm whose
dynamics come from its kinetic and potential energy by automatic differentiation."""

from .arm import Arm
from .energy import EnergyArm, stick_kinetic_energy
from .rtr import RTR, rtr_as_sticks

__all__ = ["Arm", "EnergyArm", "RTR", "rtr_as_sticks", "stick_kinetic_energy"]
