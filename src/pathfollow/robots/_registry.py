"""The arms a scenario's `[robot] model` names: `ARMS`, filled with the built-in ones here, and
`register` for new ones (docs/design.md, "An arm"; tests/test_extension.py).

A factory is called with the [robot] keys its kind takes (`keys`), each as the scenario gives it
(numbers as Python floats, lists as lists; the defaults filled in), and returns an `AbstractArm`.
Make the numbers arrays in the arm (`jnp.asarray`), so that scenarios differing only in numbers
share one compiled program."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import equinox as eqx
import jax.numpy as jnp

from .._kinds import ARMS
from .._registry import Kind
from ._arm import AbstractArm
from ._bundled import panda, tiago, ur5, xarm7
from ._dh import from_dh
from ._load import from_mjcf, from_urdf
from ._rtr import RTR


def register(name: str, factory: Callable[..., AbstractArm], *, keys=(), defaults: Mapping[str, Any] | None = None,
             required=(), doc: str = "", replace: bool = False) -> Kind:
    """Make `[robot] model = name` build `factory(**keys)`: `keys` are the [robot] keys it takes
    besides `model` (its own, any names, or the schema's, e.g. tool_offset, g), `defaults` those
    filled in when left out, `required` those that must be given. Any other [robot] key is bad
    input for it. Returns the registered `Kind`."""
    return ARMS.register(name, factory, keys=keys, defaults=defaults, required=required, doc=doc, replace=replace)


def _num(x):
    return jnp.asarray(float(x))


def _rtr(variant, l2, l3, m2, m3, g):
    return RTR(variant=variant, l2=_num(l2), l3=_num(l3), m2=_num(m2), m3=_num(m3), g=_num(g))


def _file(read):
    def make(file, end_effector, tool_offset=None, locked=None, balance_inertia=False):
        return read(file, end_effector=end_effector, tool_offset=tuple(tool_offset or (0.0, 0.0, 0.0)), locked=locked,
                    balance_inertia=bool(balance_inertia))

    return make


def _dh(joints, convention, g, tool_offset=None, tool_rotation=None):
    return from_dh([row if isinstance(row, dict) else row.model_dump() for row in joints], convention=convention, gravity=g,
                   tool_offset=tuple(tool_offset or (0.0, 0.0, 0.0)), tool_rotation=tool_rotation)


def _bundled(make):
    def bundled(tool_offset=None):
        arm = make()
        if tool_offset is not None:
            arm = eqx.tree_at(lambda a: a.tool_offset, arm, jnp.asarray(tool_offset, dtype=float))
        return arm

    return bundled


_urdf, _mjcf = _file(from_urdf), _file(from_mjcf)
_panda, _ur5, _xarm7, _tiago = _bundled(panda), _bundled(ur5), _bundled(xarm7), _bundled(tiago)
# the built-in kinds are declared, with these factories by name, in pathfollow/_kinds.py (a leaf:
# the schema validates a scenario without JAX)
