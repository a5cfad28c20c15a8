"""The scenario keys a sweep can vary, and where each number goes in a case: the closed loop (the
plant's arm and the controller's model, the frame, the reference, the gains), the start, or the
numerical choices. Keys with a joint index (`controller.kd[i]`, `initial.dtheta[i]`) exist for
each joint of the built arm.

JAX and equinox are imported by the setters when they run, not here: the list of keys (the
command line's --grid help, the check of a --grid) needs no JAX (issue 21)."""

from __future__ import annotations

import dataclasses
import re
import tomllib
from collections.abc import Callable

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
        import equinox as eqx

        case["loop"] = eqx.tree_at(
            lambda l: (getattr(l.plant.arm, field), getattr(l.controller.model, field)), case["loop"], (v, v)
        )
    return set_


def _platform(field: str) -> Callable:
    """A mobile base's number (`robots.DifferentialDrive.with_platform`): in the plant's arm, the
    controller's model and the robot's arm that a plant key rebuilds the plant from."""

    def set_(case, v):
        import equinox as eqx

        loop = case["loop"]
        plant = (lambda l: l.plant.plant.arm) if hasattr(loop.plant, "plant") else (lambda l: l.plant.arm)
        new = lambda m: m.with_platform(**{field: v})  # noqa: E731
        case["loop"] = eqx.tree_at(lambda l: (plant(l), l.controller.model), loop,
                                   (new(plant(loop)), new(loop.controller.model)))
        if case.get("arm") is not None:
            case["arm"] = new(case["arm"])
    return set_


def _at(get) -> Callable:
    def set_(case, v):
        import equinox as eqx

        case["loop"] = eqx.tree_at(get, case["loop"], v)
    return set_


def _vector(get, i: int | None) -> Callable:
    def set_(case, v):
        import equinox as eqx
        import jax.numpy as jnp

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
        import jax.numpy as jnp

        base = case[name]
        if base is None:
            base = jnp.zeros(3) if name == "payload_com" else jnp.ones(size) if name == "mass_scale" else jnp.asarray(0.0)
        case[name] = jnp.full(jnp.shape(base), v) if i is None else base.at[i].set(v)
        case["plant_changed"] = True
    return set_


def _seed(case, v):
    """The noise's seed: the key as `plants.NoisyMeasurement.seeded` makes it (the same draws as a
    single run with plant.seed = v)."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    key = jax.random.key_data(jax.random.key(jnp.asarray(v).astype(jnp.uint32)))
    case["loop"] = eqx.tree_at(lambda l: l.plant.key, case["loop"], key)


def finish_case(case) -> None:
    """After the keys: a case whose plant numbers changed gets its plant's arm rebuilt from the
    robot's (`scenario.plant_arm`; inside a noisy measurement where there is one)."""
    if not case.pop("plant_changed", False):
        return
    import equinox as eqx

    from ..scenario import plant_arm

    arm = plant_arm(case["arm"], case["mass_scale"], case["payload_mass"], case["payload_com"])
    loop = case["loop"]
    where = (lambda l: l.plant.plant.arm) if hasattr(loop.plant, "plant") else (lambda l: l.plant.arm)
    case["loop"] = eqx.tree_at(where, loop, arm)


_kp = lambda l: l.controller.kinematic.kp  # noqa: E731
_kd = lambda l: l.controller.kd  # noqa: E731
_ref = lambda l: l.controller.kinematic.reference  # noqa: E731
_frame = lambda l: l.controller.kinematic.frame  # noqa: E731


#: what the base scenario must be for a key (`Key.needs`), in the words of the scenario file
NEEDS = {
    "any": "—",
    "rtr": 'robot.model = "rtr"',
    "helix": 'path.type = "helix"',
    "linear": 'reference.s_d = "linear"',
    "quadratic": 'reference.s_d = "quadratic"',
    "frenet": 'path.frame = "frenet"',
    "payload": "an arm that carries a payload (not the RTR)",
    "noise": "measurement noise (`plant.noise_theta` / `noise_dtheta`)",
    "adaptive": 'controller.law = "adaptive"',
    "base": 'robot.base = "differential-drive"',
}


@dataclasses.dataclass(frozen=True)
class Sweepable:
    """One entry of the list of sweepable keys (`SWEEPABLE`): `name` as the help and the docs write
    it (`key[i]`: one key per joint, key[0] .. key[n-1]; `key[a..b]`: the indices a to b inclusive),
    what the base scenario needs (a key of `NEEDS`), what it means, and `setter(i, n_joints)`: the
    `Key.apply` of the key at index i (None for a name without an index)."""

    name: str
    needs: str
    meaning: str
    setter: Callable[[int | None, int], Callable]


def _fixed(apply: Callable) -> Callable[[int | None, int], Callable]:
    return lambda i, n: apply


