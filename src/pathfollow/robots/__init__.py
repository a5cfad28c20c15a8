"""Arm models: the base class (1), (33)-(34), the paper's RTR in closed form (section 5), a
generic arm whose dynamics come from its kinetic and potential energy by automatic
differentiation, and any fixed-base arm of revolute and prismatic joints (`TreeArm`, its M by the
composite-rigid-body algorithm and C theta' + D by recursive Newton-Euler) read from a URDF or
MJCF file or a Denavit-Hartenberg table, with three bundled arms; `register` adds an arm a
scenario's `[robot] model` can name."""

from .. import _jax  # noqa: F401  (JAX with 64-bit floats, before any module of this layer)
from .._kinds import GRAVITY, PAPER_RTR
from ._arm import AbstractArm, ArmSource
from ._bundled import TIAGO_HOME, bundled_file, example_robot_data_file, panda, tiago, tiago_file, ur5, xarm7
from ._dh import DHRow, from_dh
from ._energy import EnergyArm, christoffel_coriolis, christoffel_coriolis_times, stick_kinetic_energy
from ._ik import damped_least_squares
from ._load import (
    ArmFileError,
    MissingMeshWarning,
    from_mjcf,
    from_mjmodel,
    from_urdf,
    mesh_root,
    mujoco_model,
    mujoco_spec,
    resolve_mesh,
)
from ._mobile import BASE_OBSERVABLES, BaseError, DifferentialDrive, differential_drive, platform_from_urdf
from ._registry import ARMS, register
from ._rtr import RTR, RTR_MJCF, rtr_as_sticks
from ._tree import TreeArm
from ._visual import MAX_FACES, LinkMesh, capsule, file_meshes, rtr_meshes, stick_meshes, tool_meshes

__all__ = [
    "ARMS",
    "BASE_OBSERVABLES",
    "BaseError",
    "DifferentialDrive",
    "GRAVITY",
    "PAPER_RTR",
    "RTR_MJCF",
    "TIAGO_HOME",
    "AbstractArm",
    "ArmSource",
    "LinkMesh",
    "MAX_FACES",
    "ArmFileError",
    "DHRow",
    "EnergyArm",
    "MissingMeshWarning",
    "RTR",
    "TreeArm",
    "bundled_file",
    "capsule",
    "christoffel_coriolis",
    "christoffel_coriolis_times",
    "damped_least_squares",
    "differential_drive",
    "example_robot_data_file",
    "file_meshes",
    "from_dh",
    "from_mjcf",
    "from_mjmodel",
    "from_urdf",
    "mesh_root",
    "mujoco_model",
    "mujoco_spec",
    "panda",
    "platform_from_urdf",
    "register",
    "resolve_mesh",
    "rtr_as_sticks",
    "rtr_meshes",
    "stick_kinetic_energy",
    "stick_meshes",
    "tiago",
    "tiago_file",
    "tool_meshes",
    "ur5",
    "xarm7",
]
