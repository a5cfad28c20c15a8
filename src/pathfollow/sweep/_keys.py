"""The scenario keys a sweep can vary, and where each number goes in a case: the closed loop (the
plant's arm and the controller's model, the frame, the reference, the gains), the start, or the
numerical choices. Keys with a joint index (`controller.kd[i]`, `initial.dtheta[i]`) exist for
each joint of the built arm."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp

ARM_KEYS = ("l2", "l3", "m2", "m3", "g")


@dataclasses.dataclass(frozen=True)
class Key:
    """A sweepable key: `apply(case, value)` sets it in a case (a dict of loop, start and
    numerics); `needs` is what the base scenario must be ("any", "linear", "quadratic", "helix",
    "rtr", "frenet")."""

    apply: Callable
    needs: str = "any"


def _arm(field: str) -> Callable:
    """The RTR's numbers: the robot is both the plant's arm and the controller's model."""

    def set_(case, v):
        case["loop"] = eqx.tree_at(
            lambda l: (getattr(l.plant.arm, field), getattr(l.controller.model, field)), case["loop"], (v, v)
        )
    return set_


def _at(get) -> Callable:
    def set_(case, v):
        case["loop"] = eqx.tree_at(get, case["loop"], v)
    return set_


def _vector(get, i: int | None) -> Callable:
    def set_(case, v):
        old = get(case["loop"])
        case["loop"] = eqx.tree_at(get, case["loop"], jnp.full(old.shape, v) if i is None else old.at[i].set(v))
    return set_


def _item(name: str, i: int | None = None) -> Callable:
    def set_(case, v):
        case[name] = v if i is None else case[name].at[i].set(v)
    return set_


_kp = lambda l: l.controller.kinematic.kp  # noqa: E731
_kd = lambda l: l.controller.kd  # noqa: E731
_ref = lambda l: l.controller.kinematic.reference  # noqa: E731
_frame = lambda l: l.controller.kinematic.frame  # noqa: E731


def sweepable_keys(n_joints: int) -> dict[str, Key]:
    """Every sweepable key of a scenario whose arm has `n_joints` joints."""
    return {
        **{f"robot.{k}": Key(_arm(k), "rtr") for k in ARM_KEYS},
        "path.radius": Key(_at(lambda l: _frame(l).curve.radius), "helix"),
        "path.rise": Key(_at(lambda l: _frame(l).curve.rise), "helix"),
        "reference.rate": Key(_at(lambda l: _ref(l).s_d.c1), "linear"),
        "reference.c0": Key(_at(lambda l: _ref(l).s_d.c0), "quadratic"),
        "reference.c1": Key(_at(lambda l: _ref(l).s_d.c1), "quadratic"),
        "reference.c2": Key(_at(lambda l: _ref(l).s_d.c2), "quadratic"),
        "reference.q2d": Key(_at(lambda l: _ref(l).q2d)),
        "reference.q3d": Key(_at(lambda l: _ref(l).q3d)),
        "controller.kp": Key(_vector(_kp, None)),
        **{f"controller.kp[{i}]": Key(_vector(_kp, i)) for i in range(3)},
        "controller.kd": Key(_vector(_kd, None)),
        **{f"controller.kd[{i}]": Key(_vector(_kd, i)) for i in range(n_joints)},
        "initial.s0": Key(_item("s0")),
        **{f"initial.offset[{i}]": Key(_item("offset", i)) for i in range(2)},
        **{f"initial.dtheta[{i}]": Key(_item("dtheta", i)) for i in range(n_joints)},
        "simulation.rtol": Key(_item("rtol")),
        "simulation.atol": Key(_item("atol")),
        "simulation.singular_margin": Key(_at(lambda l: l.controller.singular_margin)),
        "simulation.tube": Key(_at(lambda l: _frame(l).tube)),
        "simulation.kappa_min": Key(_at(lambda l: _frame(l).kappa_min), "frenet"),
    }


#: the keys' shapes, for the command line's help and for checking a --grid before the arm is built
KEY_PATTERN = re.compile(
    r"^(robot\.(l2|l3|m2|m3|g)|path\.(radius|rise)|reference\.(rate|c0|c1|c2|q2d|q3d)|controller\.(kp|kd)"
    r"|controller\.kp\[[0-2]\]|controller\.kd\[\d+\]|initial\.s0|initial\.offset\[[01]\]|initial\.dtheta\[\d+\]"
    r"|simulation\.(rtol|atol|singular_margin|tube|kappa_min))$"
)
KEY_HELP = ("robot.l2/l3/m2/m3/g, path.radius/rise, reference.rate/c0/c1/c2/q2d/q3d, controller.kp, kp[0..2], "
            "controller.kd, kd[i] (one per joint), initial.s0, initial.offset[0|1], initial.dtheta[i], "
            "simulation.rtol/atol/singular_margin/tube/kappa_min")


def override_for(key: str, value: float, scenario) -> str:
    """A `--set` item that puts `value` at `key` in `scenario` (for validating grid values)."""
    if "[" in key:
        name, i = key[:-1].split("[")
        section, field = name.split(".")
        current = list(getattr(getattr(scenario, section), field))
        current[int(i)] = float(value)
        return f"{name}={current!r}"
    return f"{key}={float(value)!r}"
