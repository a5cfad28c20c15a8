"""Figures a person would put in a paper: the paper's Figures 5-12 and the two that go past it."""

from .beyond import erratum_figure, singularity_figure
from .paper_figures import error_figure, trajectory_figure
from .style import save

__all__ = ["error_figure", "erratum_figure", "save", "singularity_figure", "trajectory_figure"]
