"""From a validated Scenario to the objects of the lower layers: arm model and plant, curve and
path frame, reference, controllers, closed loop, numerical choices and the checked start."""

from __future__ import annotations

import csv
import dataclasses
import functools
import inspect
import io

import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._jax import device_array
from .._limits import MAX_PATH_POINTS, InputFileError, read_limited
from .._programs import mapped
from ..control import (
    SECONDARY,
    AbstractDynamicController,
    AbstractOrientationTask,
    AdaptiveController,
    DampedPseudoInverse,
    DynamicController,
    Expression,
    FreeOrientation,
    KinematicController,
    Limits,
    PathOrientation,
    Profile,
    Quadratic,
    Reference,
    TimeOptimalError,
    damping_gains,
    time_optimal_reference,
    tool_rotation_from_rpy,
)
from ..geometry import (
    FRAMES,
    AbstractCurve,
    AbstractFoot,
    AbstractPathFrame,
    Helix,
    Line,
    ParametricCurve,
    Segments,
    SmoothingSpline,
    Waypoints,
    make_foot,
)
from ..plants import PLANTS, AbstractPlant, NoisyMeasurement
from ..robots import ARMS, AbstractArm, ArmFileError, BaseError, differential_drive, platform_from_urdf
from ..simulation import (
    AbstractMethod,
    ClosedLoop,
    Continuous,
    ExportedSolveCache,
    InitialStateError,
    LoopState,
    MuJoCo,
    Result,
    Sampled,
    default_solver,
    default_stepsize_controller,
    initial_state,
    simulate,
)
from ._expressions import parse_expression
from ._load import ScenarioError
from ._schema import Scenario, kind_keys


def _labelled(builder):
    """A public builder whose ScenarioErrors name the scenario: the builders raise them with the
    key alone (`ScenarioError(None, key, message)`), and they get the `label` argument's name as
    they leave the entry point that was given one (one place, not a label threaded through every
    builder; called without a label, the error names the key alone)."""
    signature = inspect.signature(builder)

    @functools.wraps(builder)
    def labelled(*args, **kwargs):
        try:
            return builder(*args, **kwargs)
        except ScenarioError as err:
            given = signature.bind(*args, **kwargs).arguments
            if err.source is not None or "label" not in given:  # named already, or by the caller's caller
                raise
            raise err.about(given["label"]) from None
    return labelled


@dataclasses.dataclass
class Built:
    """Everything `simulate` needs, built from one scenario. `scenario` is resolved: lists with
    one entry per joint have the arm's number of entries."""

    scenario: Scenario
    loop: ClosedLoop
    state0: LoopState
    arm: AbstractArm  # the robot's own arm (the plant's before its model errors: payload, mass scale)
    solver: diffrax.AbstractSolver
    stepsize_controller: diffrax.AbstractStepSizeController

    def simulate_kwargs(self) -> dict:
        """The keyword arguments of `simulation.simulate` (the continuous loop)."""
        sim = self.scenario.simulation
        return dict(t_end=sim.t_end, output_dt=sim.output_dt, solver=self.solver,
                    stepsize_controller=self.stepsize_controller, max_steps=sim.max_steps)

    def method(self) -> AbstractMethod:
        """How the scenario is simulated: `Continuous` (the scenario's solver, step-size controller
        and max_steps), or with [control] period `Sampled` ([control] substeps), or, for a plant
        that integrates itself (a plant kind registered with `sampled`: MuJoCo), `MuJoCo`."""
        control, sim = self.scenario.control, self.scenario.simulation
        if control.period is None:
            return Continuous(solver=self.solver, stepsize_controller=self.stepsize_controller, max_steps=sim.max_steps)
        if PLANTS[self.scenario.plant.engine].option("sampled", False):
            return MuJoCo(period=control.period)
        return Sampled(period=control.period, substeps=control.substeps)

    def simulate(self, progress: bool | None = False, exported: ExportedSolveCache | None = None) -> Result:
        """The run: `simulation.simulate` by `method()`. `exported`: the exported solves
        (`simulation.ExportedSolveCache`, found by their structure) where the method takes them."""
        sim = self.scenario.simulation
        return simulate(self.loop, self.state0, sim.t_end, sim.output_dt, method=self.method(), progress=progress,
                        exported=exported)


