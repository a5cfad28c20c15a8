"""Plants: the simulated arm a controller drives - its own state, advanced under a torque,
seen through `measure`. The rigid-body plant simulates an arm model's equations of motion; the
MuJoCo plant the arm's file in MuJoCo; a noisy measurement wraps any plant. `register` adds a plant a scenario's `[plant] engine`
can name."""

from .. import _jax  # noqa: F401  (JAX with 64-bit floats, before any module of this layer)
from ._mujoco import INTEGRATORS, MuJoCoPlant, MuJoCoSimulator
from ._noisy import NoisyMeasurement, NoisyState
from ._plant import AbstractPlant, rk4_steps
from ._registry import PLANTS, register
from ._rigid_body import JointState, RigidBodyPlant

__all__ = ["INTEGRATORS", "PLANTS", "AbstractPlant", "JointState", "MuJoCoPlant", "MuJoCoSimulator",
           "NoisyMeasurement", "NoisyState", "RigidBodyPlant", "register", "rk4_steps"]
