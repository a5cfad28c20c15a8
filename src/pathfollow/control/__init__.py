"""Desired motions xi_d(t) = (s_d(t), q2d, q3d), the two control laws - the kinematic controller
(36) and the dynamic controller (37) - redundancy resolution for arms with n > 3 joints, and the
tool's orientation along the path for arms with n >= 6 joints."""

from .. import _jax  # noqa: F401  (JAX with 64-bit floats, before any module of this layer)
from ._adaptive import AdaptiveController, regressor
from ._dynamic import LAWS, AbstractDynamicController, DynamicController
from ._gains import KD_RATE, STIFF_RATE, Stiffness, damping_gains, inertia_diagonal, stiffness
from ._kinematic import FORMULATIONS, NEAR_PATH, KinematicController
from ._orientation import (
    ORIENTATIONS,
    AbstractOrientationTask,
    FreeOrientation,
    PathOrientation,
    path_angular_velocity,
    so3_exp,
    so3_log,
    tool_rotation_from_rpy,
)
from ._redundancy import (
    SECONDARY,
    AbstractSecondaryObjective,
    AwayFromLimits,
    DampedPseudoInverse,
    Manipulability,
    NoSecondary,
    TowardsPosture,
)
from ._reference import Expression, Linear, Profile, Quadratic, Reference

__all__ = [
    "FORMULATIONS",
    "KD_RATE",
    "LAWS",
    "NEAR_PATH",
    "ORIENTATIONS",
    "SECONDARY",
    "STIFF_RATE",
    "AbstractDynamicController",
    "AbstractOrientationTask",
    "AbstractSecondaryObjective",
    "AdaptiveController",
    "AwayFromLimits",
    "DampedPseudoInverse",
    "DynamicController",
    "Expression",
    "FreeOrientation",
    "KinematicController",
    "Linear",
    "Manipulability",
    "NoSecondary",
    "PathOrientation",
    "Profile",
    "Quadratic",
    "Reference",
    "Stiffness",
    "TowardsPosture",
    "damping_gains",
    "inertia_diagonal",
    "path_angular_velocity",
    "regressor",
    "so3_exp",
    "so3_log",
    "stiffness",
    "tool_rotation_from_rpy",
]
