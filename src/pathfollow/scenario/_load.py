"""Reading a scenario: a file or a bundled name, `--set` overrides, validation, one-line errors."""

from __future__ import annotations

import tomllib
from pathlib import Path

import tomli_w
from pydantic import ValidationError

from .._errors import PathfollowError
from .._kinds import ARMS, FRAMES, PLANTS
from .._limits import MAX_JOINTS, MAX_PATH_POINTS, MAX_PERIODS, MAX_RK4_STEPS, InputFileError, read_limited
from ._bundled import BUNDLED, bundled_names
from ._schema import Scenario


class ScenarioError(PathfollowError, ValueError):
    """Bad input: `str(err)` is one line naming the file and the key, and what would be valid."""

    def __init__(self, source: str | None, key: str | None, message: str):
        self.source, self.key, self.message = source, key, message
        self.file = None if source is None else str(source)
        where = ("" if source is None else f"{source}: ") + (f"{key}: " if key else "")
        super().__init__(where + message)

    def about(self, source: str) -> ScenarioError:
        """This error, naming the scenario `source` (a builder raises it with the key alone)."""
        return ScenarioError(source, self.key, self.message)


#: Setting one of these with --set clears the listed keys (unless they are set too).
KIND_KEYS = {
    "path.type": ("radius", "rise", "x", "y", "z", "u0", "start", "end", "points", "closed", "move", "blend", "file",
                  "tolerance", "frame"),
    "reference.s_d": ("rate", "c0", "c1", "c2", "v_max", "a_max", "tolerance", "velocity_limit", "acceleration_limit",
                      "torque_limit", "safety", "grid", "s_end"),
    "initial.theta": ("offset",),
    "initial.offset": ("theta",),
    "robot.model": ("variant", "l2", "l3", "m2", "m3", "g", "file", "end_effector", "tool_offset", "locked",
                    "convention", "joints", "balance_inertia", "tool_rotation"),
}


def _kind_keys(key: str, value) -> tuple[str, ...]:
    """The keys `--set key=value` clears: `KIND_KEYS`, and for a registered kind's key (`[robot]
    model`, `[path] frame`, `[plant] engine`) the keys other kinds take that the new one does not
    (a registered arm's own keys too)."""
    registry = {"robot.model": ARMS, "path.frame": FRAMES, "plant.engine": PLANTS}.get(key)
    extra = ()
    if registry is not None:
        keeps = set(registry[value].keys) if isinstance(value, str) and value in registry else set()
        extra = tuple(k for kind in registry for k in kind.keys if k not in keeps)
    return tuple(dict.fromkeys((*KIND_KEYS.get(key, ()), *extra)))


def _read(source: str) -> tuple[dict, str, Path]:
    """(data, label, the folder that relative paths in the file are relative to)."""
    path = Path(source)
    if path.is_file() or (path.exists() and source not in bundled_names()):
        label, text, base = str(path), None, path.resolve().parent
        try:
            text = read_limited(path).decode("utf-8")
        except InputFileError as err:
            raise ScenarioError(label, None, str(err)) from None
        except UnicodeDecodeError as err:
            raise ScenarioError(label, None, f"cannot read the file ({err})") from None
    elif source in bundled_names():
        label, text, base = source, (BUNDLED / f"{source}.toml").read_text(encoding="utf-8"), Path(str(BUNDLED))
    else:
        if path.suffix == ".toml" or "/" in source or path.exists():
            raise ScenarioError(source, None, "no such scenario file")
        raise ScenarioError(source, None, f"no such file or bundled scenario; bundled: {', '.join(bundled_names())}")
    try:
        return tomllib.loads(text), label, base
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(label, None, f"TOML syntax error: {err}") from None


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare string, e.g. --set reference.s_d=0.1*t


def apply_overrides(data: dict, overrides: list[str], label: str) -> dict:
    """`section.key=value` items (value in TOML syntax, or a bare string) set into the data."""
    keys = {item.partition("=")[0].strip() for item in overrides}
    for item in overrides:
        key, sep, value = item.partition("=")
        parts = key.strip().split(".")
        if not sep or not all(parts) or len(parts) > 3:
            raise ScenarioError(label, f"--set {item}", "expected section.key=value (or section.table.key=value), e.g. "
                                "controller.kp=0.1, plant.payload.mass=0.5")
        target = data
        for depth, name in enumerate(parts[:-1]):  # a section, then a table in it (plant.payload)
            table = target.get(name)
            if table is None:
                table = target[name] = {}
            if not isinstance(table, dict):
                raise ScenarioError(label, f"--set {item}", f"{'.'.join(parts[:depth + 1])} is not a "
                                    f"{'section' if depth == 0 else 'table'}")
            target = table
        target[parts[-1]] = _parse_value(value.strip())
        # a new kind of path or s_d clears the keys that belonged to the old kind
        for section_key in _kind_keys(key.strip(), target[parts[-1]]):
            if f"{parts[0]}.{section_key}" not in keys:
                target.pop(section_key, None)
    return data


