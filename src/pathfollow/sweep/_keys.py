"""The scenario keys a sweep can vary, and where each number goes in a case: the closed loop (the
plant's arm and the controller's model, the frame, the reference, the gains), the start, or the
numerical choices. Keys with a joint index (`controller.kd[i]`, `initial.dtheta[i]`) exist for
each joint of the built arm."""

from __future__ import annotations

import dataclasses
import re
import tomllib
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp

from ..scenario import plant_arm

ARM_KEYS = ("l2", "l3", "m2", "m3", "g")


@dataclasses.dataclass(frozen=True)
class Key:
    """A sweepable key: `apply(case, value)` sets it in a case (a dict of loop, start, plant
    numbers and numerics); `needs` is what the base scenario must be ("any", "linear",
    "quadratic", "helix", "rtr", "frenet", "payload": an arm that carries one, "noise": a
    measured plant with noise, "adaptive": law = "adaptive")."""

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


def _plant(name: str, i: int | None = None, size: int = 1) -> Callable:
    """A number of the plant's arm (`scenario.plant_arm`): the arm is rebuilt from the robot's
    by `finish_case` (an absent base value starts from no payload / unit scale)."""

    def set_(case, v):
        base = case[name]
        if base is None:
            base = jnp.zeros(3) if name == "payload_com" else jnp.ones(size) if name == "mass_scale" else jnp.asarray(0.0)
        case[name] = jnp.full(jnp.shape(base), v) if i is None else base.at[i].set(v)
        case["plant_changed"] = True
    return set_


def _seed(case, v):
    """The noise's seed: the key as `plants.NoisyMeasurement.seeded` makes it (the same draws as a
    single run with plant.seed = v)."""
    key = jax.random.key_data(jax.random.key(jnp.asarray(v).astype(jnp.uint32)))
    case["loop"] = eqx.tree_at(lambda l: l.plant.key, case["loop"], key)


def finish_case(case) -> None:
    """After the keys: a case whose plant numbers changed gets its plant's arm rebuilt from the
    robot's (`scenario.plant_arm`; inside a noisy measurement where there is one)."""
    if not case.pop("plant_changed", False):
        return
    arm = plant_arm(case["arm"], case["mass_scale"], case["payload_mass"], case["payload_com"])
    loop = case["loop"]
    where = (lambda l: l.plant.plant.arm) if hasattr(loop.plant, "plant") else (lambda l: l.plant.arm)
    case["loop"] = eqx.tree_at(where, loop, arm)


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
        "plant.mass_scale": Key(_plant("mass_scale", None, n_joints)),
        **{f"plant.mass_scale[{i}]": Key(_plant("mass_scale", i, n_joints)) for i in range(n_joints)},
        "plant.payload.mass": Key(_plant("payload_mass"), "payload"),
        **{f"plant.payload.com[{i}]": Key(_plant("payload_com", i), "payload") for i in range(3)},
        "plant.seed": Key(_seed, "noise"),
        "controller.gamma": Key(_vector(lambda l: l.controller.gamma, None), "adaptive"),
    }


#: the keys' shapes, for the command line's help and for checking a --grid before the arm is built
KEY_PATTERN = re.compile(
    r"^(robot\.(l2|l3|m2|m3|g)|path\.(radius|rise)|reference\.(rate|c0|c1|c2|q2d|q3d)|controller\.(kp|kd)"
    r"|controller\.kp\[[0-2]\]|controller\.kd\[\d+\]|initial\.s0|initial\.offset\[[01]\]|initial\.dtheta\[\d+\]"
    r"|simulation\.(rtol|atol|singular_margin|tube|kappa_min)|plant\.mass_scale(\[\d+\])?|plant\.payload\.mass"
    r"|plant\.payload\.com\[[0-2]\]|plant\.seed|controller\.gamma)$"
)
KEY_HELP = ("robot.l2/l3/m2/m3/g, path.radius/rise, reference.rate/c0/c1/c2/q2d/q3d, controller.kp, kp[0..2], "
            "controller.kd, kd[i] (one per joint), initial.s0, initial.offset[0|1], initial.dtheta[i], "
            "simulation.rtol/atol/singular_margin/tube/kappa_min, plant.mass_scale, mass_scale[i], plant.payload.mass, "
            "payload.com[0..2], plant.seed, controller.gamma")


def override_for(key: str, value: float, scenario) -> str:
    """A `--set` item that puts `value` at `key` in `scenario` (for validating grid values)."""
    if key == "plant.seed" and float(value) == int(value):
        return f"plant.seed={int(value)}"
    if key.startswith("plant.payload."):
        payload = scenario.plant.payload
        mass, com = (0.0, [0.0, 0.0, 0.0]) if payload is None else (payload.mass, list(payload.com))
        if key == "plant.payload.mass":
            mass = float(value)
        else:
            com[int(key[-2])] = float(value)
        return f"plant.payload={{mass = {mass!r}, com = {com!r}}}"
    if "[" in key:
        name, i = key[:-1].split("[")
        section, field = name.split(".")
        current = getattr(getattr(scenario, section), field)
        n = len(scenario.controller.kd)  # the resolved scenario: one K_d per joint
        current = [1.0] * n if current is None else list(current) * (n if len(current) == 1 else 1)
        current[int(i)] = float(value)
        return f"{name}={current!r}"
    return f"{key}={float(value)!r}"


def case_overrides(scenario, values: dict[str, float]) -> list[str]:
    """The `--set` items that make `scenario` (the sweep's resolved base) one case of the sweep,
    `values` its swept keys' values: one item per scenario key, keys indexing the same list (or
    the payload) merged into one."""
    items: dict[str, str] = {}
    for key, value in values.items():
        item = override_for(key, value, scenario)
        name, _, text = item.partition("=")
        if name in items:  # a second index into the same list, or the payload's mass and com
            merged, new = tomllib.loads(f"v = {items[name]}")["v"], tomllib.loads(f"v = {text}")["v"]
            if key == "plant.payload.mass":
                merged["mass"] = new["mass"]
            else:
                i = int(key[key.index("[") + 1:-1])
                target, source = (merged["com"], new["com"]) if isinstance(new, dict) else (merged, new)
                target[i] = source[i]
            text = _toml_value(merged)
        items[name] = text
    return [f"{name}={text}" for name, text in items.items()]


def _toml_value(value) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    return repr(value)
