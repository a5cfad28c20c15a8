"""A nonholonomic mobile manipulator: a differential-drive base of class (2,0) - two driven wheels
on one axle, rolling without slipping, no lateral slip - carrying a fixed-base arm (a `TreeArm`:
URDF, MJCF, DH table or bundled). The constraints are eliminated (Lagrange-d'Alembert), so the
model is an `AbstractArm` whose velocities are the auxiliary velocities eta = (wheel rates,
arm rates) and whose positions are the configuration q = (x, y, phi, psi_R, psi_L, theta); the
laws (36), (37) and the adaptive law act on eta unchanged (docs/mobile-manipulator.md).

    q' = G(q) eta,  A(q) G(q) = 0,
    M_r = G^T M G,  C_r(q, eta) v = G^T (M G' v + C(q, G eta) G v),  D_r = G^T D,  B_r = G^T B = I,

M, C, D of the unconstrained system: a kinematic tree (`TreeArm`) of a prismatic joint along x, one
along y, a revolute one about z (the base body), the two wheels on it, and the arm on a mount
frame of the base - so M by the composite-rigid-body algorithm and C, D by recursive
Newton-Euler, the same code as for a fixed arm."""

from __future__ import annotations

import math
from pathlib import Path
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._errors import PathfollowError
from ._arm import AbstractArm
from ._tree import TreeArm

#: the base's coordinates ahead of the joints in q (x, y, phi) and the wheels' count
BASE_COORDINATES = 3
WHEELS = 2
#: the base's observables, in the order `DifferentialDrive.observables` gives them
BASE_OBSERVABLES = ("x_base", "y_base", "phi_base", "v_base", "omega_base", "psi_R", "psi_L", "dpsi_R", "dpsi_L",
                    "constraint_residual", "lateral_slip")


