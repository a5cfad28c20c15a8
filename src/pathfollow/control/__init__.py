"""Path coordinates xi = (s, q2, q3) (29)-(35), desired motions s_d(t), and the two control
laws: the kinematic controller (36) and the dynamic controller (37)."""

from .dynamic import DynamicController
from .kinematic import FORMULATIONS, KinematicController
from .path_coordinates import (
    consistent_matrix,
    normal_offsets,
    paper_drift,
    paper_matrix,
    path_rates,
)
from .reference import Expression, Linear, Quadratic, Reference

__all__ = [
    "FORMULATIONS",
    "DynamicController",
    "Expression",
    "KinematicController",
    "Linear",
    "Quadratic",
    "Reference",
    "consistent_matrix",
    "normal_offsets",
    "paper_drift",
    "paper_matrix",
    "path_rates",
]