def _num(x) -> jnp.ndarray:
    """Numbers enter the modules as arrays, so that scenarios differing only in numbers share
    one compiled solve (Python floats would be compile-time constants)."""
    return device_array(float(x))


def _keyed(err: Exception, section: str, keys, fallback: str) -> tuple[str, str]:
    """(`[section] key`, message) of a factory's ValueError: "key: message" names one of `keys`,
    anything else is about `fallback`."""
    text = str(err)
    key, sep, rest = text.partition(": ")
    if sep and key in keys:
        return f"[{section}] {key}", rest
    return f"[{section}] {fallback}", text


@_labelled
def make_arm(robot, variant: str | None = None, label: str | None = None) -> AbstractArm:
    """[robot] as an arm model: the factory `robots.ARMS[model]` registers, called with the
    [robot] keys its kind takes; `variant` overrides the RTR's (the controller's model_variant).
    A file that cannot be read as an arm is a ScenarioError naming the key and the element."""
    arm = _make_fixed_arm(robot, variant)
    if getattr(robot, "base", None) is None:
        return arm
    mount = robot.mount
    keys = ("wheel_radius", "track", "base_mass", "base_inertia", "base_com", "wheel_mass", "wheel_inertia",
            "wheel_rate_limit")
    given = {k: getattr(robot, k) for k in keys if getattr(robot, k) is not None}
    limits = {"base_speed_limit": "speed_limit", "base_yaw_rate_limit": "yaw_rate_limit",
              "base_accel_limit": "acceleration_limit", "base_yaw_accel_limit": "yaw_acceleration_limit"}
    given.update({arg: getattr(robot, k) for k, arg in limits.items() if getattr(robot, k) is not None})
    try:
        if "wheel_radius" not in given:  # the platform from the arm's URDF: its wheels, the links fixed to its root
            source = getattr(arm, "source", None)
            if source is None or source.kind != "urdf":
                raise BaseError("wheel_radius", 'base = "differential-drive" needs wheel_radius and track [m] (only an '
                                                "arm from a URDF with two wheels gives them)")
            platform = platform_from_urdf(source.file, arm.joint_names)
            if "wheel_inertia" in given:  # the wheels given by hand: the left one mirrors the right one
                platform.pop("left_wheel_inertia"), platform.pop("left_wheel_com")
            given = {**platform, **given}
        return differential_drive(arm, mount_xyz=(0.0, 0.0, 0.0) if mount is None else mount.xyz,
                                  mount_rpy=(0.0, 0.0, 0.0) if mount is None else mount.rpy,
                                  start=robot.base_start or (0.0, 0.0, 0.0), **given)
    except BaseError as err:
        raise ScenarioError(None, f"[robot] {err.key}", str(err).partition(": ")[2]) from None


def _make_fixed_arm(robot, variant: str | None) -> AbstractArm:
    kind = ARMS[robot.model]
    keys = kind_keys(robot, ARMS, "model")
    if variant is not None:
        keys["variant"] = variant
    try:
        return kind.factory(**keys)
    except ImportError as err:  # a bundled arm without example-robot-data installed
        raise ScenarioError(None, "[robot] model", str(err)) from None
    except ArmFileError as err:
        element = getattr(err, "element", "")
        key = next((k for k in kind.keys if k in ("end_effector", "locked") and element.startswith(k)), None)
        key = key or next((k for k in ("file", "joints") if k in kind.keys), "model")
        if element == "tool_rotation" and "tool_rotation" in kind.keys:
            key = "tool_rotation"
        if getattr(robot, "base", None) is not None and "floating base" in str(err):
            raise ScenarioError(None, "[robot] base", f"the arm's file already has a floating base ({element}): "
                                                       "remove its free joint to put the arm on wheels") from None
        raise ScenarioError(None, f"[robot] {key}", str(err)) from None
    except ValueError as err:
        raise ScenarioError(None, *_keyed(err, "robot", kind.keys, "model")) from None


