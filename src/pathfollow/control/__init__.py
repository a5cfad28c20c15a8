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
    ArmManipulability,
    AwayFromLimits,
    DampedPseudoInverse,
    HeadingAlongPath,
    Manipulability,
    NoSecondary,
    TowardsPosture,
)
from ._reference import AbstractDesiredMotion, Expression, Linear, Profile, Quadratic, Reference
from ._time_optimal import (
    CONSTRAINT_KINDS,
    Limits,
    NominalPath,
    TimeOptimal,
    TimeOptimalError,
    constraint_fractions,
    nominal_path,
    plan,
    time_optimal_reference,
    torque_coefficients,
)

__all__ = [
    "AbstractDesiredMotion",
    "CONSTRAINT_KINDS",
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
    "ArmManipulability",
    "AwayFromLimits",
    "DampedPseudoInverse",
    "DynamicController",
    "Expression",
    "FreeOrientation",
    "HeadingAlongPath",
    "KinematicController",
    "Limits",
    "Linear",
    "Manipulability",
    "NoSecondary",
    "NominalPath",
    "PathOrientation",
    "Profile",
    "Quadratic",
    "Reference",
    "Stiffness",
    "TimeOptimal",
    "TimeOptimalError",
    "TowardsPosture",
    "constraint_fractions",
    "damping_gains",
    "inertia_diagonal",
    "nominal_path",
    "path_angular_velocity",
    "plan",
    "regressor",
    "so3_exp",
    "so3_log",
    "stiffness",
    "time_optimal_reference",
    "tool_rotation_from_rpy",
    "torque_coefficients",
]
