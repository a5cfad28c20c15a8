"""Desired motions xi_d(t) = (s_d(t), q2d, q3d), the two control laws - the kinematic controller
(36) and the dynamic controller (37) - and redundancy resolution for arms with n > 3 joints."""

from ._dynamic import DynamicController
from ._kinematic import FORMULATIONS, NEAR_PATH, KinematicController
from ._redundancy import (
    SECONDARY,
    AbstractSecondaryObjective,
    AwayFromLimits,
    DampedPseudoInverse,
    Manipulability,
    NoSecondary,
    TowardsPosture,
)
from ._reference import Expression, Linear, Quadratic, Reference

__all__ = ["FORMULATIONS", "NEAR_PATH", "SECONDARY", "AbstractSecondaryObjective", "AwayFromLimits",
           "DampedPseudoInverse", "DynamicController", "Expression", "KinematicController", "Linear", "Manipulability",
           "NoSecondary", "Quadratic", "Reference", "TowardsPosture"]
