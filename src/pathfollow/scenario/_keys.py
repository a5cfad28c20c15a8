"""Every key of the scenario file in words: its type, default, unit and meaning, one entry per key
of `Scenario` (tests/test_design_contracts.py checks that the two agree); docs/reference/scenario-keys.md
is generated from it (`make docs`). Cells are Markdown; "—" is none."""

from __future__ import annotations

from typing import NamedTuple

from .._kinds import GRAVITY, PAPER_RTR
from .._limits import MAX_TOPP_GRID


class KeyDoc(NamedTuple):
    """One scenario key in words (Markdown)."""

    type: str
    default: str
    unit: str
    meaning: str


#: a mobile base's inertial numbers left out: those of the arm's URDF (its root's links, its wheels), else 0
URDF_OR_0 = "the arm's URDF's, or 0"

#: one entry per scenario key, `section.key` (or a top-level key), in the order of the file's sections
KEY_DOCS: dict[str, KeyDoc] = {
    "name": KeyDoc(
        'string',
        '`""`',
        '—',
        "the scenario's name; summary.json's `scenario` (the file's stem when empty)",
    ),
    "description": KeyDoc('string', '`""`', '—', 'free text, carried into scenario.toml'),
    "robot.model": KeyDoc(
        '`"rtr"` | `"urdf"` | `"mjcf"` | `"dh"` | `"panda"` | `"ur5"` | `"xarm7"` | `"tiago"`',
        '`"rtr"`',
        '—',
        "the arm: the paper's RTR (section 5), an arm from a URDF or MJCF file, a DH table, or a bundled arm (from "
        'example-robot-data: `pip install pathfollow[robots]`; `"tiago"`: its torso and arm, on its wheels with '
        '`base`)',
    ),
    "robot.variant": KeyDoc(
        '`"physical"` | `"paper"`',
        '`"physical"` (rtr)',
        '—',
        'rtr only: (41) corrected by the Lagrangian of the sticks, or exactly as printed',
    ),
    "robot.l2": KeyDoc(
        'number > 0',
        f'{PAPER_RTR["l2"]} (rtr)',
        'm',
        'rtr only: length of link 2 (the horizontal arm from the vertical axis to the elbow)',
    ),
    "robot.l3": KeyDoc('number > 0', f'{PAPER_RTR["l3"]} (rtr)', 'm', 'rtr only: length of link 3 (elbow to end-effector)'),
    "robot.m2": KeyDoc('number > 0', f'{PAPER_RTR["m2"]} (rtr)', 'kg', 'rtr only: mass of link 2 (homogeneous stick)'),
    "robot.m3": KeyDoc('number > 0', f'{PAPER_RTR["m3"]} (rtr)', 'kg', 'rtr only: mass of link 3 (homogeneous stick)'),
    "robot.g": KeyDoc(
        'number ≥ 0',
        f'{GRAVITY} (rtr, dh)',
        'm/s²',
        "rtr and dh: gravitational acceleration (along −z); URDF/MJCF arms use the file's (MuJoCo's default 9.81 "
        'along −z)',
    ),
    "robot.file": KeyDoc(
        'path',
        '— (required)',
        '—',
        "urdf, mjcf: the arm's file, relative to the scenario file; read by MuJoCo's compiler (meshes are not needed "
        'for dynamics)',
    ),
    "robot.end_effector": KeyDoc(
        'name',
        '— (required)',
        '—',
        "urdf, mjcf: the link/body (or MJCF site) whose frame carries the tool point; a joint's name (a URDF's "
        "`ee_fixed_joint`) means its child link (MJCF: the joint's body)",
    ),
    "robot.tool_offset": KeyDoc(
        '3 numbers',
        "[0, 0, 0] (bundled: the arm's documented tool point)",
        'm',
        "urdf, mjcf, bundled: the tool point in the end-effector's frame; dh: along the last DH frame's axes",
    ),
    "robot.tool_rotation": KeyDoc(
        '[roll, pitch, yaw] or 3×3 matrix',
        "none: the last frame's axes",
        'rad',
        "dh only: the tool's axes in the last DH frame, turned after `tool_offset`, R = Rz(yaw) Ry(pitch) Rx(roll) "
        "(URDF's rpy) or a rotation matrix whose columns are the axes (as `task.tool_rotation`); e.g. RTB's Panda: "
        "`tool_offset = [0, 0, 0.2104]`, `tool_rotation = [0, 0, -π/4]` is the bundled Panda's tool",
    ),
    "robot.balance_inertia": KeyDoc(
        'boolean',
        'false (urdf, mjcf)',
        '—',
        "urdf, mjcf: read the file with MuJoCo's compiler option `balanceinertia`, which makes every body's principal "
        "moments satisfy the triangle inequality A + B ≥ C (e.g. pybullet's xArm6 URDF); false: such a file is bad "
        "input naming this key. The MuJoCo plant and the 3-D view read the file the same way",
    ),
    "robot.locked": KeyDoc(
        'table joint = value',
        'every off-chain joint at 0',
        'rad, m',
        "urdf, mjcf: positions of the joints that are not on the chain from the base to the end effector (a gripper's "
        "fingers), locked with their links' inertia kept",
    ),
    "robot.base": KeyDoc(
        '`"differential-drive"`',
        'none: a fixed base',
        '—',
        "the arm on a wheeled base of class (2,0): two driven wheels on one axle, rolling without slipping, no lateral "
        "slip (docs/mobile-manipulator.md); the joints are then the two wheels and the arm's, `initial.theta` is "
        "(x, y, φ, ψ_R, ψ_L, θ). Any arm with a kinematic tree (a file, a DH table, a bundled arm), not the RTR",
    ),
    "robot.wheel_radius": KeyDoc('number > 0', "with `base`: the arm's URDF's wheels", 'm',
                                 "the driven wheels' radius r (a URDF's: the wheel's collision cylinder)"),
    "robot.track": KeyDoc('number > 0', "with `base`: the arm's URDF's wheels", 'm',
                          'the distance between the driven wheels'),
    "robot.base_mass": KeyDoc('number ≥ 0', URDF_OR_0, 'kg', "the base body's mass (with the arm's root link, which moves "
                              "with it)"),
    "robot.base_inertia": KeyDoc('3 principal moments or 3×3', URDF_OR_0, 'kg·m²', "the base body's inertia about its "
                                 "centre of mass, base axes"),
    "robot.base_com": KeyDoc('[x, y, z]', '[0, 0, 0] (from the URDF, as base_mass)', 'm',
                             "the base body's centre of mass in the base frame (origin on the floor under the middle "
                             "of the axle, x forward, z up)"),
    "robot.wheel_mass": KeyDoc('number ≥ 0', URDF_OR_0, 'kg', 'each driven wheel\'s mass'),
    "robot.wheel_inertia": KeyDoc('3 principal moments or 3×3', URDF_OR_0, 'kg·m²', "each wheel's inertia about its centre, "
                                  "its axle along y"),
    "robot.mount": KeyDoc('table `{xyz, rpy}`', 'at the base frame', 'm, rad', "the arm's base frame in the base "
                          "frame: at `xyz`, turned by `rpy` (R = Rz(yaw) Ry(pitch) Rx(roll)); finite"),
    "robot.base_start": KeyDoc('[x, y, φ]', '[0, 0, 0]', 'm, rad', "the base's pose in the home posture (the seed "
                               "of the start's inverse kinematics)"),
    "robot.base_speed_limit": KeyDoc('number > 0', 'none', 'm/s', "|v| of the base: a run stops at it "
                                     "(`velocity_limit`)"),
    "robot.base_yaw_rate_limit": KeyDoc('number > 0', 'none', 'rad/s', "|ω| of the base: a run stops at it "
                                        "(`velocity_limit`)"),
    "robot.wheel_rate_limit": KeyDoc('number > 0', 'none', 'rad/s', "|ψ̇| of each wheel: a run stops at it "
                                     "(`velocity_limit`)"),
    "robot.base_accel_limit": KeyDoc('number > 0', 'none', 'm/s²', "|v̇_ref| of the base, the forward "
                                            "acceleration the dynamic law commands (from θ̈_ref: r(ψ̈_R + ψ̈_L)/2): a "
                                            "run stops where it exceeds it (`acceleration_limit`)"),
    "robot.base_yaw_accel_limit": KeyDoc('number > 0', 'none', 'rad/s²', "|ω̇_ref| of the base, the yaw "
                                                "acceleration the dynamic law commands (r(ψ̈_R − ψ̈_L)/b): a run stops "
                                                "where it exceeds it (`acceleration_limit`)"),
    "robot.convention": KeyDoc(
        '`"standard"` | `"modified"`',
        '`"standard"` (dh)',
        '—',
        'dh: the DH convention of the table',
    ),
    "robot.joints": KeyDoc(
        'array of tables',
        '— (required)',
        '—',
        'dh: one row per joint, `type` (`"revolute"`/`"prismatic"`), `a` [m], `alpha` [rad], `d` [m], `theta` [rad], '
        "`limits` [lower, upper], and the link's `mass` [kg], `com` [m] and 3×3 `inertia` [kg m²] about its centre of "
        'mass',
    ),
    "path.type": KeyDoc(
        '`"helix"` | `"parametric"` | `"line"` | `"waypoints"` | `"segments"` | `"points"`',
        '`"helix"`',
        '—',
        "the path's kind (`geometry.Helix`, `ParametricCurve`, `Line`, `Waypoints`, `Segments`, `SmoothingSpline`)",
    ),
    "path.frame": KeyDoc(
        '`"frenet"` | `"rotation-minimizing"`',
        '`"frenet"` for helix and parametric, else `"rotation-minimizing"`',
        '—',
        'the adapted frame the offsets q2, q3 are measured in: Serret-Frenet (3)–(6) (does not exist where κ = 0) or '
        'the rotation-minimizing (parallel-transport) frame, which exists on every regular path',
    ),
    "path.normal": KeyDoc(
        '3 numbers',
        'world z, or world x where the path starts within ~8° of vertical',
        '—',
        'rotation-minimizing only: N1 at s = 0 is the component of this vector normal to T(0) (refused within ~6° of '
        'T)',
    ),
    "path.projection": KeyDoc(
        '`"orthogonal"` | `"free"`',
        '`"orthogonal"`',
        '—',
        'the foot point: the orthogonal projection (7) (q1 = 0; unique only inside the tube: a start outside it is '
        'refused, a run stops at `tube`) or free, moved by its own law with q1 an error too and no tube '
        '(docs/path-kinematics.md; not with `controller.formulation = "paper"`)',
    ),
    "path.projection_gain": KeyDoc(
        'number > 0',
        '1.0 with `projection = "free"`',
        '1/s',
        "free projection only: k_q in the foot point's law s' = s'_d − K_p[0] e_s + k_q q1",
    ),
    "path.start": KeyDoc('3 numbers', '— (required)', 'm', 'line, segments: where the path starts'),
    "path.end": KeyDoc('3 numbers', '— (required)', 'm', 'line: where it ends (L = |end − start|, u = s)'),
    "path.points": KeyDoc(
        'list of [x, y, z]',
        '— (required)',
        'm',
        'waypoints: the points a quintic (C⁴) interpolating spline passes through, at chord-length parameters',
    ),
    "path.closed": KeyDoc(
        'boolean',
        'false (waypoints)',
        '—',
        'waypoints: a periodic spline through the points and back to the first (at least 4 points)',
    ),
    "path.move": KeyDoc(
        'array of tables',
        '— (required)',
        '—',
        'segments: the program, `[[path.move]] kind = "line", to = [x, y, z]` or `kind = "arc", via = [...], to = '
        "[...]` (the circle through the move's start, via and to)",
    ),
    "path.blend": KeyDoc(
        'number ≥ 0',
        '0 (segments)',
        'm',
        'segments: each corner (and curvature jump) is cut this far along both moves and joined by a degree-9 '
        'polynomial that makes the path C⁴; a corner with blend 0 is an error',
    ),
    "path.file": KeyDoc(
        'path',
        '— (required)',
        '—',
        'points: a CSV file with a header naming x, y, z (other columns ignored), relative to the scenario file',
    ),
    "path.tolerance": KeyDoc(
        'number > 0',
        '1e-4 (points)',
        'm',
        'points: the quintic smoothing spline passes within this distance of every point',
    ),
    "path.radius": KeyDoc(
        'number > 0',
        '1.0 (helix)',
        'm',
        'helix radius a in r(s) = (a cos(s/c), a sin(s/c), b s/c), c = √(a² + b²); helix only',
    ),
    "path.rise": KeyDoc(
        'number',
        '1.0 (helix)',
        'm/rad',
        "helix rise b per radian of turn; helix only. The paper's (42) is a = b = 1 (κ = τ = ½)",
    ),
    "path.x": KeyDoc('expression in u', '— (required)', 'm', 'x(u) of a parametric path; parametric only'),
    "path.y": KeyDoc('expression in u', '— (required)', 'm', 'y(u); parametric only'),
    "path.z": KeyDoc('expression in u', '— (required)', 'm', 'z(u); parametric only'),
    "path.u0": KeyDoc('number', '0.0 (parametric)', 'unit of u', 'the curve parameter where s = 0; parametric only'),
    "reference.s_d": KeyDoc(
        '`"linear"` | `"quadratic"` | `"profile"` | `"time-optimal"` | expression in t',
        '`"linear"`',
        'm',
        'desired arc length s_d(t); on an open path a run stops (`path_end`) when s_d passes its end L, unless a '
        'profile or the time-optimal s_d brings it there. `"time-optimal"`: the fastest s_d from rest at `initial.s0` '
        'to rest at the end (or `s_end`) under the joint limits below, by TOPP-RA on the nominal joint path '
        '([time-optimal.md](../time-optimal.md))',
    ),
    "reference.rate": KeyDoc('number', '0.1 (linear)', 'm/s', "s_d = rate·t, the paper's (43); linear only"),
    "reference.c0": KeyDoc('number', '0.0 (quadratic)', 'm', 's_d = c0 + c1 t + c2 t²; quadratic only'),
    "reference.c1": KeyDoc('number', '0.1 (quadratic)', 'm/s', "see c0; the paper's (44) is (0, 0.1, −0.0001)"),
    "reference.c2": KeyDoc('number', '−0.0001 (quadratic)', 'm/s²', 'see c0'),
    "reference.v_max": KeyDoc(
        'number > 0',
        '— (required for a profile)',
        'm/s',
        'profile: the cruise speed of the trapezoidal profile from `initial.s0` to the end L of an open path, '
        'starting and ending at rest; time-optimal (optional): the bound on the path speed ṡ',
    ),
    "reference.a_max": KeyDoc(
        'number > 0',
        '— (required)',
        'm/s²',
        "profile: its acceleration and deceleration (the switching times are the solver's step points)",
    ),
    "reference.tolerance": KeyDoc(
        'number > 0',
        '1e-6 (profile, time-optimal)',
        'm',
        "profile: the run ends `completed` at the first step after the profile's end where |e_ξ| is below it",
    ),
    "reference.velocity_limit": KeyDoc(
        '`"model"` | `"none"` | number or list (one per joint), > 0',
        '`"model"` (time-optimal)',
        'rad/s or m/s',
        "time-optimal: |θ̇ᵢ| bound; `\"model\"` the arm file's (a URDF's velocity=), refused where a joint has none",
    ),
    "reference.acceleration_limit": KeyDoc(
        'number or list (one per joint), > 0',
        '— (none)',
        'rad/s² or m/s²',
        'time-optimal: |θ̈ᵢ| bound (no file gives one)',
    ),
    "reference.torque_limit": KeyDoc(
        '`"model"` | `"none"` | number or list (one per joint), > 0',
        '`"model"` (time-optimal)',
        'N·m or N',
        "time-optimal: |uᵢ| bound on M θ̈ + C θ̇ + D of the controller's model; `\"model\"` the arm file's effort "
        'limits, refused where a joint has none; the plan needs acceleration or torque limits',
    ),
    "reference.safety": KeyDoc(
        'number in (0, 1]',
        '0.95 (time-optimal)',
        '—',
        'time-optimal: every limit (and v_max) is multiplied by it before planning: room for the grid, the '
        'transient and model error',
    ),
    "reference.grid": KeyDoc(
        f'integer in [10, {MAX_TOPP_GRID}]',
        '400 (time-optimal)',
        '—',
        "time-optimal: TOPP-RA's grid points, equally spaced in s; each grid time is a step point of the solver",
    ),
    "reference.s_end": KeyDoc(
        'number > initial.s0',
        'the path\'s end (time-optimal)',
        'm',
        'time-optimal: the arc length where the motion ends at rest; required on a path with no end (helix, '
        'parametric); a closed path is refused',
    ),
    "reference.q2d": KeyDoc('number', '0.0', 'm', 'desired offset q2d along N1 (Frenet: N)'),
    "reference.q3d": KeyDoc('number', '0.0', 'm', 'desired offset q3d along N2 (Frenet: B)'),
    "task.orientation": KeyDoc(
        '`"free"` | `"path"`',
        '`"free"`',
        '—',
        '`"path"`: also hold the tool\'s rotation at R_d = Q R_t relative to the path frame Q = [T N1 N2] at the foot '
        'point (arms with ≥ 6 joints; a 6-D task); the error e_R = log(R R_dᵀ)^∨ decays as exp(−k_o t)',
    ),
    "task.tool_rotation": KeyDoc(
        '3 numbers (roll, pitch, yaw) or a 3×3 matrix',
        '[0, 0, 0] (path)',
        'rad',
        "R_t = Rz(yaw) Ry(pitch) Rx(roll) about T, N1, N2 (URDF's convention), or the matrix whose columns are the "
        "tool's axes in (T, N1, N2)",
    ),
    "plant.engine": KeyDoc(
        '`"jax"` | `"mujoco"`',
        '`"jax"`',
        '—',
        'what simulates the arm: its own equations of motion in JAX (`plants.RigidBodyPlant`), or its file in MuJoCo '
        '(`plants.MuJoCoPlant`; needs `control.period`; rtr (physical variant), urdf, mjcf and bundled arms; not in '
        'sweeps)',
    ),
    "plant.timestep": KeyDoc(
        'number > 0 dividing `control.period`',
        'period / `control.substeps` (mujoco)',
        's',
        "mujoco only: MuJoCo's step",
    ),
    "plant.integrator": KeyDoc(
        '`"RK4"` | `"Euler"` | `"implicit"` | `"implicitfast"`',
        '`"RK4"` (mujoco)',
        '—',
        "mujoco only: MuJoCo's integrator",
    ),
    "plant.torque_limit": KeyDoc(
        'number or one number > 0 per joint, or `"model"`',
        'none',
        'N·m, N',
        'the plant receives the commanded torque clipped to ±limit (`"model"`: the arm file\'s effort limits); '
        "trajectory.csv's `u` columns are what it received, `saturated1..n` flag the clipping",
    ),
    "plant.payload": KeyDoc(
        'table `{mass, com}`',
        'none',
        'kg, m',
        "a point mass on the tool (at `com` in the tool frame) that the plant's arm carries and the controller's "
        'model does not (file, DH and bundled arms)',
    ),
    "plant.mass_scale": KeyDoc(
        'number or one number > 0 per joint',
        'none',
        '—',
        "the plant's link masses and inertias times this (the RTR: entries 2 and 3 scale m2, m3); the controller's "
        'model keeps the nominal ones',
    ),
    "plant.damping": KeyDoc(
        '`"model"` | number or one number ≥ 0 per joint',
        'none',
        'N·m·s/rad, N·s/m',
        'JAX plant: viscous joint friction −damping·θ̇ added to the received torque (`"model"`: the arm file\'s joint '
        "damping, `TreeArm.damping`); a force the controller's model does not have. MuJoCo always simulates the "
        'file\'s damping and friction loss (an error with `engine = "mujoco"`)',
    ),
    "plant.noise_theta": KeyDoc(
        'number or one number ≥ 0 per joint',
        'none',
        'rad, m',
        'standard deviation of Gaussian noise on the measured joint positions, drawn anew at every control sample '
        '(needs `control.period`; `plants.NoisyMeasurement`)',
    ),
    "plant.noise_dtheta": KeyDoc(
        'number or one number ≥ 0 per joint',
        'none',
        'rad/s, m/s',
        'the same on the measured joint velocities',
    ),
    "plant.seed": KeyDoc(
        'integer ≥ 0',
        '0',
        '—',
        "the noise's seed (sample k draws from fold_in(key(seed), k): a run is reproducible)",
    ),
    "control.period": KeyDoc(
        'number > 0, ≤ t_end',
        'none (continuous)',
        's',
        'sampled control: the controller is evaluated every period and its torque held (zero-order hold); '
        "`simulation.output_dt` must be a multiple of it; the paper's mode switch is not available; sweeps run it "
        'batched',
    ),
    "control.substeps": KeyDoc(
        'integer ≥ 1',
        '10',
        '—',
        "RK4 steps per control period that integrate the plant, the foot point and the frame's state under the held "
        'torque (`simulation.simulate_sampled`)',
    ),
    "controller.formulation": KeyDoc(
        '`"consistent"` | `"paper"`',
        '`"consistent"`',
        '—',
        "law (36) with P̄ (regular on the path) or with the paper's P, R",
    ),
    "controller.kp": KeyDoc('number or 3 numbers > 0', '0.05 (each)', '1/s', 'K_p for (s, q2, q3)'),
    "controller.kd": KeyDoc(
        'number or one number > 0 per joint',
        "the RTR: 50.0 (each); an arm from a file: about 10/s times the diagonal of M at its home posture, "
        "each to two digits (`control.damping_gains`), written in the resolved scenario.toml",
        'N·m·s/rad, N·s/m',
        "K_d of (37), one per joint; against the arm's inertia it sets how fast the velocity errors decay "
        "(K_d,i / M_ii): a large K_d on a light wrist makes the loop stiff (a max_steps stop says so)",
    ),
    "controller.q2_switch": KeyDoc(
        'number > 0',
        '1e-3',
        'm',
        "paper's form only: below |q2| = q2_switch hand over or stop",
    ),
    "controller.near_path": KeyDoc(
        '`"switch"` | `"stop"`',
        '`"switch"`',
        '—',
        "paper's form only: near the path switch to the consistent form, or stop (`paper_singular`)",
    ),
    "controller.model_variant": KeyDoc(
        '`"physical"` | `"paper"` | unset',
        'unset (= `robot.variant`)',
        '—',
        "rtr only: the RTR variant of the controller's model of M, C, D; different from `robot.variant` is a model "
        'error',
    ),
    "controller.nullspace": KeyDoc(
        '`"joint-limits"` | `"posture"` | `"manipulability"` | `"arm-manipulability"` | `"heading"` | `"none"`',
        '`"joint-limits"` for n > 3',
        '—',
        'arms with n > 3 joints: the secondary objective z moved in the null space of the task, θ̇_ref = A⁺v + (I − '
        "A⁺A)z (away from the joint limits, towards the home posture, up Yoshikawa's manipulability, or none: "
        'minimum-norm joint velocities); a mobile base also: up the arm\'s own manipulability (the wheels\' columns '
        'of J G left out), or its heading along the path\'s tangent at the foot point (docs/mobile-manipulator.md)',
    ),
    "controller.nullspace_gain": KeyDoc('number > 0', '1.0', '1/s', 'gain of z'),
    "controller.damping": KeyDoc(
        'number ≥ 0',
        '1e-2',
        '—',
        'λ_max of the damped pseudo-inverse A⁺ = Aᵀ(AAᵀ + λ²I)⁻¹, λ² = λ_max²(1 − (σ_min/threshold)²)² below the '
        'threshold, 0 above',
    ),
    "controller.damping_threshold": KeyDoc(
        'number > 0',
        '1e-2',
        '—',
        'the smallest singular value of A = P̄J below which the inverse is damped',
    ),
    "controller.ko": KeyDoc(
        'number > 0',
        '1.0',
        '1/s',
        'with `task.orientation = "path"`: the rate k_o at which the orientation error decays',
    ),
    "controller.law": KeyDoc(
        '`"computed"` | `"adaptive"`',
        '`"computed"`',
        '—',
        "the dynamic law: the computed torque (37) with the model's M, C, D, or the Slotine–Li adaptive law u = Y π̂ "
        '− K_d ė, π̂̇ = −Γ Yᵀ ė (see "The adaptive law")',
    ),
    "controller.gamma": KeyDoc(
        'number or one number > 0 per adapted parameter',
        '1.0 (each)',
        "(unit of π)² / (N·m·s) per joint's units",
        "adaptive only: Γ's diagonal, the estimate's adaptation rates",
    ),
    "controller.adapt": KeyDoc(
        "list of the model's parameter names",
        'all',
        '—',
        'adaptive only: which inertial parameters are estimated (RTR: `m2`, `m3`; a `TreeArm`: `<body>.m`, `.mx`, '
        "`.my`, `.mz`, `.Ixx`, `.Iyy`, `.Izz`, `.Ixy`, `.Ixz`, `.Iyz`); the others are taken as the model's",
    ),
    "initial.s0": KeyDoc(
        'number',
        '0.0',
        'm',
        "arc length of the start's foot point (for a `theta` start, the centre of the projection search)",
    ),
    "initial.offset": KeyDoc(
        '2 numbers',
        '[0.1, 0.1] when `theta` is absent',
        'm',
        'start at r(s0) + q2 N1(s0) + q3 N2(s0), arm placed by inverse kinematics; not with `theta`',
    ),
    "initial.theta": KeyDoc(
        'one number per joint',
        '—',
        'rad, m',
        'start at these joint positions (for the RTR θ1, θ3 in rad, θ2 in m); not with `offset`',
    ),
    "initial.dtheta": KeyDoc('one number per joint', 'zeros', 'rad/s, m/s', 'initial joint velocities'),
    "initial.elbow": KeyDoc(
        '`"up"` | `"down"`',
        '`"up"`',
        '—',
        "RTR's closed-form inverse-kinematics branch for an offset start: θ3 ∈ (0, π) or (−π, 0)",
    ),
    "initial.seed": KeyDoc(
        'one number per joint',
        "the arm's home posture (zeros if it has none)",
        'rad, m',
        'where damped least squares starts to place the arm for an offset start (arms without a closed-form inverse '
        'kinematics, or with a seed given)',
    ),
    "simulation.t_end": KeyDoc('number > 0', '300.0', 's', 'horizon'),
    "simulation.output_dt": KeyDoc(
        'number > 0, ≤ t_end',
        '0.1',
        's',
        'output step (rows at 0, dt, 2 dt, … and t_end; at most 10⁷ rows)',
    ),
    "simulation.rtol": KeyDoc('number in (0, 1)', '1e-10', '—', 'relative tolerance of the step-size controller'),
    "simulation.atol": KeyDoc('number > 0', '1e-10', '—', 'absolute tolerance of the step-size controller'),
    "simulation.singular_margin": KeyDoc(
        'number in [0, 1)',
        '1e-2',
        '—',
        "stop (`singular`) when the model's singularity margin falls below it (RTR: min(|sin θ3|, |l3 cos θ3 + "
        'l2|/(l2 + l3)); other arms: σ_min(J)/σ_max(J) of the position Jacobian)',
    ),
    "simulation.tube": KeyDoc(
        'number in (0, 1)',
        '0.9',
        '—',
        'stop (`tube`) when the tube measure κ|(q2, q3)| reaches it (the orthogonal projection only)',
    ),
    "simulation.kappa_min": KeyDoc(
        'number ≥ 0',
        '1e-6',
        '1/m',
        'stop (`curvature`) where κ < kappa_min; the Frenet frame does not exist at κ = 0',
    ),
    "simulation.limit_margin": KeyDoc(
        'number ≥ 0',
        '1e-3',
        'rad, m',
        'arms with joint limits: stop (`joint_limit`) when a joint comes this near its limit',
    ),
    "simulation.max_steps": KeyDoc(
        'integer in (0, 10⁸]',
        '100000',
        '—',
        'most ODE steps before the run stops (`max_steps`)',
    ),
}
