"""The scenario file contract (docs/reference/scenario-keys.md), validated by pydantic: unknown
keys, wrong types, non-finite numbers and impossible values are errors. Keys left out take the
paper's values. Lists with one entry per joint are checked against the built arm (`build`)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .._kinds import ARMS, FRAMES, PLANTS
from .._limits import MAX_SEED, MAX_TOPP_GRID
from .._registry import Registry, check_value
from ._expressions import ExpressionError, parse_expression

Positive = Annotated[float, Field(gt=0)]
Triple = Annotated[list[float], Field(min_length=3, max_length=3)]
PerJoint = Annotated[list[float], Field(min_length=1)]
Pair = Annotated[list[float], Field(min_length=2, max_length=2)]


def _forbid(section, keys, what):
    for k in keys:
        if getattr(section, k) is not None:
            raise ValueError(f"{k}: not used with {what}")


def _registered(registry: Registry, name: str) -> str:
    """A name `registry` knows (the error lists them all, the registered ones included)."""
    if name not in registry:
        raise ValueError(f"Input should be {registry.valid()}")
    return name


def _by_kind(section, registry: Registry, selector: str, owned) -> None:
    """The section's keys against the kind its `selector` key names (`registry[name]`): the keys
    in `owned` (those some kind takes) and any key the schema does not declare (a registered
    kind's own) only where this kind takes them; its defaults filled in, its required keys given."""
    name = getattr(section, selector)
    kind = registry[name]
    extra = section.__pydantic_extra__ if section.__pydantic_extra__ is not None else {}
    for k, v in extra.items():
        if k not in kind.keys:
            valid = ", ".join([*type(section).model_fields, *(x for x in kind.keys if x not in type(section).model_fields)])
            raise ValueError(f"{k}: unknown key; valid here: {valid}")
        check_value(k, v)
    for k in owned:
        if getattr(section, k) is not None and k not in kind.keys:
            if k in kind.option("refuses", {}):
                raise ValueError(f"{k}: {kind.option('refuses')[k]}")
            takers = " or ".join(f'"{x.name}"' for x in registry if k in x.keys)
            raise ValueError(f'{k}: not used with {selector} = "{name}"' + (f"; only with {selector} = {takers}"
                                                                             if takers else ""))
    for k, v in kind.defaults.items():
        if k in type(section).model_fields:
            if getattr(section, k) is None:
                setattr(section, k, v)
        elif k not in extra:
            extra[k] = v
    for k in kind.required:
        if (getattr(section, k) if k in type(section).model_fields else extra.get(k)) is None:
            raise ValueError(f'{k}: {selector} = "{name}" needs {" and ".join(kind.required)}')


def kind_keys(section, registry: Registry, selector: str) -> dict:
    """The keys of a validated `section` that its kind's factory takes (`Kind.keys`), as given or
    defaulted (those left None out)."""
    kind, extra = registry[getattr(section, selector)], section.__pydantic_extra__ or {}
    values = {k: getattr(section, k) if k in type(section).model_fields else extra.get(k) for k in kind.keys}
    return {k: v for k, v in values.items() if v is not None}


def _parse(text, variable, key):
    try:
        parse_expression(text, variable)
    except ExpressionError as err:
        raise ValueError(f"{key}: {err}") from None


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def _as_expression(value):
    """A number where an expression is expected is that constant expression."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return repr(float(value))
    return value


def _gain(value, n: int | None = 3):
    """A gain: one number for every axis, or a list of n (None: one per joint, checked by `build`)."""
    what = "a list of 3 numbers" if n else "a list with one number per joint"
    if isinstance(value, bool):
        raise ValueError(f"must be a number or {what}")
    if isinstance(value, int | float):
        return [value, value, value] if n else [value]
    if isinstance(value, list | tuple):
        if n and len(value) != n:
            raise ValueError(f"must be a number or {what}, got a list of {len(value)}")
        return list(value)
    raise ValueError(f"must be a number or {what}")



class DHRow(Section):
    """One joint of a DH table and the link it moves: joint type, a [m], alpha [rad], d [m],
    theta [rad] (the offset of a revolute joint's angle, or the fixed angle of a prismatic one),
    limits [lower, upper] (rad or m), and the link's mass [kg], centre of mass [m] and inertia
    [kg m^2, the 3x3 about the centre of mass, in the link frame]."""

    type: Literal["revolute", "prismatic"] = "revolute"
    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0
    limits: Pair | None = None
    mass: Positive = 1.0
    com: Triple = [0.0, 0.0, 0.0]
    inertia: Annotated[list[Triple], Field(min_length=3, max_length=3)] = [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]


class Mount(Section):
    """[robot] mount: the arm's base frame on a mobile base, at xyz [m], turned by rpy [rad]."""

    xyz: Triple = [0.0, 0.0, 0.0]
    rpy: Triple = [0.0, 0.0, 0.0]


#: the [robot] keys of a mobile base (`base = "differential-drive"`), any arm kind
BASE_KEYS = ("wheel_radius", "track", "base_mass", "base_inertia", "base_com", "wheel_mass", "wheel_inertia", "mount",
             "base_start", "wheel_rate_limit", "base_speed_limit", "base_yaw_rate_limit", "base_accel_limit",
             "base_yaw_accel_limit")
Inertia = Triple | Annotated[list[Triple], Field(min_length=3, max_length=3)]
NonNegative = Annotated[float, Field(ge=0)]


class Robot(Section):
    """[robot]: model "rtr" (the paper's RTR, section 5; variant "physical" (default) or "paper"
    ((41) as printed), l2, l3, m2, m3, g); "urdf" or "mjcf" (file relative to the scenario file,
    end_effector: a link/body (or MJCF site) name, or a joint's (its child link), tool_offset [m]
    in its frame, locked = {joint = value} for joints off the chain, balance_inertia = true:
    MuJoCo's compiler option balanceinertia, for a file whose inertias violate the triangle
    inequality A + B >= C (default false: such a file is an error)); "dh" (convention "standard"
    or "modified", joints = [[...]] rows, g, tool_offset [m] along the last frame's axes,
    tool_rotation: the tool's axes in the last frame, [roll, pitch, yaw] (rad, R = Rz(yaw)
    Ry(pitch) Rx(roll), as URDF's rpy) or a 3x3 matrix whose columns are the axes, as [task]
    tool_rotation); or a bundled arm "panda", "ur5", "xarm7" (tool_offset); or an arm registered
    with `robots.register` (its keys, docs/design.md "An arm")."""

    model_config = ConfigDict(extra="allow")  # the keys of a registered arm (`robots.register`), checked by its kind

    model: str = "rtr"
    variant: Literal["physical", "paper"] | None = None
    l2: Positive | None = None
    l3: Positive | None = None
    m2: Positive | None = None
    m3: Positive | None = None
    g: Annotated[float, Field(ge=0)] | None = None
    file: str | None = None
    end_effector: str | None = None
    tool_offset: Triple | None = None
    locked: dict[str, float] | None = None
    convention: Literal["standard", "modified"] | None = None
    joints: list[DHRow] | None = None
    balance_inertia: bool | None = None
    tool_rotation: Triple | Annotated[list[Triple], Field(min_length=3, max_length=3)] | None = None
    base: Literal["differential-drive"] | None = None
    wheel_radius: Positive | None = None
    track: Positive | None = None
    base_mass: NonNegative | None = None
    base_inertia: Inertia | None = None
    base_com: Triple | None = None
    wheel_mass: NonNegative | None = None
    wheel_inertia: Inertia | None = None
    mount: Mount | None = None
    base_start: Triple | None = None
    wheel_rate_limit: Positive | None = None
    base_speed_limit: Positive | None = None
    base_yaw_rate_limit: Positive | None = None
    base_accel_limit: Positive | None = None
    base_yaw_accel_limit: Positive | None = None

    _model = field_validator("model")(classmethod(lambda cls, v: _registered(ARMS, v)))

    @model_validator(mode="after")
    def _by_model(self):
        _by_kind(self, ARMS, "model", [k for k in type(self).model_fields if k not in ("model", "base", *BASE_KEYS)])
        if self.base is None:
            given = [k for k in BASE_KEYS if getattr(self, k) is not None]
            if given:
                raise ValueError(f'{given[0]}: a key of a mobile base; set base = "differential-drive"')
        else:
            missing = [k for k in ("wheel_radius", "track") if getattr(self, k) is None]
            if len(missing) == 1:  # both left out: read from the arm's URDF (its wheels), where it has them
                raise ValueError(f'{missing[0]}: base = "differential-drive" needs wheel_radius and track [m] (or '
                                 "neither, to read them from the arm's URDF)")
            if self.model == "rtr":
                raise ValueError('base: the RTR has no kinematic tree to put on a base; use a file, a DH table or a '
                                 'bundled arm')
        return self


class Move(Section):
    """[[path.move]]: kind "line" (to) or "arc" (via, to: the circle through the move's start, via
    and to), points in m."""

    kind: Literal["line", "arc"]
    to: Triple
    via: Triple | None = None

    @model_validator(mode="after")
    def _via(self):
        if self.kind == "arc" and self.via is None:
            raise ValueError('via: an arc move needs via = [x, y, z] (a point on the arc between its ends)')
        if self.kind == "line" and self.via is not None:
            raise ValueError('via: not used with kind = "line"')
        return self


PATH_KEYS = {
    "helix": ("radius", "rise"),
    "parametric": ("x", "y", "z", "u0"),
    "line": ("start", "end"),
    "waypoints": ("points", "closed"),
    "segments": ("start", "move", "blend"),
    "points": ("file", "tolerance"),
}


class Path(Section):
    """[path]: type "helix" (radius, rise), "parametric" (x, y, z in u; u0 where s = 0), "line"
    (start, end), "waypoints" (points, closed: an interpolating quintic spline), "segments" (start,
    [[path.move]] line and arc moves, blend: the radius that rounds each corner) or "points"
    (file: a CSV of x, y, z columns relative to the scenario file, tolerance: a smoothing spline
    within that distance of every point). frame: "frenet" (the paper's; default for helix and
    parametric) or "rotation-minimizing" (exists where the curvature vanishes; default for the
    others), normal: the rotation-minimizing frame's N1 at s = 0 (its component normal to T); or
    a frame registered with `geometry.register_frame` (its keys). projection: "orthogonal" (the
    paper's (7), default: valid inside the tube) or "free" (the foot point moves by its own law,
    s' = s'_d - K_p[0] e_s + projection_gain q1 [1/s], default gain 1: no tube)."""

    model_config = ConfigDict(extra="allow")  # the keys of a registered frame, checked by its kind

    type: Literal["helix", "parametric", "line", "waypoints", "segments", "points"] = "helix"
    frame: str | None = None
    normal: Triple | None = None
    radius: Positive | None = None
    rise: float | None = None
    x: str | None = None
    y: str | None = None
    z: str | None = None
    u0: float | None = None
    start: Triple | None = None
    end: Triple | None = None
    points: list[Triple] | None = None
    closed: bool | None = None
    move: list[Move] | None = None
    blend: Annotated[float, Field(ge=0)] | None = None
    file: str | None = None
    tolerance: Positive | None = None
    projection: Literal["orthogonal", "free"] = "orthogonal"
    projection_gain: Positive | None = None

    _frame = field_validator("frame")(classmethod(lambda cls, v: v if v is None else _registered(FRAMES, v)))

    @field_validator("x", "y", "z", mode="before")
    @classmethod
    def _number_is_expression(cls, v):
        return _as_expression(v)

    @model_validator(mode="after")
    def _by_type(self):
        for other, keys in PATH_KEYS.items():
            if other != self.type:
                _forbid(self, tuple(k for k in keys if k not in PATH_KEYS[self.type]), f'type = "{self.type}"')
        if self.type == "helix":
            self.radius = 1.0 if self.radius is None else self.radius
            self.rise = 1.0 if self.rise is None else self.rise
        elif self.type == "parametric":
            for k in ("x", "y", "z"):
                if getattr(self, k) is None:
                    raise ValueError(f"{k}: a parametric path needs x, y and z as expressions in u")
                _parse(getattr(self, k), "u", k)
            self.u0 = 0.0 if self.u0 is None else self.u0
        else:
            needs = {"line": ("start", "end"), "waypoints": ("points",), "segments": ("start", "move"),
                     "points": ("file",)}[self.type]
            for k in needs:
                if getattr(self, k) is None:
                    raise ValueError(f"{k}: type = \"{self.type}\" needs {' and '.join(needs)}")
            if self.type == "waypoints":
                self.closed = bool(self.closed)
            if self.type == "segments":
                self.blend = 0.0 if self.blend is None else self.blend
            if self.type == "points":
                self.tolerance = 1e-4 if self.tolerance is None else self.tolerance
        if self.frame is None:
            self.frame = "frenet" if self.type in ("helix", "parametric") else "rotation-minimizing"
        if self.projection == "orthogonal":
            _forbid(self, ("projection_gain",), 'projection = "orthogonal"')
        elif self.projection_gain is None:
            self.projection_gain = 1.0
        _by_kind(self, FRAMES, "frame", [k for kind in FRAMES for k in kind.keys if k in type(self).model_fields])
        return self


class Reference(Section):
    """[reference]: s_d = "linear" (rate), "quadratic" (c0 c1 c2), "profile" (from the start to the
    end of an open path at rest: v_max [m/s], a_max [m/s^2], trapezoidal; the run ends completed
    once |e| < tolerance [m] after it), "time-optimal" (the same ends, as fast as velocity_limit,
    acceleration_limit, torque_limit, v_max times safety allow, by TOPP-RA on grid points; s_end
    where a path has no end) or an expression in t; q2d, q3d."""

    s_d: str = "linear"
    rate: float | None = None
    c0: float | None = None
    c1: float | None = None
    c2: float | None = None
    v_max: float | None = None
    a_max: float | None = None
    tolerance: Positive | None = None
    velocity_limit: PerJoint | Literal["model", "none"] | None = None
    acceleration_limit: PerJoint | None = None
    torque_limit: PerJoint | Literal["model", "none"] | None = None
    safety: Annotated[float, Field(gt=0, le=1)] | None = None
    grid: Annotated[int, Field(ge=10, le=MAX_TOPP_GRID)] | None = None
    s_end: float | None = None
    q2d: float = 0.0
    q3d: float = 0.0

    _number_is_expression = field_validator("s_d", mode="before")(
        classmethod(lambda cls, v: _as_expression(v))
    )

    @field_validator("velocity_limit", "acceleration_limit", "torque_limit", mode="before")
    @classmethod
    def _number_is_every_joint(cls, v):
        return v if v is None or isinstance(v, str) else _gain(v, None)

    @field_validator("velocity_limit", "acceleration_limit", "torque_limit")
    @classmethod
    def _positive(cls, v):
        if isinstance(v, list) and not all(x > 0 for x in v):
            raise ValueError("every entry must be > 0")
        return v

    @model_validator(mode="after")
    def _by_kind(self):
        profile_keys = ("v_max", "a_max", "tolerance")
        optimal_keys = ("velocity_limit", "acceleration_limit", "torque_limit", "safety", "grid", "s_end")
        if self.s_d == "time-optimal":
            _forbid(self, ("rate", "c0", "c1", "c2", "a_max"), 's_d = "time-optimal"')
            if self.v_max is not None and not self.v_max > 0:
                raise ValueError(f"v_max: must be > 0, got {self.v_max:g}")
            self.velocity_limit = "model" if self.velocity_limit is None else self.velocity_limit
            self.torque_limit = "model" if self.torque_limit is None else self.torque_limit
            self.safety = 0.95 if self.safety is None else self.safety
            self.grid = 400 if self.grid is None else self.grid
            self.tolerance = 1e-6 if self.tolerance is None else self.tolerance
            if self.torque_limit == "none" and self.acceleration_limit is None:
                raise ValueError('acceleration_limit: s_d = "time-optimal" needs acceleration or torque limits '
                                 '(torque_limit = "none" and no acceleration_limit)')
            return self
        _forbid(self, optimal_keys, f's_d = "{self.s_d}"' if self.s_d in ("linear", "quadratic", "profile")
                else "an s_d expression")
        if self.s_d == "linear":
            _forbid(self, ("c0", "c1", "c2") + profile_keys, 's_d = "linear"')
            self.rate = 0.1 if self.rate is None else self.rate
        elif self.s_d == "quadratic":
            _forbid(self, ("rate",) + profile_keys, 's_d = "quadratic"')
            self.c0 = 0.0 if self.c0 is None else self.c0
            self.c1 = 0.1 if self.c1 is None else self.c1
            self.c2 = -0.0001 if self.c2 is None else self.c2
        elif self.s_d == "profile":
            _forbid(self, ("rate", "c0", "c1", "c2"), 's_d = "profile"')
            for k in ("v_max", "a_max"):
                value = getattr(self, k)
                if value is None:
                    raise ValueError(f'{k}: s_d = "profile" needs v_max [m/s] and a_max [m/s^2]')
                if not value > 0:
                    raise ValueError(f"{k}: must be > 0, got {value:g}")
            self.tolerance = 1e-6 if self.tolerance is None else self.tolerance
        else:
            _forbid(self, ("rate", "c0", "c1", "c2") + profile_keys, "an s_d expression")
            _parse(self.s_d, "t", "s_d")
        return self


class Payload(Section):
    """A point mass the plant's arm carries and its controller does not know: mass [kg] at com [m]
    in the tool frame (from the tool point, along the tool's axes)."""

    mass: Annotated[float, Field(ge=0)]
    com: Triple = [0.0, 0.0, 0.0]


class Plant(Section):
    """[plant]: the simulated arm where it differs from the controller's model. torque_limit: the
    received torque is clipped to +-limit (one number for every joint, one per joint, or "model":
    the arm file's effort limits; absent: no limit); payload = {mass, com} on the tool (file arms);
    mass_scale: each link's mass and inertia times this (one number, or one per joint);
    noise_theta, noise_dtheta: standard deviations of Gaussian noise on what the controller
    measures (rad or m, rad/s or m/s; one number or one per joint; needs [control] period), drawn
    anew at every sample from `seed`. engine: "jax" (the arm's own equations of motion) or
    "mujoco" (the arm's file simulated by MuJoCo; needs [control] period), stepped by `timestep`
    [s] (default: period / [control] substeps) with `integrator` (default "RK4"). damping (JAX
    plant): viscous joint friction -damping theta' the plant adds ("model": the arm file's joint
    damping; one number or one per joint, >= 0; absent: none) - MuJoCo always simulates the
    file's damping and friction loss. Or an engine registered with `plants.register` (its keys)."""

    model_config = ConfigDict(extra="allow")  # the keys of a registered plant, checked by its kind

    engine: str = "jax"
    timestep: Positive | None = None
    integrator: Literal["Euler", "RK4", "implicit", "implicitfast"] | None = None
    torque_limit: PerJoint | Literal["model"] | None = None
    payload: Payload | None = None
    mass_scale: PerJoint | None = None
    noise_theta: PerJoint | None = None
    noise_dtheta: PerJoint | None = None
    seed: Annotated[int, Field(ge=0, le=MAX_SEED)] = 0
    damping: PerJoint | Literal["model"] | None = None

    @field_validator("noise_theta", "noise_dtheta", mode="before")
    @classmethod
    def _noise_every_joint(cls, v):
        return v if v is None else _gain(v, None)

    @field_validator("noise_theta", "noise_dtheta")
    @classmethod
    def _not_negative(cls, v):
        if v is not None and not all(x >= 0 for x in v):
            raise ValueError("every standard deviation must be >= 0")
        return v

    @field_validator("damping", mode="before")
    @classmethod
    def _damping_every_joint(cls, v):
        return v if v is None or isinstance(v, str) else _gain(v, None)

    @field_validator("damping")
    @classmethod
    def _damping_not_negative(cls, v):
        if isinstance(v, list) and not all(x >= 0 for x in v):
            raise ValueError("every entry must be >= 0")
        return v

    _engine = field_validator("engine")(classmethod(lambda cls, v: _registered(PLANTS, v)))

    @model_validator(mode="after")
    def _engine_keys(self):
        _by_kind(self, PLANTS, "engine", [k for kind in PLANTS for k in kind.keys if k in type(self).model_fields])
        return self

    @field_validator("torque_limit", "mass_scale", mode="before")
    @classmethod
    def _number_is_every_joint(cls, v):
        return v if v is None or isinstance(v, str) else _gain(v, None)

    @field_validator("torque_limit", "mass_scale")
    @classmethod
    def _positive(cls, v):
        if isinstance(v, list) and not all(x > 0 for x in v):
            raise ValueError("every entry must be > 0")
        return v


class Control(Section):
    """[control]: period [s]: the controller is evaluated every period and its torque held in
    between (zero-order hold), the plant integrated by `substeps` RK4 steps per period; absent:
    the continuous loop (the controller at every instant, an adaptive solver)."""

    period: Positive | None = None
    substeps: Annotated[int, Field(ge=1, le=10_000)] = 10


class Task(Section):
    """[task]: orientation "free" (default: the 3-D position task of (36)) or "path": the tool held
    at a fixed rotation relative to the path frame at the foot point, tool_rotation = [roll, pitch,
    yaw] (rad, R = Rz(yaw) Ry(pitch) Rx(roll) about the axes T, N1, N2, as in URDF) or a 3x3
    matrix whose columns are the tool's axes in (T, N1, N2); the error decays at [controller] ko.
    Needs an arm with at least 6 joints."""

    orientation: Literal["free", "path"] = "free"
    tool_rotation: Triple | Annotated[list[Triple], Field(min_length=3, max_length=3)] | None = None

    @model_validator(mode="after")
    def _rotation(self):
        if self.orientation == "free" and self.tool_rotation is not None:
            raise ValueError('tool_rotation: only with orientation = "path"')
        if self.orientation == "path" and self.tool_rotation is None:
            self.tool_rotation = [0.0, 0.0, 0.0]
        return self


class Controller(Section):
    """[controller]: formulation "consistent" (default) or "paper"; K_p (a number or one per path
    coordinate s, q2, q3), K_d (a number or one per joint; left out: the paper's 50 for the RTR, and
    for an arm from a file about 10/s times M's diagonal at its home posture, `control.damping_gains`,
    so that the loop is not stiff; the resolved scenario.toml gives the numbers);
    q2_switch: |q2| below which the paper's law is singular enough to hand over to the consistent
    one (near_path = "switch", default) or to stop the run (near_path = "stop"); model_variant:
    the RTR variant the dynamic controller (37) uses as its model of M, C, D (default: the
    robot's own variant - a matched model). For arms with more than 3 joints: nullspace, the
    secondary objective moved in the task's null space ("joint-limits", the default for n > 3,
    "posture", "manipulability", "arm-manipulability", "heading" (a mobile base) or "none") with its
    nullspace_gain [1/s], and the damped pseudo-inverse's damping (lambda_max) and damping_threshold (the smallest singular value of
    Pbar J below which damping starts); ko [1/s], the rate at which the tool's orientation error
    decays with [task] orientation = "path". law: the dynamic control law, "computed" (default: the
    computed torque (37) with the model's M, C, D) or "adaptive" (Slotine-Li: the model's inertial
    parameters named in `adapt` - default all - are estimated on line at the rates `gamma`, Gamma's
    diagonal, one number or one per adapted parameter)."""

    formulation: Literal["consistent", "paper"] = "consistent"
    kp: Triple = [0.05, 0.05, 0.05]
    kd: PerJoint | None = None  # None: RTR_KD for the RTR, else derived from the arm (`resolve`)
    q2_switch: Positive = 1e-3
    near_path: Literal["switch", "stop"] = "switch"
    model_variant: Literal["physical", "paper"] | None = None
    nullspace: Literal["joint-limits", "posture", "manipulability", "arm-manipulability", "heading", "none"] | None = None
    nullspace_gain: Positive = 1.0
    damping: Annotated[float, Field(ge=0)] = 1e-2
    damping_threshold: Positive = 1e-2
    ko: Annotated[float, Field(gt=0)] = 1.0
    law: Literal["computed", "adaptive"] = "computed"
    gamma: list[float] | None = None
    adapt: Annotated[list[str], Field(min_length=1)] | None = None

    _kp = field_validator("kp", mode="before")(classmethod(lambda cls, v: _gain(v, 3)))
    _gamma = field_validator("gamma", mode="before")(classmethod(lambda cls, v: v if v is None else _gain(v, None)))
    _kd = field_validator("kd", mode="before")(classmethod(lambda cls, v: _gain(v, None)))

    @field_validator("kp", "kd", "gamma")
    @classmethod
    def _positive(cls, v):
        if v is not None and not all(x > 0 for x in v):
            raise ValueError("every gain must be > 0")
        return v

    @model_validator(mode="after")
    def _adaptive_keys(self):
        if self.law != "adaptive":
            given = [k for k in ("gamma", "adapt") if getattr(self, k) is not None]
            if given:
                raise ValueError(f'{given[0]}: only with law = "adaptive"')
        elif self.gamma is None:
            self.gamma = [1.0]
        return self


class Initial(Section):
    """[initial]: s0 (arc length of the start), offset = [q2, q3] or theta = [one per joint],
    dtheta (one per joint; zero when left out), elbow (the RTR's closed-form inverse kinematics),
    seed (one per joint: where damped least squares starts for an offset start; default the arm's
    home posture)."""

    s0: float = 0.0
    offset: Pair | None = None
    theta: PerJoint | None = None
    dtheta: PerJoint | None = None
    elbow: Literal["up", "down"] = "up"
    seed: PerJoint | None = None

    @model_validator(mode="after")
    def _one_start(self):
        if self.offset is not None and self.theta is not None:
            raise ValueError("offset, theta: give one of offset and theta, not both")
        if self.offset is None and self.theta is None:
            self.offset = [0.1, 0.1]
        return self


class Simulation(Section):
    """[simulation]: horizon, output step, tolerances, and the limits that stop a run."""

    t_end: Positive = 300.0
    output_dt: Positive = 0.1
    rtol: Annotated[float, Field(gt=0, lt=1)] = 1e-10
    atol: Positive = 1e-10
    singular_margin: Annotated[float, Field(ge=0, lt=1)] = 1e-2
    tube: Annotated[float, Field(gt=0, lt=1)] = 0.9
    kappa_min: Annotated[float, Field(ge=0)] = 1e-6
    limit_margin: Annotated[float, Field(ge=0)] = 1e-3
    max_steps: Annotated[int, Field(gt=0, le=100_000_000)] = 100_000

    @model_validator(mode="after")
    def _steps(self):
        if self.output_dt > self.t_end:
            raise ValueError(f"output_dt: must not exceed t_end = {self.t_end:g}")
        if self.t_end / self.output_dt > 10_000_000:
            raise ValueError("output_dt: more than 10 million output rows; choose a larger output_dt")
        return self


class Scenario(Section):
    """A whole scenario file."""

    name: str = ""
    description: str = ""
    robot: Robot = Field(default_factory=Robot)
    path: Path = Field(default_factory=Path)
    reference: Reference = Field(default_factory=Reference)
    task: Task = Field(default_factory=Task)
    plant: Plant = Field(default_factory=Plant)
    control: Control = Field(default_factory=Control)
    controller: Controller = Field(default_factory=Controller)
    initial: Initial = Field(default_factory=Initial)
    simulation: Simulation = Field(default_factory=Simulation)
