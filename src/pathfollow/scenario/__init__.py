"""Scenario files (TOML, docs/reference/scenario-keys.md): validated, then built into a closed loop."""

import importlib
from typing import TYPE_CHECKING

from ._bundled import BUNDLED, bundled_names
from ._keys import KEY_DOCS, KeyDoc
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
    from ._expressions import MAX_DEPTH, MAX_LENGTH, MAX_NODES, ExpressionError, Formula, parse_expression
    from ._load import KIND_KEYS, ScenarioError, apply_overrides, load_scenario, to_toml
    from ._schema import Scenario

#: the names imported on first use, by the module that defines them: the schema and loader (pydantic, 0.2 s:
#: not for `pathfollow --help` or `scenarios`, issue 21), the expressions' parser, and the objects of the loop
#: (_build.py, _controller.py: JAX, with 64-bit floats first; a scenario is read and validated without JAX)
_LAZY = {
    **dict.fromkeys(("KIND_KEYS", "ScenarioError", "apply_overrides", "load_scenario", "to_toml"), "_load"),
    "Scenario": "_schema",
    **dict.fromkeys(("MAX_DEPTH", "MAX_LENGTH", "MAX_NODES", "ExpressionError", "Formula", "parse_expression"),
                    "_expressions"),
    **dict.fromkeys(("Built", "build", "build_loop", "make_arm", "make_curve", "make_frame", "make_reference",
                     "path_u0", "plant_arm", "resolve", "start_arguments"), "_build"),
    **dict.fromkeys(("built_of", "controller"), "_controller"),
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if module in ("_build", "_controller"):
        from .. import _jax  # noqa: F401
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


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
