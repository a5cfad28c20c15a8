"""One look for every figure (matplotlib, PNG and SVG); the backend is left to the caller."""

from ._style import PANEL_COLOURS, PATH_COLOUR, RC, figure, save

__all__ = ["PANEL_COLOURS", "PATH_COLOUR", "RC", "figure", "save"]
