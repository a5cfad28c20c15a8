"""Tuning: numeric scenario keys (gains, ...) tuned by the gradient of a run's objective through
the whole simulation (reverse mode through diffrax, or the sampled loop's scan), under torque and
error constraints; `pathfollow tune`."""

from .. import _jax  # noqa: F401  (JAX with 64-bit floats, before any module of this layer)
from ._objectives import OBJECTIVES, WIDTH, Constraints, Objective, constraint_values, merit, parse_objective, ratios
from ._optimize import TuneResult, tune
from ._outputs import before_after_figure, objective_figure, summary, write_tune
from ._parameters import Parameter, TuneError, parse_parameter, resolve_parameters, tunable_keys
from ._run import INTEGRALS, Run, integrands, run_case, sample_times

__all__ = [
    "INTEGRALS", "OBJECTIVES", "WIDTH", "Constraints", "Objective", "Parameter", "Run", "TuneError",
    "TuneResult", "before_after_figure", "constraint_values", "integrands", "merit", "objective_figure", "parse_objective",
    "parse_parameter", "ratios", "resolve_parameters", "run_case", "sample_times", "summary", "tunable_keys", "tune",
    "write_tune",
]
