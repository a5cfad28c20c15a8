"""The closed loop's state: named fields, one module (a PyTree the ODE solver integrates)."""

from __future__ import annotations

import equinox as eqx
from jaxtyping import Array, Float, PyTree


class LoopState(eqx.Module):
    """`plant`: the plant's own state (e.g. `plants.JointState`); `s`, `u`: arc length of the
    foot point and the curve parameter there; `frame`: the path frame's own state (None for
    a pointwise frame such as Frenet); `controller`: the controller's own state (None so far)."""

    plant: PyTree
    s: Float[Array, ""]
    u: Float[Array, ""]
    frame: PyTree = None
    controller: PyTree = None
