"""Studies past the paper, one file each, run by `pathfollow study NAME`: several scenarios of one
question, their data, a figure and a short report."""

from .. import _jax  # noqa: F401  (JAX with 64-bit floats, before any module of this layer)
from ._robustness import ROBUSTNESS_CASES, RobustnessCase, robustness_study

__all__ = ["ROBUSTNESS_CASES", "RobustnessCase", "robustness_study"]
