"""Curves, their Serret-Frenet frames (3)-(6) and the orthogonal projection (7)."""

from .curve import Curve, Frame
from .helix import Helix
from .parametric import ParametricCurve
from .projection import Projection, project

__all__ = ["Curve", "Frame", "Helix", "ParametricCurve", "Projection", "project"]

from .arclength import arc_length, parameter_at_arc_length

__all__ += ["arc_length", "parameter_at_arc_length"]
