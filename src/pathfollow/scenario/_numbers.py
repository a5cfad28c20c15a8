"""A scenario's numbers (issue 20): one leaf per numeric scenario key, named as in the scenario
(`controller.kp`, `controller.kd`, `plant.payload.mass`, `initial.offset`, ...), beside the
structure that decides the traced program. `NUMBERS` is the one list of them: the sweepable keys
(`--grid`), the tunable ones (`--param`), the command line's help, the error for an unknown key,
the rerun commands of a sweep's cases and docs/reference/sweepable-keys.md are all made from it.

A leaf is present in a scenario when the scenario's structure has it (`Number.present`, a test
of the built loop's types and the scenario's kinds: `path.radius` on a helix, `plant.payload.*` on
an arm that carries a payload, ...). A sweep or a tune names a whole leaf (every entry of a list)
or one entry (`controller.kd[2]`); inside the compiled program `place` puts a leaf's value into
the built case, so every number is an input of the program and one program serves every value.

JAX and equinox are imported by `place` when it runs, not here: the list (the command line's
help, the check of a --grid) needs no JAX (issue 21)."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the schema (pydantic) only where a scenario is read: `pathfollow --help` lists KEY_HELP without it
    from ._schema import Scenario

#: a case of the built scenario while numbers are placed: "loop" (the closed loop), "arm" (the
#: robot's own arm, from which the plant's arm is made), and every start, numerics and plant leaf
#: by its name (`initial.s0`, `simulation.rtol`, `plant.mass_scale`, ...)
Case = dict


@dataclasses.dataclass(frozen=True)
class Number:
    """One numeric scenario key. `key` is its name in the scenario (and the leaf's name); `size`
    what it holds ("" one number, "joint" one per joint, "3", "2", "adapted": one per adapted
    parameter); `whole` / `index`: how a sweep names it (the whole leaf, every entry set alike;
    `key[i]` one per joint or `key[a..b]`: one entry); `needs`: what the scenario must be, in its
    words (the docs and the error); `present(scenario, loop)`: whether this scenario has it;
    `place(case, value, index)`: the value put into the case, at one entry or (index None) at
    every entry (traceable)."""

    key: str
    meaning: str
    place: Callable[[Case, object, int | None], None]
    present: Callable[[Scenario, object], bool] = lambda scenario, loop: True
    needs: str = "—"
    size: str = ""
    whole: bool = True
    index: str | None = None
    index_meaning: str | None = None
    tunable: bool = True
    #: leaves of the resolved scenario that a case changing this number keeps as they were, which a
    #: scenario built anew would derive from it otherwise: a case's --set items name them too
    #: (`case_items`: the mobile base's numbers keep the K_d derived from the base scenario's inertia)
    keeps: tuple[str, ...] = ()

    def names(self) -> tuple[str, ...]:
        """The names a sweep uses for it, as the help and the docs write them."""
        return ((self.key,) if self.whole else ()) + ((f"{self.key}[{self.index}]",) if self.index else ())


# -- where each number goes ----------------------------------------------------------------------

def _set(old, v, i: int | None):
    import jax.numpy as jnp

    return jnp.full(jnp.shape(old), v) if i is None else old.at[i].set(v)


def _loop_leaf(get) -> Callable[[Case, object, int | None], None]:
    """A leaf of the closed loop at `get(loop)`."""

    def place(case, v, i=None):
        import equinox as eqx

        case["loop"] = eqx.tree_at(get, case["loop"], _set(get(case["loop"]), v, i))
    return place


def _rtr_number(field: str) -> Callable[[Case, object], None]:
    """The RTR's numbers: the robot is both the plant's arm and the controller's model."""

    def place(case, v, i=None):
        import equinox as eqx

        from ..plants import NoisyMeasurement

        noisy = isinstance(case["loop"].plant, NoisyMeasurement)
        plant = (lambda l: l.plant.plant.arm) if noisy else (lambda l: l.plant.arm)
        case["loop"] = eqx.tree_at(lambda l: (getattr(plant(l), field), getattr(l.controller.model, field)),
                                   case["loop"], (v, v))
        case["arm"] = eqx.tree_at(lambda a: getattr(a, field), case["arm"], v)  # a plant key starts from it
    return place


def _platform_number(field: str) -> Callable[[Case, object, int | None], None]:
    """A mobile base's number (`robots.DifferentialDrive.with_platform`): in the plant's arm, the
    controller's model and the robot's arm that a plant key makes the plant's arm from."""

    def place(case, v, i=None):
        import equinox as eqx

        from ..plants import NoisyMeasurement

        loop = case["loop"]
        plant = (lambda l: l.plant.plant.arm) if isinstance(loop.plant, NoisyMeasurement) else (lambda l: l.plant.arm)
        new = lambda m: m.with_platform(**{field: v})  # noqa: E731
        case["loop"] = eqx.tree_at(lambda l: (plant(l), l.controller.model), loop,
                                   (new(plant(loop)), new(loop.controller.model)))
        case["arm"] = new(case["arm"])
    return place


def _base_limit(field: str) -> Callable[[Case, object, int | None], None]:
    """A mobile base's limit (`robots.DifferentialDrive`'s field): in the controller's model (its
    stop conditions and its weighted minimum norm read it), the plant's arm where the plant has one
    and the robot's arm, alike."""

    def place(case, v, i=None):
        import equinox as eqx
        import jax.numpy as jnp

        from ..plants import NoisyMeasurement

        def put(m):
            return eqx.tree_at(lambda a: getattr(a, field), m, jnp.asarray(v, dtype=float))

        loop = case["loop"]
        inner = (lambda l: l.plant.plant) if isinstance(loop.plant, NoisyMeasurement) else (lambda l: l.plant)
        if hasattr(inner(loop), "arm"):
            loop = eqx.tree_at(lambda l: inner(l).arm, loop, put(inner(loop).arm))
        case["loop"] = eqx.tree_at(lambda l: l.controller.model, loop, put(loop.controller.model))
        case["arm"] = put(case["arm"])
    return place


def _case_leaf(key: str, unset: Callable[[int], object] | None = None) -> Callable[[Case, object, int | None], None]:
    """A number of the start, the numerics or the plant's arm, kept in the case by its name;
    `unset(n)` is where a leaf the scenario leaves unset starts from (n: the arm's joints)."""

    def place(case, v, i=None):
        import jax.numpy as jnp

        base = case[key]
        if base is None:
            base = unset(case["loop"].n)
        case[key] = _set(jnp.asarray(base, dtype=float), v, i)
        if key.startswith("plant."):
            case["plant_changed"] = True
    return place


def _ones(n):
    import jax.numpy as jnp

    return jnp.ones(n)


def _zeros(size: int):
    def unset(n):
        import jax.numpy as jnp

        return jnp.zeros(size) if size else jnp.asarray(0.0)
    return unset


def _seed(case, v, i=None):
    """The noise's seed: the key as `plants.NoisyMeasurement.seeded` makes it (the same draws as a
    single run with plant.seed = v)."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    key = jax.random.key_data(jax.random.key(jnp.asarray(v).astype(jnp.uint32)))
    case["loop"] = eqx.tree_at(lambda l: l.plant.key, case["loop"], key)


_kp = lambda l: l.controller.kinematic.kp  # noqa: E731
_ref = lambda l: l.controller.kinematic.reference  # noqa: E731
_frame = lambda l: l.controller.kinematic.frame  # noqa: E731


# -- whether a scenario has it: its kinds, and the built loop's types ------------------------------

def _rtr(scenario, loop) -> bool:
    return scenario.robot.model == "rtr"


def _base(scenario, loop) -> bool:
    return scenario.robot.base is not None


def _given(key: str):
    """A key of [robot] the scenario gives (a limit that is part of the structure: a stop condition)."""
    return lambda scenario, loop: scenario.robot.base is not None and getattr(scenario.robot, key) is not None


def _helix(scenario, loop) -> bool:
    return scenario.path.type == "helix"


def _free(scenario, loop) -> bool:
    return scenario.path.projection == "free"


def _s_d(kind: str):
    return lambda scenario, loop: scenario.reference.s_d == kind


def _frenet(scenario, loop) -> bool:
    return scenario.path.frame == "frenet"


def _offset_start(scenario, loop) -> bool:
    return scenario.initial.theta is None


def _payload(scenario, loop) -> bool:
    return type(loop.controller.model).takes_payload


def _noise(scenario, loop) -> bool:
    from ..plants import NoisyMeasurement

    return isinstance(loop.plant, NoisyMeasurement)


def _adaptive(scenario, loop) -> bool:
    from ..control import AdaptiveController

    return isinstance(loop.controller, AdaptiveController)


ARM_NUMBERS = ("l2", "l3", "m2", "m3", "g")

#: the one list of a scenario's numbers (see the module's docstring)
NUMBERS: tuple[Number, ...] = (
    *(Number(f"robot.{k}", f"{what}; set in the plant's arm and the controller's model alike", _rtr_number(k),
             _rtr, 'robot.model = "rtr"')
      for k, what in zip(ARM_NUMBERS, ("link length", "link length", "link mass", "link mass", "gravity"))),
    *(Number(f"robot.{k}", f"{what}; in the plant's arm and the controller's model alike (K_d kept)",
             _platform_number(k), _base, 'robot.base = "differential-drive"', keeps=("controller.kd",))
      for k, what in (("wheel_radius", "m, the driven wheels' radius"), ("track", "m, the distance between them"),
                      ("base_mass", "kg, the base body's mass"))),
    *(Number(f"robot.{k}", f"{what}; a run stops at it", _base_limit(field), _base, 'robot.base = "differential-drive"',
             tunable=False)
      for k, field, what in (("wheel_rate_limit", "wheel_rate_limit", "rad/s, |ψ̇| of each wheel (and the weights of "
                                                                     "the minimum norm)"),
                             ("base_speed_limit", "speed_limit", "m/s, |v| of the base"),
                             ("base_yaw_rate_limit", "yaw_rate_limit", "rad/s, |ω| of the base"))),
    *(Number(f"robot.{k}", f"{what}; a run stops where the law commands more", _base_limit(field), _given(k),
             f'robot.base = "differential-drive" with robot.{k}', tunable=False)
      for k, field, what in (("base_accel_limit", "acceleration_limit", "m/s², |v̇| of the base"),
                             ("base_yaw_accel_limit", "yaw_acceleration_limit", "rad/s², |ω̇| of the base"))),
    Number("path.radius", "helix radius", _loop_leaf(lambda l: _frame(l).curve.radius), _helix, 'path.type = "helix"'),
    Number("path.rise", "helix rise", _loop_leaf(lambda l: _frame(l).curve.rise), _helix, 'path.type = "helix"'),
    Number("path.projection_gain", "the free foot point's pull towards the end effector",
           _loop_leaf(lambda l: l.controller.kinematic.foot.gain), _free, 'path.projection = "free"'),
    Number("reference.rate", "rate of s_d", _loop_leaf(lambda l: _ref(l).s_d.c1), _s_d("linear"),
           'reference.s_d = "linear"'),
    *(Number(f"reference.c{i}", "s_d coefficient", _loop_leaf(lambda l, i=i: getattr(_ref(l).s_d, f"c{i}")),
             _s_d("quadratic"), 'reference.s_d = "quadratic"') for i in range(3)),
    Number("reference.q2d", "desired offset q2d", _loop_leaf(lambda l: _ref(l).q2d)),
    Number("reference.q3d", "desired offset q3d", _loop_leaf(lambda l: _ref(l).q3d)),
    Number("controller.kp", "K_p on all three axes", _loop_leaf(_kp), size="3", index="0..2",
           index_meaning="K_p on one axis (0: s, 1: q2, 2: q3)"),
    Number("controller.kd", "K_d on every joint", _loop_leaf(lambda l: l.controller.kd), size="joint", index="i",
           index_meaning="K_d of one joint"),
    Number("initial.s0", "start's arc length", _case_leaf("initial.s0")),
    Number("initial.offset", "start's offset (q2, q3)", _case_leaf("initial.offset", _zeros(2)), _offset_start,
           "an offset start (initial.offset)", size="2", whole=False, index="0..1",
           index_meaning="start's offset q2 (0) or q3 (1); an offset start only"),
    Number("initial.dtheta", "initial joint velocities", _case_leaf("initial.dtheta"), size="joint", whole=False,
           index="i", index_meaning="initial velocity of one joint"),
    Number("simulation.rtol", "relative tolerance", _case_leaf("simulation.rtol"), tunable=False),
    Number("simulation.atol", "absolute tolerance", _case_leaf("simulation.atol"), tunable=False),
    Number("simulation.singular_margin", "arm-singularity stop", _loop_leaf(lambda l: l.controller.singular_margin),
           tunable=False),
    Number("simulation.tube", "tube stop", _loop_leaf(lambda l: _frame(l).tube), tunable=False),
    Number("simulation.kappa_min", "curvature stop", _loop_leaf(lambda l: _frame(l).kappa_min), _frenet,
           'path.frame = "frenet"', tunable=False),
    Number("plant.mass_scale", "every link's mass and inertia in the plant's arm (the controller's model keeps the "
           "robot's): a model error", _case_leaf("plant.mass_scale", _ones), size="joint", index="i",
           index_meaning="one link's (the RTR: joints 1, 2 scale m2, m3)"),
    Number("plant.payload.mass", "kg, the unknown payload on the plant's tool", _case_leaf("plant.payload.mass", _zeros(0)),
           _payload, "an arm that carries a payload (not the RTR)"),
    Number("plant.payload.com", "m, the payload's position in the tool frame", _case_leaf("plant.payload.com", _zeros(3)),
           _payload, "an arm that carries a payload (not the RTR)", size="3", whole=False, index="0..2",
           index_meaning="m, the payload's position in the tool frame"),
    Number("plant.seed", "the noise's seed: a Monte-Carlo over draws (integers; the same draws as a single run "
           "with that seed)", _seed, _noise, "measurement noise (`plant.noise_theta` / `noise_dtheta`)", tunable=False),
    Number("controller.gamma", "Γ on every adapted parameter", _loop_leaf(lambda l: l.controller.gamma), _adaptive,
           'controller.law = "adaptive"', size="adapted"),
)

BY_KEY = {number.key: number for number in NUMBERS}
#: the leaves a case keeps by name (`_case_leaf`): the start's, the numerics' and the plant's arm's; the
#: others are leaves of the closed loop
CASE_LEAVES = ("initial.s0", "initial.offset", "initial.dtheta", "simulation.rtol", "simulation.atol",
               "plant.mass_scale", "plant.payload.mass", "plant.payload.com")

_INDEX = re.compile(r"^(?P<base>[^\[]+)\[(?P<index>i|\d+\.\.\d+)\]$")
_NAMED = re.compile(r"^(?P<leaf>[^\[]+)(\[(?P<i>\d+)\])?$")


def expand(name: str, n_joints: int) -> list[tuple[str, int | None]]:
    """The keys a sweep name (`Number.names`) stands for with an arm of `n_joints` joints, with their index."""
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
    return tuple(name for number in NUMBERS for name in number.names())


def sweepable_keys(n_joints: int) -> dict[str, Number]:
    """Every sweepable key for an arm of `n_joints` joints, with its leaf."""
    return {key: number for number in NUMBERS for name in number.names() for key, _ in expand(name, n_joints)}


def leaf_of(key: str) -> tuple[Number, int | None]:
    """The leaf a sweepable key names and the entry (None: the whole leaf)."""
    m = _NAMED.match(key)
    if m is None or m.group("leaf") not in BY_KEY:
        raise KeyError(key)
    return BY_KEY[m.group("leaf")], None if m.group("i") is None else int(m.group("i"))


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


# -- the numbers of a resolved scenario ------------------------------------------------------------

def scenario_value(scenario: Scenario, key: str):
    """The resolved scenario's value at a leaf's key (None where it leaves it unset)."""
    value = scenario
    for name in key.split("."):
        value = None if value is None else getattr(value, name)
    return value


def _size(number: Number, scenario: Scenario, loop) -> int:
    return {"": 0, "3": 3, "2": 2, "joint": loop.n,
            "adapted": len(getattr(loop.controller, "adapted", ()))}[number.size]


def numbers_of(scenario: Scenario, loop) -> dict[str, object]:
    """The numbers of a resolved scenario and its built loop: {leaf key: value} for every leaf the
    scenario has (a list at its full length; None where it may be given but is not, e.g. no
    payload yet). The start's and the numerics' leaves are what a case starts from."""
    out = {}
    for number in NUMBERS:
        if not number.present(scenario, loop):
            continue
        value = scenario_value(scenario, number.key)
        size = _size(number, scenario, loop)
        if value is not None and size:
            value = [float(x) for x in value] * (size if len(value) == 1 else 1)
        out[number.key] = value
    return out


def updated(base: dict[str, object], values: dict[str, float], n: int) -> dict[str, list | float]:
    """The leaves `values` (sweepable keys -> numbers) change, as whole leaves: `base` (from
    `numbers_of`) with those entries set (an unset list starts from ones for a scale, zeros
    otherwise; an unset payload from no mass at the origin)."""
    out: dict[str, list | float] = {}
    for key, v in values.items():
        number, i = leaf_of(key)
        current = out.get(number.key, base.get(number.key))
        size = {"": 0, "3": 3, "2": 2, "joint": n}.get(number.size, 0) or (len(current) if isinstance(current, list) else 0)
        if number.size and current is None:
            current = [1.0 if number.key == "plant.mass_scale" else 0.0] * size
        if number.size and not isinstance(current, list):  # one number for every entry
            current = [float(current)] * size
        if isinstance(current, list) and len(current) == 1 and size > 1:
            current = current * size
        if isinstance(current, list):
            current = [float(v)] * len(current) if i is None else [*current[:i], float(v), *current[i + 1:]]
        else:
            current = int(v) if number.key == "plant.seed" and float(v) == int(v) else float(v)
        out[number.key] = current
    if any(k.startswith("plant.payload.") for k in out):  # a payload is a table: both its leaves
        out.setdefault("plant.payload.mass", base.get("plant.payload.mass") or 0.0)
        out.setdefault("plant.payload.com", base.get("plant.payload.com") or [0.0, 0.0, 0.0])
    return out


def number_items(leaves: dict[str, object], compact: bool = False) -> list[str]:
    """`--set` items that give a scenario these leaves (`updated`): `leaf=value`, by the leaves'
    names (the rerun command of a sweep's case, the tuned scenario); `compact`: a list whose
    entries are all one number, where the key takes one number for all of them, as that number."""
    def text(key, value):
        if compact and isinstance(value, list) and BY_KEY[key].whole and len(set(value)) == 1:
            value = value[0]
        return f"{key}={value!r}"
    return [text(key, value) for key, value in leaves.items()]


def case_items(scenario: Scenario, values: dict[str, float], compact: bool = False) -> list[str]:
    """The `--set` items that give the resolved scenario these sweepable keys' numbers: one per
    leaf they change (`updated`), written whole by the leaf's name (`compact`: see `number_items`)."""
    base = {number.key: scenario_value(scenario, number.key) for number in NUMBERS}
    base = {k: [float(x) for x in v] if isinstance(v, list | tuple) else v for k, v in base.items()}
    n = len(scenario.controller.kd)  # resolved: one K_d per joint
    leaves = updated(base, values, n)
    for key in values:  # what a changed number keeps, named so that the items rebuild the case
        for kept in leaf_of(key)[0].keeps:
            leaves.setdefault(kept, base[kept])
    return number_items(leaves, compact)


def with_numbers(scenario: Scenario, values: dict[str, float], label: str = "scenario") -> Scenario:
    """The resolved scenario with these sweepable keys' numbers, validated by the schema (ScenarioError)."""
    from ._load import apply_overrides, validated

    return validated(apply_overrides(scenario.model_dump(mode="python"), case_items(scenario, values), label), label)