def read_points(file: str) -> np.ndarray:
    """The x, y, z columns of a CSV file (a header naming them; other columns are ignored) as an
    N x 3 array [m]; a missing, empty or non-numeric file is a ScenarioError naming [path] file and
    the line, never the line's text (the file may be anything the scenario names)."""
    def bad(message):
        return ScenarioError(None, "[path] file", f"{file}: {message}")

    try:
        text = read_limited(file).decode("utf-8")
    except InputFileError as err:
        raise bad(str(err)) from None
    except UnicodeDecodeError as err:
        raise bad(f"cannot read it: not UTF-8 text (byte {err.start})") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        rows = [(reader.line_num, row) for row in reader if row and any(cell.strip() for cell in row)]
    except csv.Error as err:  # its messages name the line, never its text
        raise bad(f"cannot read it as CSV (line {reader.line_num}: {err})") from None
    if len(rows) > MAX_PATH_POINTS + 1:
        raise bad(f"{len(rows) - 1} points, more than the limit of {MAX_PATH_POINTS} (MAX_PATH_POINTS)")
    if not rows:
        raise bad("is empty; write a header x,y,z and one point per line")
    first, header = rows[0][0], [cell.strip().lower() for cell in rows[0][1]]
    if not {"x", "y", "z"} <= set(header):
        raise bad(f"line {first}: the first line must name the columns x, y, z (a header x,y,z, then one point per line)")
    columns = [header.index(k) for k in ("x", "y", "z")]
    points = []
    for line, row in rows[1:]:
        try:
            point = [float(row[c]) for c in columns]
        except (IndexError, ValueError):
            raise bad(f"line {line}: x, y, z must be numbers") from None
        if not all(np.isfinite(point)):
            raise bad(f"line {line}: x, y, z must be finite (NaN or inf found)")
        points.append(point)
    if not points:
        raise bad("has a header but no points")
    return np.asarray(points, dtype=float)


@_labelled
def make_curve(path, label: str | None = None) -> AbstractCurve:
    """[path] as a curve; bad geometry (repeated points, a collinear arc, a corner without blend,
    ...) is a ScenarioError naming the key."""
    if path.type == "helix":
        return Helix(radius=_num(path.radius), rise=_num(path.rise))
    if path.type == "parametric":
        return ParametricCurve(
            x=parse_expression(path.x, "u"), y=parse_expression(path.y, "u"), z=parse_expression(path.z, "u")
        )
    key = {"line": "end", "waypoints": "points", "segments": "move", "points": "file"}[path.type]
    try:
        if path.type == "line":
            return Line(path.start, path.end)
        if path.type == "waypoints":
            return Waypoints(path.points, closed=path.closed)
        if path.type == "segments":
            moves = [m.model_dump(exclude_none=True) for m in path.move]
            return Segments(path.start, moves, blend=path.blend)
        return SmoothingSpline(read_points(path.file), path.tolerance)
    except ValueError as err:
        if isinstance(err, ScenarioError):
            raise
        raise ScenarioError(None, f"[path] {key}", str(err)) from None


@_labelled
def make_frame(path, simulation, label: str | None = None) -> AbstractPathFrame:
    """[path] as a path frame on its curve: the factory `geometry.FRAMES[frame]` registers."""
    curve = make_curve(path)
    kind = FRAMES[path.frame]
    try:
        return kind.factory(curve, tube=_num(simulation.tube), u0=_num(path_start(path)),
                            kappa_min=_num(simulation.kappa_min), **kind_keys(path, FRAMES, "frame"))
    except ValueError as err:
        if isinstance(err, ScenarioError):
            raise
        raise ScenarioError(None, *_keyed(err, "path", kind.keys, "frame")) from None


def make_foot_of(path) -> AbstractFoot:
    """[path] projection as the foot point's law (`geometry.OrthogonalFoot` | `FreeFoot(gain)`)."""
    gain = None if path.projection_gain is None else _num(path.projection_gain)
    return make_foot(path.projection, gain)


