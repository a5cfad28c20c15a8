"""The path frames a scenario's `[path] frame` names: `FRAMES`, filled with the built-in ones,
and `register_frame` for new ones (docs/design.md, "A frame"; tests/test_extension.py).

A factory is called as `factory(curve, tube=..., u0=..., kappa_min=..., **keys)`: the path's
curve (any `AbstractCurve`), the tube (`[simulation] tube`), the curve parameter where s = 0 and
`[simulation] kappa_min` (0-d arrays; take what the frame needs, `**_` for the rest), and the
[path] keys its kind takes, as the scenario gives them. It returns an `AbstractPathFrame`; a
ValueError "key: message" is bad input naming that key."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import jax.numpy as jnp

from .._kinds import FRAMES
from .._registry import Kind
from ._frames import AbstractPathFrame, FrenetFrame
from ._rotation_minimizing import RotationMinimizingFrame


def register_frame(name: str, factory: Callable[..., AbstractPathFrame], *, keys=(),
                   defaults: Mapping[str, Any] | None = None, required=(), doc: str = "", replace: bool = False) -> Kind:
    """Make `[path] frame = name` build `factory(curve, tube=, u0=, kappa_min=, **keys)`; `keys`:
    the [path] keys it takes besides the curve's (its own names), `defaults`, `required` as for
    `robots.register`. Returns the registered `Kind`."""
    return FRAMES.register(name, factory, keys=keys, defaults=defaults, required=required, doc=doc, replace=replace)


def _frenet(curve, tube, u0, kappa_min):
    return FrenetFrame(curve=curve, tube=tube, kappa_min=kappa_min)


def _rotation_minimizing(curve, tube, u0, kappa_min, normal=None):
    try:
        return RotationMinimizingFrame(curve=curve, tube=tube, u_ref=u0,
                                       normal=None if normal is None else jnp.asarray(normal, dtype=float))
    except ValueError as err:
        raise ValueError(f"normal: {err}") from None


# the built-in kinds are declared, with these factories by name, in pathfollow/_kinds.py