class BaseError(PathfollowError, ValueError):
    """A mobile base that cannot be built; `key` names the [robot] key."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key


def _rotation(value, key: str) -> np.ndarray:
    """A 3 x 3 rotation from [roll, pitch, yaw] (URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll)) or a matrix."""
    R = np.asarray(value, dtype=float)
    if R.shape == (3,) and np.all(np.isfinite(R)):
        r, p, y = R
        cx, sx, cy, sy, cz, sz = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
        Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1.0]])
        Ry = np.array([[cy, 0, sy], [0, 1.0, 0], [-sy, 0, cy]])
        Rx = np.array([[1.0, 0, 0], [0, cx, -sx], [0, sx, cx]])
        return Rz @ Ry @ Rx
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise BaseError(key, "must be finite: [roll, pitch, yaw] (rad) or a 3 x 3 rotation matrix")
    if not (np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0):
        raise BaseError(key, "must be a rotation matrix (R^T R = I to 1e-6, det R = +1)")
    return R


def _inertia(value, key: str) -> np.ndarray:
    I = np.asarray(value, dtype=float)
    I = np.diag(I) if I.shape == (3,) else I
    if I.shape != (3, 3) or not np.all(np.isfinite(I)) or not np.allclose(I, I.T):
        raise BaseError(key, "must be 3 finite principal moments or a symmetric 3 x 3 matrix (kg m^2)")
    if np.linalg.eigvalsh(I).min() < 0:
        raise BaseError(key, "must be positive semi-definite")
    return I


def _positive(value, key: str) -> float:
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise BaseError(key, f"must be a finite number > 0, got {x!r}")
    return x


def _nonnegative(value, key: str) -> float:
    x = float(value)
    if not (math.isfinite(x) and x >= 0):
        raise BaseError(key, f"must be a finite number >= 0, got {x!r}")
    return x


class DifferentialDrive(AbstractArm):
    """A differential-drive base carrying an arm, the constraints eliminated.

    Positions (`n_coordinates` = 5 + n): q = (x, y, phi, psi_R, psi_L, theta_1..n) - the base
    frame's origin on the floor under the middle of the axle, its heading phi, the right and left
    wheel angles, the arm's joints. Velocities and torques (`n_joints` = 2 + n): eta = (psi_R',
    psi_L', theta'), tau = (the wheels' torques, the arm's). The wheels (radius `wheel_radius`,
    `track` apart, axis along the base's y, the right one at y = -track/2) give

        v = r (psi_R' + psi_L') / 2,  omega = r (psi_R' - psi_L') / track,
        x' = v cos phi,  y' = v sin phi,  phi' = omega                 (q' = G(q) eta),

    and A(q) q' = 0 collects the three constraints (no lateral slip, each wheel rolling). `tree` is
    the unconstrained system (x, y, phi, psi_R, psi_L, theta) as a `TreeArm`; `arm_joints` its last
    n joints' names (the arm's)."""

    #: the arm's joint limits (and the wheels' rate limits) stop a run (`simulation.ClosedLoop`)
    limited: ClassVar[bool] = True
    takes_payload: ClassVar[bool] = True

    tree: TreeArm
    wheel_radius: Float[Array, ""]
    track: Float[Array, ""]
    wheel_rate_limit: Float[Array, ""]
    arm_velocity_limits: Float[Array, " n"]
    speed_limit: Float[Array, ""] = eqx.field(default_factory=lambda: jnp.asarray(jnp.inf))
    yaw_rate_limit: Float[Array, ""] = eqx.field(default_factory=lambda: jnp.asarray(jnp.inf))
    #: |v'| and |omega'| limits of the base (None: none - then a run has no such stop condition)
    acceleration_limit: Float[Array, ""] | None = None
    yaw_acceleration_limit: Float[Array, ""] | None = None

    # -- sizes ----------------------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        return self.tree.n_joints - BASE_COORDINATES

    @property
    def n_coordinates(self) -> int:
        return self.tree.n_joints

    @property
    def n_arm(self) -> int:
        return self.tree.n_joints - BASE_COORDINATES - WHEELS

    # -- the constraints ------------------------------------------------------------------------

    def G(self, q) -> Float[Array, "m k"]:
        """q' = G(q) eta: the columns span the velocities the constraints allow."""
        phi = q[2]
        r, b = self.wheel_radius, self.track
        half = 0.5 * r
        base = jnp.stack([jnp.stack([half * jnp.cos(phi), half * jnp.cos(phi)]),
                          jnp.stack([half * jnp.sin(phi), half * jnp.sin(phi)]),
                          jnp.stack([r / b, -r / b])])
        top = jnp.concatenate([base, jnp.zeros((BASE_COORDINATES, self.n_arm), dtype=base.dtype)], 1)
        return jnp.concatenate([top, jnp.eye(self.n_joints, dtype=base.dtype)], 0)

    def constraint_matrix(self, q) -> Float[Array, "3 m"]:
        """A(q) with A(q) q' = 0: no lateral slip, the right and the left wheel rolling."""
        phi = q[2]
        c, s = jnp.cos(phi), jnp.sin(phi)
        r, half = self.wheel_radius, 0.5 * self.track
        z = jnp.zeros_like(c)
        rows = jnp.stack([jnp.stack([-s, c, z, z, z]), jnp.stack([c, s, half, -r, z]), jnp.stack([c, s, -half, z, -r])])
        return jnp.concatenate([rows, jnp.zeros((3, self.n_arm), dtype=rows.dtype)], 1)

    def configuration_rate(self, q, eta):
        """q' = G(q) eta."""
        return self.G(q) @ eta

    def advance(self, q, delta):
        """q moved by a velocity step `delta` (first order: q + G(q) delta)."""
        return q + self.G(q) @ delta

    def pullback(self, q, gradient):
        """G^T grad: a gradient in q as a velocity direction in eta (w' = grad w . G eta)."""
        return self.G(q).T @ gradient

    def _G_dot_times(self, q, eta, v):
        """G'(q, q') v along q' = G(q) eta."""
        return jax.jvp(lambda x: self.G(x) @ v, (q,), (self.G(q) @ eta,))[1]

    # -- kinematics -----------------------------------------------------------------------------

    def fk(self, q):
        return self.tree.fk(q)

    def tool_pose(self, q):
        return self.tree.tool_pose(q)

    def jacobian(self, q):
        """J G: the tool point's velocity per unit eta (3 x (2 + n))."""
        return self.tree.jacobian(q) @ self.G(q)

    def geometric_jacobian(self, q):
        return self.tree.geometric_jacobian(q) @ self.G(q)

    def body_poses(self, q):
        return self.tree.body_poses(q)

    def joint_limits(self):
        """(lower, upper) of q: the base's pose and the wheels unlimited, the arm's from its file."""
        return self.tree.lower, self.tree.upper

    @property
    def velocity_limits(self):
        """|eta| limits: the wheels' rate limit, the arm's joints' velocity limits."""
        w = jnp.broadcast_to(self.wheel_rate_limit, (WHEELS,))
        return jnp.concatenate([w, self.arm_velocity_limits])

    @property
    def home(self):
        return self.tree.home

    def base_velocity_margin(self, q, eta):
        """min(v_max - |v|, omega_max - |omega|) of the base: a run stops where it is negative
        (`velocity_limit`; +inf without limits)."""
        r = self.wheel_radius
        v, omega = 0.5 * r * (eta[0] + eta[1]), r * (eta[0] - eta[1]) / self.track
        return jnp.minimum(self.speed_limit - jnp.abs(v), self.yaw_rate_limit - jnp.abs(omega))

    @property
    def has_acceleration_limits(self) -> bool:
        """Whether the base has an acceleration limit (static: a stop condition of the run)."""
        return self.acceleration_limit is not None or self.yaw_acceleration_limit is not None

    def base_acceleration_margin(self, deta):
        """min(a_max - |v'|, alpha_max - |omega'|) of the base's accelerations v' = r (psi_R'' +
        psi_L'') / 2, omega' = r (psi_R'' - psi_L'') / track at eta' = `deta` (a run: the law's
        theta''_ref); +inf for a limit not given."""
        r = self.wheel_radius
        dv, domega = 0.5 * r * (deta[0] + deta[1]), r * (deta[0] - deta[1]) / self.track
        inf = jnp.asarray(jnp.inf, dtype=deta.dtype)
        a = inf if self.acceleration_limit is None else self.acceleration_limit - jnp.abs(dv)
        b = inf if self.yaw_acceleration_limit is None else self.yaw_acceleration_limit - jnp.abs(domega)
        return jnp.minimum(a, b)

    def velocity_weights(self):
        """Each input's velocity limit where it is finite, else 1: the minimum-norm eta of (36)
        spreads the motion over the wheels and the joints by their limits (a torso that moves at
        0.07 m/s is used little, wheels of 10 rad/s much)."""
        vmax = self.velocity_limits
        return jnp.where(jnp.isfinite(vmax), vmax, 1.0)

    def observables(self, q, eta) -> dict:
        """The base's signals: pose, forward speed v, yaw rate omega, wheel angles and rates,
        |A(q) q'| with q' = G(q) eta (the constraint residual) and the lateral slip
        -sin phi x' + cos phi y' (m/s, the base's velocity along its axle: A's first row). A plant
        that measures q' itself (`plants.WheeledMuJoCoPlant`) gives the last two from its own."""
        r = self.wheel_radius
        A_qdot = self.constraint_matrix(q) @ self.configuration_rate(q, eta)
        return dict(zip(BASE_OBSERVABLES, (
            q[0], q[1], q[2], 0.5 * r * (eta[0] + eta[1]), r * (eta[0] - eta[1]) / self.track, q[3], q[4],
            eta[0], eta[1], jnp.linalg.norm(A_qdot), A_qdot[0]), strict=True))

    # -- dynamics (Lagrange-d'Alembert) ---------------------------------------------------------

    def mass_matrix(self, q):
        """M_r = G^T M G."""
        G = self.G(q)
        return G.T @ self.tree.mass_matrix(q) @ G

    def coriolis_times(self, q, eta, v):
        """C_r(q, eta) v = G^T (M G' v + C(q, G eta) G v), G' along q' = G eta."""
        G = self.G(q)
        return G.T @ self.tree.reference_torque(q, G @ eta, G @ v, self._G_dot_times(q, eta, v)) - G.T @ self.tree.gravity(q)

    def coriolis(self, q, eta):
        """C_r(q, eta), its columns C_r e_k: M_r' = C_r + C_r^T (M_r' - 2 C_r is skew-symmetric)."""
        return jax.vmap(lambda e: self.coriolis_times(q, eta, e), out_axes=1)(jnp.eye(self.n_joints, dtype=eta.dtype))

    def gravity(self, q):
        """D_r = G^T D (zero on the base and the wheels: the floor is level)."""
        return self.G(q).T @ self.tree.gravity(q)

    def bias(self, q, eta):
        """C_r eta + D_r = G^T (M G' eta + C(q, q') q' + D), q' = G eta."""
        G = self.G(q)
        return G.T @ self.tree.reference_torque(q, G @ eta, G @ eta, self._G_dot_times(q, eta, eta))

    def reference_torque(self, q, eta, v, a, pi=None):
        """M_r a + C_r v + D_r = G^T (M (G a + G' v) + C(q, G eta) G v + D), linear in the tree's
        inertial parameters pi."""
        G = self.G(q)
        return G.T @ self.tree.reference_torque(q, G @ eta, G @ v, G @ a + self._G_dot_times(q, eta, v), pi)

    def forward_dynamics(self, q, eta, torque):
        return jnp.linalg.solve(self.mass_matrix(q), torque - self.bias(q, eta))

    # -- inertial parameters: the tree's (base, wheels, arm) --------------------------------------

    def inertial_parameter_names(self):
        return self.tree.inertial_parameter_names()

    def inertial_parameters(self):
        return self.tree.inertial_parameters()

    def with_inertial_parameters(self, pi):
        return eqx.tree_at(lambda m: m.tree, self, self.tree.with_inertial_parameters(pi))

    def with_platform(self, wheel_radius=None, track=None, base_mass=None) -> DifferentialDrive:
        """This mobile manipulator with another wheel radius, track or base mass (traceable: a
        sweep's numbers; the wheels' centres move with them)."""
        r = self.wheel_radius if wheel_radius is None else jnp.asarray(wheel_radius, dtype=float)
        b = self.track if track is None else jnp.asarray(track, dtype=float)
        tree = self.tree
        pos = tree.body_pos.at[3].set(jnp.stack([0.0 * r, -0.5 * b, r])).at[4].set(jnp.stack([0.0 * r, 0.5 * b, r]))
        mass = tree.mass if base_mass is None else tree.mass.at[2].set(jnp.asarray(base_mass, dtype=float))
        tree = eqx.tree_at(lambda t: (t.body_pos, t.mass), tree, (pos, mass))
        return eqx.tree_at(lambda m: (m.tree, m.wheel_radius, m.track), self, (tree, r, b))

    def with_payload(self, mass, com=(0.0, 0.0, 0.0)):
        return eqx.tree_at(lambda m: m.tree, self, self.tree.with_payload(mass, com))