@_labelled
def make_reference(ref, s0: float = 0.0, curve: AbstractCurve | None = None, label: str | None = None) -> Reference:
    """[reference] as xi_d(t); a profile runs from the start's s0 to the end of the (open) path."""
    if ref.s_d == "linear":
        # as a quadratic with c2 = 0, so that linear and quadratic cases batch together
        s_d = Quadratic(c0=_num(0.0), c1=_num(ref.rate), c2=_num(0.0))
    elif ref.s_d == "quadratic":
        s_d = Quadratic(c0=_num(ref.c0), c1=_num(ref.c1), c2=_num(ref.c2))
    elif ref.s_d == "profile":
        length = None if curve is None else curve.length()
        if length is None or curve.closed:
            raise ScenarioError(None, "[reference] s_d", '"profile" runs to the end of an open path (type line, '
                                "waypoints, segments or points); this path has no end: use linear or an expression")
        if not 0.0 <= s0 < length:
            raise ScenarioError(None, "[initial] s0", f"must lie on the path, in [0, {length:.6g}) m, for a profile")
        s_d = Profile(s0=_num(s0), s1=_num(length), v_max=_num(ref.v_max), a_max=_num(ref.a_max),
                      tolerance=_num(ref.tolerance))
    elif ref.s_d == "time-optimal":
        # a placeholder at rest at s0: `with_time_optimal` plans the real one on the built loop
        time_optimal_span(ref, s0, curve)
        s_d = Quadratic(c0=_num(s0), c1=_num(0.0), c2=_num(0.0))
    else:
        s_d = Expression(function=parse_expression(ref.s_d, "t"), text=ref.s_d)
    return Reference(s_d=s_d, q2d=_num(ref.q2d), q3d=_num(ref.q3d))


def time_optimal_span(ref, s0: float, curve: AbstractCurve | None) -> tuple[float, float]:
    """(s0, s1) of a time-optimal s_d: from the start to the end of an open path, or to [reference]
    s_end where given (needed where the path has no end); a closed path is refused."""
    length = None if curve is None else curve.length()
    if curve is not None and curve.closed:
        raise ScenarioError(None, "[reference] s_d", '"time-optimal" runs from rest to rest to the end of an open '
                                                      "path; this path is closed (no end): use linear or an expression")
    if ref.s_end is None and length is None:
        raise ScenarioError(None, "[reference] s_end", '"time-optimal" on a path with no end needs s_end, the arc '
                                                        "length [m] where the motion ends at rest")
    s1 = float(length) if ref.s_end is None else float(ref.s_end)
    if length is not None and s1 > float(length):
        raise ScenarioError(None, "[reference] s_end", f"must lie on the path, <= its length {float(length):.6g} m")
    if not (s1 > s0 and s0 >= 0.0):
        raise ScenarioError(None, "[initial] s0" if ref.s_end is None else "[reference] s_end",
                            f"the time-optimal motion needs 0 <= s0 < s_end: s0 = {s0:g} m, s_end = {s1:.6g} m")
    return s0, s1


def _file_limits(value, arm: AbstractArm, attribute: str, key: str, what: str):
    """A per-joint limit of [reference] time-optimal: the arm file's ("model"), none ("none"), or
    the numbers given (1 or n)."""
    n = arm.n_joints
    if value is None or value == "none":
        return None
    if value == "model":
        limits = getattr(arm, attribute, None)
        if limits is None:
            raise ScenarioError(None, f"[reference] {key}", f'"model": {type(arm).__name__} gives no {what} limits; '
                                                            'give one number per joint (or "none")')
        names = getattr(arm, "joint_names", None) or [f"joint{i + 1}" for i in range(n)]
        missing = [name for name, v in zip(names, np.asarray(limits)) if not (np.isfinite(v) and v > 0)]
        if missing:
            raise ScenarioError(None, f"[reference] {key}", f'"model": joint{"s" if len(missing) > 1 else ""} '
                                f"{', '.join(missing)} (of {n}) {'have' if len(missing) > 1 else 'has'} no {what} limit "
                                "in the arm's file; give one number per joint")
        return np.asarray(limits, dtype=float)
    return np.asarray(per_joint(value, n, f"[reference] {key}"), dtype=float)


def time_optimal_limits(ref, arm: AbstractArm) -> Limits:
    """[reference] limits of a time-optimal s_d, resolved against the arm (its file's where "model")."""
    return Limits(velocity=_file_limits(ref.velocity_limit, arm, "velocity_limits", "velocity_limit", "velocity"),
                  acceleration=_file_limits(ref.acceleration_limit, arm, "", "acceleration_limit", "acceleration"),
                  torque=_file_limits(ref.torque_limit, arm, "effort_limits", "torque_limit", "effort"),
                  v_max=ref.v_max, safety=ref.safety)