#: the one list of sweepable keys: `sweepable_keys`, `KEY_PATTERN` (the --grid check), `KEY_HELP`
#: (the command line's help and the error for an unknown key) and docs/reference/sweepable-keys.md
#: are made from it
SWEEPABLE: tuple[Sweepable, ...] = (
    *(Sweepable(f"robot.{k}", "rtr", f"{what}; set in the plant's arm and the controller's model alike",
                _fixed(_arm(k)))
      for k, what in zip(ARM_KEYS, ("link length", "link length", "link mass", "link mass", "gravity"))),
    *(Sweepable(f"robot.{k}", "base", f"{what}; in the plant's arm and the controller's model alike",
                _fixed(_platform(k)))
      for k, what in (("wheel_radius", "m, the driven wheels' radius"), ("track", "m, the distance between them"),
                      ("base_mass", "kg, the base body's mass"))),
    Sweepable("path.radius", "helix", "helix radius", _fixed(_at(lambda l: _frame(l).curve.radius))),
    Sweepable("path.rise", "helix", "helix rise", _fixed(_at(lambda l: _frame(l).curve.rise))),
    Sweepable("reference.rate", "linear", "rate of s_d", _fixed(_at(lambda l: _ref(l).s_d.c1))),
    Sweepable("reference.c0", "quadratic", "s_d coefficient", _fixed(_at(lambda l: _ref(l).s_d.c0))),
    Sweepable("reference.c1", "quadratic", "s_d coefficient", _fixed(_at(lambda l: _ref(l).s_d.c1))),
    Sweepable("reference.c2", "quadratic", "s_d coefficient", _fixed(_at(lambda l: _ref(l).s_d.c2))),
    Sweepable("reference.q2d", "any", "desired offset q2d", _fixed(_at(lambda l: _ref(l).q2d))),
    Sweepable("reference.q3d", "any", "desired offset q3d", _fixed(_at(lambda l: _ref(l).q3d))),
    Sweepable("controller.kp", "any", "K_p on all three axes", lambda i, n: _vector(_kp, None)),
    Sweepable("controller.kp[0..2]", "any", "K_p on one axis (0: s, 1: q2, 2: q3)", lambda i, n: _vector(_kp, i)),
    Sweepable("controller.kd", "any", "K_d on every joint", lambda i, n: _vector(_kd, None)),
    Sweepable("controller.kd[i]", "any", "K_d of one joint", lambda i, n: _vector(_kd, i)),
    Sweepable("initial.s0", "any", "start's arc length", lambda i, n: _item("s0")),
    Sweepable("initial.offset[0..1]", "any", "start's offset q2 (0) or q3 (1); an offset start only",
              lambda i, n: _item("offset", i)),
    Sweepable("initial.dtheta[i]", "any", "initial velocity of one joint", lambda i, n: _item("dtheta", i)),
    Sweepable("simulation.rtol", "any", "relative tolerance", lambda i, n: _item("rtol")),
    Sweepable("simulation.atol", "any", "absolute tolerance", lambda i, n: _item("atol")),
    Sweepable("simulation.singular_margin", "any", "arm-singularity stop",
              _fixed(_at(lambda l: l.controller.singular_margin))),
    Sweepable("simulation.tube", "any", "tube stop", _fixed(_at(lambda l: _frame(l).tube))),
    Sweepable("simulation.kappa_min", "frenet", "curvature stop", _fixed(_at(lambda l: _frame(l).kappa_min))),
    Sweepable("plant.mass_scale", "any", "every link's mass and inertia in the plant's arm (the controller's "
              "model keeps the robot's): a model error", lambda i, n: _plant("mass_scale", None, n)),
    Sweepable("plant.mass_scale[i]", "any", "one link's (the RTR: joints 1, 2 scale m2, m3)",
              lambda i, n: _plant("mass_scale", i, n)),
    Sweepable("plant.payload.mass", "payload", "kg, the unknown payload on the plant's tool",
              lambda i, n: _plant("payload_mass")),
    Sweepable("plant.payload.com[0..2]", "payload", "m, the payload's position in the tool frame",
              lambda i, n: _plant("payload_com", i)),
    Sweepable("plant.seed", "noise", "the noise's seed: a Monte-Carlo over draws (integers; the same draws as "
              "a single run with that seed)", _fixed(_seed)),
    Sweepable("controller.gamma", "adaptive", "Γ on every adapted parameter",
              lambda i, n: _vector(lambda l: l.controller.gamma, None)),
)

_INDEX = re.compile(r"^(?P<base>[^\[]+)\[(?P<index>i|\d+\.\.\d+)\]$")


def expand(name: str, n_joints: int) -> list[tuple[str, int | None]]:
    """The keys a name of `SWEEPABLE` stands for with an arm of `n_joints` joints, with their index."""
    m = _INDEX.match(name)
    if m is None:
        return [(name, None)]
    base, index = m.group("base"), m.group("index")
    if index == "i":
        indices = range(n_joints)
    else:
        a, b = map(int, index.split(".."))
        indices = range(a, b + 1)
    return [(f"{base}[{k}]", k) for k in indices]


def key_names() -> tuple[str, ...]:
    """The sweepable keys as written in the help and the docs (`key[i]`: one per joint)."""
    return tuple(entry.name for entry in SWEEPABLE)


def sweepable_keys(n_joints: int) -> dict[str, Key]:
    """Every sweepable key of a scenario whose arm has `n_joints` joints."""
    return {key: Key(entry.setter(i, n_joints), entry.needs)
            for entry in SWEEPABLE for key, i in expand(entry.name, n_joints)}


def _pattern(name: str) -> str:
    m = _INDEX.match(name)
    if m is None:
        return re.escape(name)
    index = m.group("index")
    if index == "i":
        return re.escape(m.group("base")) + r"\[\d+\]"
    a, b = map(int, index.split(".."))
    return re.escape(m.group("base")) + r"\[(" + "|".join(str(k) for k in range(a, b + 1)) + r")\]"


#: the keys' shapes, for checking a --grid before the arm is built (an index per joint: any number)
KEY_PATTERN = re.compile("^(" + "|".join(_pattern(name) for name in key_names()) + ")$")
#: the sweepable keys in words, for the command line's help and the error for an unknown key
KEY_HELP = ", ".join(key_names())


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
