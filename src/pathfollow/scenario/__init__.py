"""Scenario files (TOML, docs/reference/scenario-keys.md): validated, then built into a closed loop."""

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
from ._expressions import MAX_DEPTH, MAX_LENGTH, MAX_NODES, ExpressionError, Formula, parse_expression
from ._keys import KEY_DOCS, KeyDoc
from ._load import BUNDLED, KIND_KEYS, ScenarioError, apply_overrides, bundled_names, load_scenario, to_toml
from ._schema import Scenario

__all__ = [
    "BUNDLED",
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
    "bundled_names",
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