def differential_drive(arm: TreeArm, *, wheel_radius, track, base_mass=0.0, base_inertia=(0.0, 0.0, 0.0),
                       base_com=(0.0, 0.0, 0.0), wheel_mass=0.0, wheel_inertia=(0.0, 0.0, 0.0), wheel_com=(0.0, 0.0, 0.0),
                       left_wheel_inertia=None, left_wheel_com=None,
                       mount_xyz=(0.0, 0.0, 0.0), mount_rpy=(0.0, 0.0, 0.0), start=(0.0, 0.0, 0.0),
                       wheel_rate_limit=math.inf, speed_limit=math.inf, yaw_rate_limit=math.inf, acceleration_limit=None,
                       yaw_acceleration_limit=None) -> DifferentialDrive:
    """`arm` on a differential-drive base. Lengths in m, masses in kg, inertias in kg m^2 about the
    body's centre of mass in its own axes (3 principal moments or a 3 x 3 matrix): the base body
    (`base_mass`, `base_inertia`, `base_com` in the base frame), each wheel (`wheel_mass`,
    `wheel_inertia`, its axle along y, centre of mass `wheel_com` from the wheel's centre - the right
    wheel's, the left one its mirror image in the base's x-z plane unless `left_wheel_inertia`,
    `left_wheel_com` give its own). The arm's base frame is at `mount_xyz`, turned by
    `mount_rpy` (roll, pitch, yaw, or a 3 x 3 matrix), in the base frame; `start` = (x, y, phi) is
    the base's pose in `home`; `wheel_rate_limit` (rad/s, > 0) bounds |psi'| of each wheel,
    `speed_limit` (m/s) |v| and `yaw_rate_limit` (rad/s) |omega| of the base (a run stops there);
    `acceleration_limit` (m/s^2) |v'| and `yaw_acceleration_limit` (rad/s^2) |omega'| of the
    base, on the accelerations the dynamic law commands (theta''_ref; None: none; a run stops
    there, `acceleration_limit`). Bad numbers raise `BaseError` naming the key."""
    if not isinstance(arm, TreeArm):
        raise BaseError("model", f"a mobile base carries an arm with a kinematic tree (a file, a DH table or a bundled "
                                 f"arm), not a {type(arm).__name__}")
    r = _positive(wheel_radius, "wheel_radius")
    b = _positive(track, "track")
    mb, mw = _nonnegative(base_mass, "base_mass"), _nonnegative(wheel_mass, "wheel_mass")
    Ib, Iw = _inertia(base_inertia, "base_inertia"), _inertia(wheel_inertia, "wheel_inertia")
    cb, cw = np.asarray(base_com, dtype=float), np.asarray(wheel_com, dtype=float)
    if cw.shape != (3,) or not np.all(np.isfinite(cw)):
        raise BaseError("wheel_com", "must be 3 finite numbers (m)")
    mirror = np.diag([1.0, -1.0, 1.0])
    Iw_left = mirror @ Iw @ mirror if left_wheel_inertia is None else _inertia(left_wheel_inertia, "wheel_inertia")
    cw_left = mirror @ cw if left_wheel_com is None else np.asarray(left_wheel_com, dtype=float)
    if cw_left.shape != (3,) or not np.all(np.isfinite(cw_left)):
        raise BaseError("wheel_com", "must be 3 finite numbers (m)")
    pm = np.asarray(mount_xyz, dtype=float)
    if cb.shape != (3,) or not np.all(np.isfinite(cb)):
        raise BaseError("base_com", "must be 3 finite numbers (m)")
    if pm.shape != (3,) or not np.all(np.isfinite(pm)):
        raise BaseError("mount", "xyz must be 3 finite numbers (m)")
    Rm = _rotation(mount_rpy, "mount")
    start = np.asarray(start, dtype=float)
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        raise BaseError("base_start", "must be 3 finite numbers: x, y (m), phi (rad)")
    limit = float(wheel_rate_limit)
    if not limit > 0:
        raise BaseError("wheel_rate_limit", f"must be > 0, got {limit!r}")
    for key, value in (("base_speed_limit", speed_limit), ("base_yaw_rate_limit", yaw_rate_limit),
                       ("base_accel_limit", acceleration_limit),
                       ("base_yaw_accel_limit", yaw_acceleration_limit)):
        if value is not None and not float(value) > 0:
            raise BaseError(key, f"must be > 0, got {float(value)!r}")
    n = arm.n_joints
    f = lambda x: np.asarray(x, dtype=float)  # noqa: E731
    eye, zero3 = np.eye(3), np.zeros(3)
    ex, ey, ez = eye
    base_pos = [zero3, zero3, zero3, np.array([0.0, -0.5 * b, r]), np.array([0.0, 0.5 * b, r])]
    base_rot = [eye] * 5
    arm_parents = [5 + p if p >= 0 else 2 for p in arm.parents]
    arm_pos = [pm + Rm @ f(arm.body_pos[i]) if arm.parents[i] < 0 else f(arm.body_pos[i]) for i in range(n)]
    arm_rot = [Rm @ f(arm.body_rot[i]) if arm.parents[i] < 0 else f(arm.body_rot[i]) for i in range(n)]
    cat = lambda head, tail: jnp.asarray(np.concatenate([np.asarray(head, dtype=float), f(tail)], 0))  # noqa: E731
    inf = np.full(5, np.inf)
    tree = TreeArm(
        joint_names=("base_x", "base_y", "base_yaw", "wheel_right", "wheel_left", *arm.joint_names),
        joint_types=("prismatic", "prismatic", "revolute", "revolute", "revolute", *arm.joint_types),
        parents=(-1, 0, 1, 2, 2, *arm_parents),
        body_names=("base_x", "base_y", "base", "wheel_right", "wheel_left", *arm.body_names),
        tool_body=arm.tool_body,
        body_pos=cat(base_pos, np.stack(arm_pos)),
        body_rot=cat(base_rot, np.stack(arm_rot)),
        joint_axis=cat([ex, ey, ez, ey, ey], arm.joint_axis),
        joint_anchor=cat([zero3] * 5, arm.joint_anchor),
        mass=cat([0.0, 0.0, mb, mw, mw], arm.mass),
        com=cat([zero3, zero3, cb, cw, cw_left], arm.com),
        inertia=cat([np.zeros((3, 3)), np.zeros((3, 3)), Ib, Iw, Iw_left], arm.inertia),
        armature=cat(np.zeros(5), arm.armature),
        tool_pos=arm.tool_pos, tool_rot=arm.tool_rot, tool_offset=arm.tool_offset,
        gravity_vector=arm.gravity_vector,
        lower=cat(-inf, arm.lower), upper=cat(inf, arm.upper),
        velocity_limits=cat(inf, arm.velocity_limits), effort_limits=cat(inf, arm.effort_limits),
        home=cat([*start, 0.0, 0.0], arm.home),
        damping=None if arm.damping is None else cat(np.zeros(5), arm.damping),
        source=None,
    )
    return DifferentialDrive(tree=tree, wheel_radius=jnp.asarray(r), track=jnp.asarray(b),
                             wheel_rate_limit=jnp.asarray(limit), arm_velocity_limits=jnp.asarray(f(arm.velocity_limits)),
                             speed_limit=jnp.asarray(float(speed_limit)), yaw_rate_limit=jnp.asarray(float(yaw_rate_limit)),
                             acceleration_limit=None if acceleration_limit is None else jnp.asarray(float(acceleration_limit)),
                             yaw_acceleration_limit=None if yaw_acceleration_limit is None
                             else jnp.asarray(float(yaw_acceleration_limit)))


