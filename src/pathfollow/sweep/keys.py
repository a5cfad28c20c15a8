"""The scenario keys a sweep can vary, and where each number goes in the built objects."""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp

ARM_KEYS = ("l2", "l3", "m2", "m3", "g")


def _arm(field: str) -> Callable:
    def set_(case, v):
        case["loop"] = eqx.tree_at(
            lambda l: (getattr(l.plant, field), getattr(l.controller.kinematic.arm, field), getattr(l.controller.model, field)),
            case["loop"], (v, v, v),
        )
    return set_


def _at(get) -> Callable:
    def set_(case, v):
        case["loop"] = eqx.tree_at(get, case["loop"], v)
    return set_


def _vector(get, i: int | None) -> Callable:
    def set_(case, v):
        old = get(case["loop"])
        case["loop"] = eqx.tree_at(get, case["loop"], jnp.full(3, v) if i is None else old.at[i].set(v))
    return set_


def _limit(field: str) -> Callable:
    def set_(case, v):
        case["limits"] = eqx.tree_at(lambda m: getattr(m, field), case["limits"], v)
    return set_


def _item(name: str, i: int | None = None) -> Callable:
    def set_(case, v):
        case[name] = v if i is None else case[name].at[i].set(v)
    return set_


_kp = lambda l: l.controller.kinematic.kp  # noqa: E731
_kd = lambda l: l.controller.kd  # noqa: E731
_ref = lambda l: l.controller.kinematic.reference  # noqa: E731
_curve = lambda l: l.controller.kinematic.curve  # noqa: E731

#: key -> (setter, what it needs: "any", "linear", "quadratic", "helix"; and whether it moves the start)
SWEEPABLE: dict[str, tuple[Callable, str, bool]] = {
    **{f"robot.{k}": (_arm(k), "any", k in ("l2", "l3")) for k in ARM_KEYS},
    "path.radius": (_at(lambda l: _curve(l).radius), "helix", True),
    "path.rise": (_at(lambda l: _curve(l).rise), "helix", True),
    "reference.rate": (_at(lambda l: _ref(l).s_d.c1), "linear", False),
    "reference.c0": (_at(lambda l: _ref(l).s_d.c0), "quadratic", False),
    "reference.c1": (_at(lambda l: _ref(l).s_d.c1), "quadratic", False),
    "reference.c2": (_at(lambda l: _ref(l).s_d.c2), "quadratic", False),
    "reference.q2d": (_at(lambda l: _ref(l).q2d), "any", False),
    "reference.q3d": (_at(lambda l: _ref(l).q3d), "any", False),
    "controller.kp": (_vector(_kp, None), "any", False),
    **{f"controller.kp[{i}]": (_vector(_kp, i), "any", False) for i in range(3)},
    "controller.kd": (_vector(_kd, None), "any", False),
    **{f"controller.kd[{i}]": (_vector(_kd, i), "any", False) for i in range(3)},
    "initial.s0": (_item("s0"), "any", True),
    **{f"initial.offset[{i}]": (_item("offset", i), "any", True) for i in range(2)},
    **{f"initial.dtheta[{i}]": (_item("dtheta", i), "any", False) for i in range(3)},
    "simulation.rtol": (_item("rtol"), "any", False),
    "simulation.atol": (_item("atol"), "any", False),
    "simulation.singular_margin": (_limit("singular_margin"), "any", True),
    "simulation.tube": (_limit("tube"), "any", True),
    "simulation.kappa_min": (_limit("kappa_min"), "any", True),
}


def override_for(key: str, value: float, scenario) -> str:
    """A `--set` item that puts `value` at `key` in `scenario` (for validating grid values)."""
    if "[" in key:
        name, i = key[:-1].split("[")
        section, field = name.split(".")
        current = list(getattr(getattr(scenario, section), field))
        current[int(i)] = float(value)
        return f"{name}={current!r}"
    return f"{key}={float(value)!r}"
