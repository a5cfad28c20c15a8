"""Studies past the paper, one file each, run by `pathfollow study NAME`: several scenarios of one
question, their data, a figure and a short report."""

from ._robustness import ROBUSTNESS_CASES, RobustnessCase, robustness_study

__all__ = ["ROBUSTNESS_CASES", "RobustnessCase", "robustness_study"]