# -- the platform from a URDF: its wheels and the links fixed to its root ------------------------------

def _rpy(text) -> np.ndarray:
    return _rotation([float(v) for v in (text or "0 0 0").split()], "mount")


def _xyz(text) -> np.ndarray:
    return np.array([float(v) for v in (text or "0 0 0").split()])


def platform_from_urdf(path, chain_joints) -> dict:
    """The differential drive of a URDF whose root link is on the floor (a base_footprint):
    `wheel_radius`, `track`, `wheel_mass`, `wheel_inertia`, `wheel_com` (the right wheel's; the left
    one's `left_wheel_inertia`, `left_wheel_com`) from its two wheels - the revolute or
    continuous joints off the arm's chain (`chain_joints`), attached to the root's rigid group, with
    their axes along the root's y, one each side (radius: the wheel link's collision cylinder,
    else the axle's height) - and `base_mass`, `base_inertia`, `base_com`: every link rigidly attached
    to the root (fixed joints, and the other joints off the chain locked at 0), composed in the root
    frame; `wheel_rate_limit` the wheels' velocity limits (the smaller; inf where none). A file
    without two such wheels is a BaseError naming wheel_radius."""
    from ._load import parse_xml

    root_el = parse_xml(Path(path), label=str(path))
    if root_el is None:
        raise BaseError("wheel_radius", f"{path}: not readable as URDF to find its wheels")
    links = {}
    for link in root_el.findall("link"):
        inertial = link.find("inertial")
        mass, com, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
        if inertial is not None:
            origin = inertial.find("origin")
            R = _rpy(None if origin is None else origin.get("rpy"))
            com = _xyz(None if origin is None else origin.get("xyz"))
            m = inertial.find("mass")
            mass = float(m.get("value", 0.0)) if m is not None else 0.0
            i = inertial.find("inertia")
            if i is not None:
                g = lambda k: float(i.get(k, 0.0))  # noqa: E731
                inertia = R @ np.array([[g("ixx"), g("ixy"), g("ixz")], [g("ixy"), g("iyy"), g("iyz")],
                                        [g("ixz"), g("iyz"), g("izz")]]) @ R.T
        radius = None
        for cyl in link.findall("collision/geometry/cylinder"):
            radius = float(cyl.get("radius"))
        links[link.get("name")] = (mass, com, inertia, radius)
    joints, rate = [], {}
    for j in root_el.findall("joint"):
        limit = j.find("limit")
        velocity = float(limit.get("velocity", "inf")) if limit is not None else math.inf
        rate[j.get("name")] = velocity if math.isfinite(velocity) and velocity > 0 else math.inf
        origin, axis = j.find("origin"), j.find("axis")
        joints.append((j.get("name"), j.get("type"), j.find("parent").get("link"), j.find("child").get("link"),
                       _xyz(None if origin is None else origin.get("xyz")), _rpy(None if origin is None else origin.get("rpy")),
                       _xyz("1 0 0" if axis is None else axis.get("xyz"))))
    children = {c for _, _, _, c, _, _, _ in joints}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise BaseError("wheel_radius", f"{path}: no single root link to put on wheels")
    chain = set(chain_joints)
    pose = {roots[0]: (np.eye(3), np.zeros(3))}
    wheels, frontier = [], [roots[0]]
    while frontier:  # the root's rigid group: everything but the chain's joints and the wheels' subtrees
        parent = frontier.pop()
        Rp, pp = pose[parent]
        for name, kind, par, child, xyz, R, axis in joints:
            if par != parent or name in chain:
                continue
            Rc, pc = Rp @ R, pp + Rp @ xyz
            a = Rc @ (axis / max(float(np.linalg.norm(axis)), 1e-300))
            if kind in ("revolute", "continuous") and abs(abs(a[1]) - 1.0) < 1e-6:
                wheels.append((name, child, Rc, pc, np.sign(a[1])))
                continue
            pose[child] = (Rc, pc)
            frontier.append(child)
    if len(wheels) != 2 or np.sign(wheels[0][3][1]) == np.sign(wheels[1][3][1]):
        raise BaseError("wheel_radius", f"{path} has no two wheels to read it from (revolute joints off the arm's chain, "
                                        "axes along the base's y, one each side): give wheel_radius and track")
    right, left = sorted(wheels, key=lambda w: w[3][1])
    radius = links[right[1]][3] if links[right[1]][3] is not None else float(right[3][2])
    track = float(left[3][1] - right[3][1])
    # the wheel's inertia in the base's axes (axle along y: a wheel whose axis is -y is the same body)
    m_w, c_w, I_w, _ = links[right[1]]
    I_w, c_w = right[2] @ I_w @ right[2].T, right[2] @ c_w
    _, c_l, I_l, _ = links[left[1]]
    I_l, c_l = left[2] @ I_l @ left[2].T, left[2] @ c_l
    parts = [(links[name][0], pose[name][1] + pose[name][0] @ links[name][1], pose[name][0] @ links[name][2] @ pose[name][0].T)
             for name in pose]
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass if mass > 0 else np.zeros(3)
    inertia = sum(I + m * (np.dot(c - com, c - com) * np.eye(3) - np.outer(c - com, c - com)) for m, c, I in parts)
    return dict(wheel_radius=float(radius), track=track, wheel_mass=float(m_w), wheel_inertia=I_w, wheel_com=c_w,
                left_wheel_inertia=I_l, left_wheel_com=c_l, wheel_rate_limit=min(rate[right[0]], rate[left[0]]),
                base_mass=float(mass), base_com=com, base_inertia=np.asarray(inertia))
