"""Desired motions xi_d(t) = (s_d(t), q2d, q3d) and the two control laws: the kinematic
controller (36) and the dynamic controller (37)."""

from ._dynamic import DynamicController
from ._kinematic import FORMULATIONS, NEAR_PATH, KinematicController
from ._reference import Expression, Linear, Quadratic, Reference

__all__ = ["FORMULATIONS", "NEAR_PATH", "DynamicController", "Expression", "KinematicController", "Linear",
           "Quadratic", "Reference"]
