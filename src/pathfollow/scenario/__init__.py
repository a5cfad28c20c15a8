"""Scenario files (TOML, DESIGN.md section 3): validated, then built into a closed loop."""

from .build import Built, build
from .expressions import ExpressionError, parse_expression
from .load import BUNDLED, ScenarioError, apply_overrides, bundled_names, load_scenario, to_toml
from .schema import Scenario

__all__ = [
    "BUNDLED",
    "Built",
    "ExpressionError",
    "Scenario",
    "ScenarioError",
    "apply_overrides",
    "build",
    "bundled_names",
    "load_scenario",
    "parse_expression",
    "to_toml",
]
