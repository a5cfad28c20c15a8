"""Scenario files (TOML, docs/reference/scenario-keys.md): validated, then built into a closed loop."""

from typing import TYPE_CHECKING

from ._expressions import MAX_DEPTH, MAX_LENGTH, MAX_NODES, ExpressionError, Formula, parse_expression
from ._keys import KEY_DOCS, KeyDoc
from ._load import BUNDLED, KIND_KEYS, ScenarioError, apply_overrides, bundled_names, load_scenario, to_toml
from ._numbers import (
    CASE_LEAVES,
    KEY_HELP,
    KEY_PATTERN,
    NUMBERS,
    Number,
    case_items,
    expand,
    key_names,
    leaf_of,
    number_items,
    numbers_of,
    scenario_value,
    sweepable_keys,
    updated,
    with_numbers,
)
from ._schema import Scenario

if TYPE_CHECKING:
    from ._build import (
        Built,
        build,
        build_loop,
        make_arm,
        make_curve,
        make_frame,
        make_reference,
        path_u0,
        plant_arm,
        resolve,
        start_arguments,
    )
    from ._controller import built_of, controller


def __getattr__(name: str):
    # `build` and its kin (_build.py: the objects of the loop, JAX) on first use, JAX with 64-bit floats first:
    # loading and validating a scenario needs no JAX (the command line's bad-input errors, issue 21)
    if name in __all__:
        from .. import _jax  # noqa: F401
        from . import _build, _controller

        return getattr(_controller if name in ("controller", "built_of") else _build, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BUNDLED",
    "CASE_LEAVES",
    "KEY_HELP",
    "KEY_PATTERN",
    "NUMBERS",
    "Number",
    "case_items",
    "expand",
    "key_names",
    "leaf_of",
    "number_items",
    "numbers_of",
    "scenario_value",
    "sweepable_keys",
    "updated",
    "with_numbers",
    "KEY_DOCS",
    "KIND_KEYS",
    "MAX_DEPTH",
    "MAX_LENGTH",
    "MAX_NODES",
    "Built",
    "ExpressionError",
    "Formula",
    "KeyDoc",
    "Scenario",
    "ScenarioError",
    "apply_overrides",
    "build",
    "build_loop",
    "built_of",
    "bundled_names",
    "controller",
    "load_scenario",
    "make_arm",
    "make_curve",
    "make_frame",
    "make_reference",
    "parse_expression",
    "path_u0",
    "plant_arm",
    "resolve",
    "start_arguments",
    "to_toml",
]
