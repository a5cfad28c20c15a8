"""Plants: the simulated arm a controller drives - its own state, advanced under a torque,
seen through `measure`. The rigid-body plant simulates an arm model's equations of motion; the
MuJoCo plant the arm's file in MuJoCo (a mobile base: its wheels in contact with a floor); a noisy
measurement wraps any plant. `register` adds a plant a scenario's `[plant] engine`
can name."""

from .. import _jax  # noqa: F401  (JAX with 64-bit floats, before any module of this layer)
from ._mujoco import INTEGRATORS, MuJoCoPlant, MuJoCoSimulator
from ._noisy import NoisyMeasurement, NoisyState
from ._plant import AbstractPlant, rk4_steps
from ._registry import PLANTS, register
from ._rigid_body import JointState, RigidBodyPlant
from ._wheeled import WheeledMuJoCoPlant, WheeledSimulator, WheeledState, wheeled_mjcf

__all__ = ["INTEGRATORS", "PLANTS", "AbstractPlant", "JointState", "MuJoCoPlant", "MuJoCoSimulator",
           "NoisyMeasurement", "NoisyState", "RigidBodyPlant", "WheeledMuJoCoPlant", "WheeledSimulator", "WheeledState",
           "register", "rk4_steps", "wheeled_mjcf"]
