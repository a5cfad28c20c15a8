"""One look for every figure (matplotlib, PNG and SVG), and the figure of one run; the backend is
left to the caller."""

from ._projection import projection_figure
from ._run import frames_figure, run_figure
from ._style import PANEL_COLOURS, PATH_COLOUR, RC, figure, save
from ._time_optimal import time_optimal_figure

__all__ = ["PANEL_COLOURS", "PATH_COLOUR", "RC", "figure", "frames_figure", "projection_figure", "run_figure",
           "save", "time_optimal_figure"]