def with_time_optimal(scenario: Scenario, loop: ClosedLoop) -> ClosedLoop:
    """The loop with its time-optimal s_d planned (`control.time_optimal_reference`): the nominal
    path from the start's posture on the path at s0 (the scenario's elbow and seed, offset 0), the
    controller's model and kinematic law."""
    ref, ini = scenario.reference, scenario.initial
    model, kinematic = loop.controller.model, loop.controller.kinematic
    s0, s1 = time_optimal_span(ref, ini.s0, kinematic.frame.curve)
    limits = time_optimal_limits(ref, model)
    start = dict(start_arguments(scenario), offset=(0.0, 0.0), theta=None, dtheta=None)
    try:
        on_path = initial_state(loop, **start)
    except InitialStateError as err:
        section, _, key = err.key.partition(".")
        raise ScenarioError(None, f"[{section}]" + (f" {key}" if key else ""),
                            f"the time-optimal plan's start on the path: {err}") from None
    names = getattr(model, "joint_names", None)
    try:
        reference, _ = time_optimal_reference(kinematic, model, loop.plant.measure(on_path.plant)[0], on_path.u, s0, s1,
                                              limits, points=ref.grid, tolerance=ref.tolerance, names=names)
    except TimeOptimalError as err:
        raise ScenarioError(None, err.key, str(err)) from None
    return eqx.tree_at(lambda l: l.controller.kinematic.reference, loop, reference)


def make_orientation(task, ctl, model: AbstractArm) -> AbstractOrientationTask:
    """[task] as the orientation rows of (36): none, or the tool held relative to the path frame."""
    if task.orientation == "free":
        return FreeOrientation()
    R = np.asarray(task.tool_rotation, dtype=float)
    try:
        R = R if R.shape == (3, 3) else np.asarray(tool_rotation_from_rpy(*R))
        orientation = PathOrientation(tool_rotation=device_array(R), ko=_num(ctl.ko))
    except ValueError as err:
        raise ScenarioError(None, "[task] tool_rotation", str(err)) from None
    try:
        orientation.check(model)
    except ValueError as err:
        raise ScenarioError(None, "[task] orientation", str(err)) from None
    return orientation


def make_redundancy(ctl, n: int, base: bool = False) -> dict:
    """The secondary objective and damped inverse of (36) for n > 3 joints (none for n = 3);
    `base`: the arm is on a mobile base (its own objectives, "heading" and "arm-manipulability")."""
    if n == 3:
        return {}
    name = ctl.nullspace or "joint-limits"
    if name in ("heading", "arm-manipulability") and not base:
        raise ScenarioError(None, "[controller] nullspace", f'"{name}" is for an arm on a mobile base (robot.base = '
                                                             '"differential-drive"); valid here: joint-limits, posture, '
                                                             "manipulability, none")
    secondary = SECONDARY[name]() if name == "none" else SECONDARY[name](gain=_num(ctl.nullspace_gain))
    return dict(secondary=secondary,
                inverse=DampedPseudoInverse(threshold=_num(ctl.damping_threshold), max_damping=_num(ctl.damping)))


def plant_arm(arm: AbstractArm, mass_scale=None, payload_mass=None, payload_com=None) -> AbstractArm:
    """The plant's arm: the robot's, with each link's mass and inertia scaled (the RTR: m2, m3 by
    the scale of joints 2, 3) and a payload on the tool, where given (traceable: a sweep varies
    them)."""
    if mass_scale is not None:
        arm = arm.with_mass_scale(device_array(mass_scale, float))
    if payload_mass is not None:
        com = jnp.zeros(3) if payload_com is None else device_array(payload_com, float)
        arm = arm.with_payload(device_array(payload_mass, float), com)
    return arm