def _key(loc, sections=("robot", "path", "reference", "task", "plant", "control", "controller", "initial", "simulation")) -> str:
    """`[section] key[i].sub` for a pydantic location (indices stay beside the list they index)."""
    names: list[str] = []
    for x in loc:
        if isinstance(x, int) and names:
            names[-1] += f"[{x}]"
        else:
            names.append(str(x))
    if names and names[0] in sections:
        return f"[{names[0]}]" + (" " + ".".join(names[1:]) if len(names) > 1 else "")
    return ".".join(names) or "(top level)"


def _message(err: dict) -> tuple[str, str]:
    loc, msg = tuple(err["loc"]), err["msg"]
    msg = msg.removeprefix("Value error, ")
    # section-level validators name their key as "key: message"
    if err["type"] == "value_error" and ": " in msg and msg.split(": ", 1)[0].replace(", ", "").replace("_", "").isalnum():
        k, msg = msg.split(": ", 1)
        loc = loc + (k,)
    if err["type"] == "extra_forbidden":
        section = Scenario.model_fields.get(str(loc[0])) if len(loc) > 1 else None
        model = section.annotation if section is not None else Scenario
        valid = ", ".join(k for k in model.model_fields)
        what = "unknown key" if len(loc) > 1 or loc[0] not in Scenario.model_fields else "unknown section"
        if len(loc) == 1:
            what = "unknown section or key"
        return _key(loc), f"{what}; valid here: {valid}"
    if "input" in err and err["type"] not in ("missing",) and not isinstance(err["input"], dict):
        msg += f" (got {err['input']!r})"
    return _key(loc), msg


def load_scenario(source: str, overrides: list[str] = ()) -> tuple[Scenario, str]:
    """Read, override and validate; raises ScenarioError with a one-line message. A relative
    `[robot] file` or `[path] file` is made absolute, relative to the scenario file's folder."""
    data, label, base = _read(source)
    if overrides:
        label_set = f"{label} (with --set)"
        data = apply_overrides(data, list(overrides), label_set)
        label = label_set
    scenario = validated(data, label)
    robot, path = scenario.robot, scenario.path
    if robot.file is not None and not Path(robot.file).is_absolute():
        scenario = scenario.model_copy(update={"robot": robot.model_copy(update={"file": str(base / robot.file)})})
    if path.file is not None and not Path(path.file).is_absolute():
        scenario = scenario.model_copy(update={"path": path.model_copy(update={"file": str(base / path.file)})})
    return scenario, label


def validated(data: dict, label: str) -> Scenario:
    """The schema's check of scenario data and the sizes against their limits: ScenarioError with one line."""
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as err:
        first = err.errors(include_url=False)[0]
        key, msg = _message(first)
        raise ScenarioError(label, key, msg) from None
    check_sizes(scenario, label)
    return scenario


def check_sizes(scenario: Scenario, label: str) -> None:
    """The sizes a scenario controls against their limits (`pathfollow._limits`), before anything
    is built: the control periods of the horizon, a path's points and moves, a DH table's rows."""
    period, sim, path = scenario.control.period, scenario.simulation, scenario.path
    if period is not None:
        periods = sim.t_end / period
        if periods > MAX_PERIODS:
            raise ScenarioError(label, "[control] period", f"t_end / period = {periods:.4g} control periods, more than "
                                f"the limit of {MAX_PERIODS} (MAX_PERIODS); choose a longer period or a shorter t_end")
        if periods * scenario.control.substeps > MAX_RK4_STEPS:
            raise ScenarioError(label, "[control] substeps", f"{periods:.4g} periods x {scenario.control.substeps} "
                                f"substeps = {periods * scenario.control.substeps:.4g} RK4 steps, more than the limit "
                                f"of {MAX_RK4_STEPS} (MAX_RK4_STEPS)")
    for key, items, what in (("points", path.points, "points"), ("move", path.move, "moves")):
        if items is not None and len(items) > MAX_PATH_POINTS:
            raise ScenarioError(label, f"[path] {key}", f"{len(items)} {what}, more than the limit of {MAX_PATH_POINTS} "
                                "(MAX_PATH_POINTS)")
    joints = scenario.robot.joints
    if joints is not None and len(joints) > MAX_JOINTS:
        raise ScenarioError(label, "[robot] joints", f"{len(joints)} rows, more than the limit of {MAX_JOINTS} joints "
                            "(MAX_JOINTS)")


def to_toml(scenario: Scenario) -> str:
    """The resolved scenario (every default filled in) as TOML."""
    data = scenario.model_dump(mode="json", exclude_none=True)
    return tomli_w.dumps(data)
