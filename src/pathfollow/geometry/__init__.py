"""Curves, their Serret-Frenet apparatus (3)-(6), adapted path frames with the path
kinematics in them, the orthogonal projection (7) and arc length; `register_frame` adds a
frame a scenario's `[path] frame` can name."""

from .. import _jax  # noqa: F401  (JAX with 64-bit floats, before any module of this layer)
from ._arclength import arc_length, parameter_at_arc_length
from ._curve import AbstractCurve, FrenetSerret
from ._foot import PROJECTIONS, AbstractFoot, FreeFoot, OrthogonalFoot, make_foot
from ._frames import ZERO_BAND, AbstractPathFrame, FrenetFrame, PathPoint, frame_range
from ._helix import Helix
from ._linalg import dot_small, inverse_small, matmul_small, solve_small
from ._line import Line
from ._paper_form import paper_drift, paper_matrix
from ._parametric import ParametricCurve
from ._projection import Projection, project
from ._registry import FRAMES, register_frame
from ._rotation_minimizing import TRANSPORT_POINTS, RotationMinimizingFrame
from ._segments import ArcMove, LineMove, Segments
from ._spline import SmoothingSpline, Spline, Waypoints

__all__ = [
    "FRAMES",
    "PROJECTIONS",
    "TRANSPORT_POINTS",
    "ZERO_BAND",
    "AbstractCurve",
    "AbstractFoot",
    "AbstractPathFrame",
    "ArcMove",
    "FreeFoot",
    "FrenetFrame",
    "FrenetSerret",
    "Helix",
    "Line",
    "LineMove",
    "OrthogonalFoot",
    "ParametricCurve",
    "PathPoint",
    "Projection",
    "RotationMinimizingFrame",
    "Segments",
    "SmoothingSpline",
    "Spline",
    "Waypoints",
    "arc_length",
    "frame_range",
    "dot_small",
    "inverse_small",
    "matmul_small",
    "make_foot",
    "paper_drift",
    "paper_matrix",
    "parameter_at_arc_length",
    "project",
    "register_frame",
    "solve_small",
]