def make_plant(plant, arm: AbstractArm, robot=None, control=None) -> AbstractPlant:
    """[plant] as the simulated arm: the factory `plants.PLANTS[engine]` registers, given the
    robot's arm with a payload or scaled masses where given (a model error the controller does not
    know), its torque limit, and the [plant] keys its kind takes; noisy measurement wraps it.
    `robot` is not needed (the arm carries its file); `control` is the [control] section."""
    n = arm.n_joints
    kind = PLANTS[plant.engine]
    if kind.option("sampled") and (control is None or control.period is None):
        raise ScenarioError(None, "[plant] engine", f'"{plant.engine}" runs sampled control: set [control] period '
                                                    '(e.g. 1e-3 s), or use engine = "jax"')
    scale = None if plant.mass_scale is None else per_joint(plant.mass_scale, n, "[plant] mass_scale")
    if scale is not None and not type(arm).takes_mass_scale:
        raise ScenarioError(None, "[plant] mass_scale", f"not supported for {type(arm).__name__}")
    if plant.payload is not None and not type(arm).takes_payload:
        raise ScenarioError(None, "[plant] payload", 'needs an arm from a file, a DH table or a bundled arm (the RTR: '
                                                     "use mass_scale)")
    payload = (None, None) if plant.payload is None else (plant.payload.mass, plant.payload.com)
    simulated = plant_arm(arm, scale, *payload)
    limit = None
    if plant.torque_limit == "model":
        effort = getattr(arm, "effort_limits", None)
        if effort is None:
            raise ScenarioError(None, "[plant] torque_limit", f'"model": {type(arm).__name__} gives no effort limits; '
                                                              "give one number per joint")
        names = getattr(arm, "joint_names", None) or [f"joint{i + 1}" for i in range(n)]
        unlimited = [name for name, e in zip(names, np.asarray(effort)) if not np.isfinite(e)]
        if unlimited:
            several = len(unlimited) > 1
            raise ScenarioError(None, "[plant] torque_limit", f'"model": joint{"s" if several else ""} '
                                f"{', '.join(unlimited)} (of {n}) {'have' if several else 'has'} no effort limit (a "
                                'URDF\'s effort="0", or none given, means none); give one number per joint')
        limit = device_array(effort, float)
    elif plant.torque_limit is not None:
        limit = device_array(per_joint(plant.torque_limit, n, "[plant] torque_limit"), float)
    keys = kind_keys(plant, PLANTS, "engine")
    if "damping" in keys:
        keys["damping"] = make_damping(plant, arm)
    try:
        simulated_plant = kind.factory(simulated, model=arm, torque_limit=limit, mass_scale=scale,
                                       payload=None if plant.payload is None else payload,
                                       period=None if control is None else control.period,
                                       substeps=None if control is None else control.substeps, **keys)
    except ArmFileError as err:
        raise ScenarioError(None, "[plant] engine", str(err)) from None
    except ValueError as err:
        raise ScenarioError(None, *_keyed(err, "plant", kind.keys, "engine")) from None
    if plant.noise_theta is None and plant.noise_dtheta is None:
        return simulated_plant
    sigma_theta = per_joint(plant.noise_theta or [0.0], n, "[plant] noise_theta")
    sigma_dtheta = per_joint(plant.noise_dtheta or [0.0], n, "[plant] noise_dtheta")
    return NoisyMeasurement.seeded(simulated_plant, sigma_theta, sigma_dtheta, seed=plant.seed)


def make_damping(plant, arm: AbstractArm):
    """[plant] damping for the JAX plant: the arm file's ("model") or the numbers given; None."""
    if plant.damping is None:
        return None
    if plant.damping == "model":
        damping = getattr(arm, "damping", None)
        if damping is None:
            raise ScenarioError(None, "[plant] damping", f'"model": {type(arm).__name__} has no joint damping from a '
                                                         "file; give one number per joint")
        return device_array(damping, float)
    return device_array(per_joint(plant.damping, arm.n_joints, "[plant] damping"), float)


def per_joint(values: list[float], n: int, key: str, what: str = "joint") -> list[float]:
    """One number for every joint (or other `what`), or n numbers; anything else names the key."""
    if len(values) == 1:
        return list(values) * n
    if len(values) != n:
        has = f"the arm has {n} joints" if what == "joint" else f"one per {what}"
        raise ScenarioError(None, key, f"needs 1 or {n} entries ({has}), got {len(values)}")
    return list(values)


#: the RTR's K_d where the scenario gives none: the paper's (section 5)
RTR_KD = 50.0


@_labelled
def resolve(scenario: Scenario, n: int, label: str | None = None, arm: AbstractArm | None = None) -> Scenario:
    """The scenario with per-joint lists of n entries (K_d broadcast, theta' zero if left out) and
    MuJoCo's timestep (period / substeps if left out). K_d left out: the RTR's RTR_KD, an arm from
    a file's from its inertia (`control.damping_gains` of `arm`, made from [robot] where not given)."""
    ctl, ini = scenario.controller, scenario.initial
    kd = ctl.kd
    if kd is None:
        kd = [RTR_KD] if scenario.robot.model == "rtr" else damping_gains(arm or make_arm(scenario.robot))
    kd = per_joint(kd, n, "[controller] kd")
    dtheta = [0.0] * n if ini.dtheta is None else ini.dtheta
    if len(dtheta) != n:
        raise ScenarioError(None, "[initial] dtheta", f"needs {n} joint velocities (the arm has {n} joints), got {len(dtheta)}")
    m = n if arm is None else arm.n_coordinates  # a mobile base: x, y, phi, the wheels, the joints
    if ini.theta is not None and len(ini.theta) != m:
        has = f"the arm has {n} joints" if m == n else f"x, y, phi, 2 wheels and {m - 5} joints"
        raise ScenarioError(None, "[initial] theta", f"needs {m} joint values ({has}), got {len(ini.theta)}")
    plant, control = scenario.plant, scenario.control
    if plant.engine == "mujoco" and plant.timestep is None and control.period is not None:
        plant = plant.model_copy(update={"timestep": control.period / control.substeps})
    return scenario.model_copy(update={"controller": ctl.model_copy(update={"kd": kd}),
                                       "initial": ini.model_copy(update={"dtheta": dtheta}), "plant": plant})


@_labelled
def build_loop(scenario: Scenario, label: str | None = None) -> tuple[Scenario, ClosedLoop]:
    """The resolved scenario and its closed loop (no start yet)."""
    scenario, loop, _ = _assemble(scenario)
    return scenario, loop


def _assemble(scenario: Scenario) -> tuple[Scenario, ClosedLoop, AbstractArm]:
    """`build_loop`, and the robot's own arm (before the plant's model errors)."""
    rb, ctl, sim = scenario.robot, scenario.controller, scenario.simulation
    arm = make_arm(rb)
    if arm.n_joints < 3:
        raise ScenarioError(None, "[robot]", f"a 3-D position task needs at least 3 joints; the arm has {arm.n_joints}")
    if ctl.model_variant is not None and "variant" not in ARMS[rb.model].keys:
        raise ScenarioError(None, "[controller] model_variant", 'only for robot.model = "rtr"')
    if ctl.formulation == "paper" and arm.n_joints != 3:
        raise ScenarioError(None, "[controller] formulation", f'"paper" needs 3 joints (the paper\'s P is square); '
                                   f'the arm has {arm.n_joints}: use "consistent"')
    if ctl.formulation == "paper" and scenario.path.projection != "orthogonal":
        raise ScenarioError(None, "[path] projection", f'"{scenario.path.projection}" needs formulation = "consistent" '
                                   "(the paper's P, R are the orthogonal projection's by construction)")
    scenario = resolve(scenario, arm.n_joints, arm=arm)
    ctl = scenario.controller
    frame = make_frame(scenario.path, sim)
    reference = make_reference(scenario.reference, scenario.initial.s0, frame.curve)
    ends = (0.0, float(sim.t_end))
    xi, dxi = mapped(reference, "xi_d_and_rate", device_array(ends))  # one cached program for both ends
    for t, x, dx in zip(ends, np.asarray(xi), np.asarray(dxi), strict=True):
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(dx))):
            raise ScenarioError(None, "[reference] s_d", f"s_d or its rate is not finite at t = {t:g} s")
    model = arm if ctl.model_variant in (None, rb.variant) else make_arm(rb, ctl.model_variant)
    orientation = make_orientation(scenario.task, ctl, model)
    kinematic = KinematicController(frame=frame, orientation=orientation, reference=reference, kp=device_array(ctl.kp),
                                    formulation=ctl.formulation, near_path=ctl.near_path, q2_switch=_num(ctl.q2_switch),
                                    foot=make_foot_of(scenario.path),
                                    **make_redundancy(ctl, arm.n_joints, base=rb.base is not None))
    controller = make_controller(ctl, model, kinematic, sim)
    plant = make_plant(scenario.plant, arm, robot=rb, control=scenario.control)
    loop = ClosedLoop(plant=plant, controller=controller)
    if scenario.reference.s_d == "time-optimal":
        loop = with_time_optimal(scenario, loop)
    return scenario, loop, arm


def make_controller(ctl, model: AbstractArm, kinematic, sim) -> AbstractDynamicController:
    """[controller] law: the computed-torque law (37) or the adaptive law over the parameters in
    `adapt` (default: all of the model's) with Gamma = `gamma`."""
    common = dict(model=model, kinematic=kinematic, kd=device_array(ctl.kd, float),
                  singular_margin=_num(sim.singular_margin), limit_margin=_num(sim.limit_margin))
    if ctl.law == "computed":
        return DynamicController(**common)
    try:
        names = model.inertial_parameter_names()
    except NotImplementedError as exc:
        raise ScenarioError(None, "[controller] law", str(exc)) from None
    wanted = names if ctl.adapt is None else ctl.adapt
    unknown = [a for a in wanted if a not in names]
    if unknown:
        shown = ", ".join(names[:12]) + (f", ... ({len(names)} in all)" if len(names) > 12 else "")
        raise ScenarioError(None, "[controller] adapt", f"{unknown[0]!r} is not an inertial parameter of the model; "
                                                         f"valid: {shown}")
    if len(set(wanted)) != len(wanted):
        raise ScenarioError(None, "[controller] adapt", "names a parameter twice")
    gamma = per_joint(ctl.gamma, len(wanted), "[controller] gamma", what="adapted parameter")
    return AdaptiveController(**common, gamma=device_array(gamma, float),
                              adapted=[names.index(a) for a in wanted])


def start_arguments(scenario: Scenario) -> dict:
    """The keyword arguments of `simulation.initial_state` / `check_start` for this scenario."""
    ini = scenario.initial
    return dict(s0=ini.s0, u0=path_u0(scenario), offset=ini.offset, theta=ini.theta, dtheta=ini.dtheta,
                elbow=ini.elbow, seed=ini.seed)


def path_start(path) -> float:
    """The curve parameter where s = 0: [path] u0 of a parametric curve, the start of a bounded
    path, else 0."""
    if path.type == "parametric":
        return path.u0
    return 0.0


def path_u0(scenario: Scenario) -> float:
    """The curve parameter where s = 0."""
    return path_start(scenario.path)


def check_control(scenario: Scenario) -> None:
    """[control] period against the horizon, the output step and the controller's modes."""
    period, sim = scenario.control.period, scenario.simulation
    if period is None:
        noisy = [k for k in ("noise_theta", "noise_dtheta") if getattr(scenario.plant, k) is not None]
        if noisy:
            raise ScenarioError(None, f"[plant] {noisy[0]}", "measurement noise is drawn at each sample of a sampled "
                                                             "controller: set [control] period too")
        return
    if period > sim.t_end:
        raise ScenarioError(None, "[control] period", f"must not exceed t_end = {sim.t_end:g} s")
    ratio = sim.output_dt / period
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * max(ratio, 1.0):
        raise ScenarioError(None, "[control] period", f"output_dt = {sim.output_dt:g} s must be a multiple of it")
    if scenario.controller.formulation == "paper" and scenario.controller.near_path == "switch":
        raise ScenarioError(None, "[control] period", 'sampled control has no mode switch: use formulation = '
                                                       '"consistent" (or near_path = "stop")')


@_labelled
def build(scenario: Scenario, label: str | None = None) -> Built:
    """Raises ScenarioError (naming `label` and the key) for scenarios that cannot be simulated."""
    scenario, loop, arm = _assemble(scenario)
    sim = scenario.simulation
    check_control(scenario)
    u0 = path_u0(scenario)
    try:
        r0 = np.asarray(loop.frame.curve.position(jnp.asarray(u0)))
        if not np.all(np.isfinite(r0)):
            raise InitialStateError("path", f"r(u) is not finite at u0 = {u0:g}")
        state0 = initial_state(loop, **start_arguments(scenario))
    except InitialStateError as err:
        section, _, key = err.key.partition(".")
        raise ScenarioError(None, f"[{section}]" + (f" {key}" if key else ""), str(err)) from None
    if not all(np.all(np.isfinite(np.asarray(x))) for x in (*loop.plant.measure(state0.plant), state0.s, state0.u)):
        raise ScenarioError(None, "[initial]", "the initial state is not finite")
    return Built(scenario=scenario, loop=loop, state0=state0, arm=arm, solver=default_solver(),
                 stepsize_controller=default_stepsize_controller(rtol=sim.rtol, atol=sim.atol))
