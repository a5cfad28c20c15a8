"""A mobile manipulator in MuJoCo: the differential drive (`robots.DifferentialDrive`) with its
constraints *not* imposed - the base on a free joint, two cylinder wheels in frictional contact
with a floor plane, two frictionless caster spheres that keep it level - and the arm's tree on
it. The controller is unchanged: it reads q = (x, y, phi, psi_R, psi_L, theta) and
eta = (psi_R', psi_L', theta') back from MuJoCo's state, and its torques are the wheels' and the
joints' joint forces. Whatever MuJoCo's contact model lets the base do beyond the ideal
constraints A(q) q' = 0 shows as `lateral_slip` (the base's velocity along its axle) and
`constraint_residual` = |A(q) q'| with q' MuJoCo's own (docs/mobile-manipulator.md, "MuJoCo").

The MJCF is written from the model's numbers (`wheeled_mjcf`): the base body (the tree's body 2:
mass, centre of mass, inertia), the wheels (bodies 3, 4: placement, axis, inertia; a cylinder of
the wheel radius), the arm's bodies (placement, joint axis and anchor, armature, limits, mass,
centre of mass, inertia) exactly as `TreeArm` holds them - so for an arm read from a file, what
MuJoCo simulates is pathfollow's reading of it (checked against MuJoCo's and Pinocchio's readings
of the files in tests/test_trees.py), and MuJoCo adds the contacts, the base's pitch and roll on
them and its own integrator."""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..robots import ArmFileError
from ._mujoco import _integrator, _mujoco, host_simulator, mujoco_steps
from ._plant import AbstractPlant

#: the floor's and the wheels' friction (sliding, torsional, rolling): high enough not to slip
WHEEL_FRICTION = (2.0, 0.0, 0.0)
#: the casters' radius in wheel radii, and their distance ahead of / behind the axle in tracks
CASTER_RADIUS = 0.3
CASTER_REACH = 0.5
#: the wheels' width in wheel radii
WHEEL_WIDTH = 0.3
#: the wheels' shapes: a rounded tyre (an ellipsoid of revolution of the wheel's radius, flat
#: along the axle: one contact point) or a flat tread (a cylinder: it touches the floor at its two
#: rims, whose friction scrubs the base's turning - a wide wheel's torque the ideal model lacks)
TYRES = ("ellipsoid", "cylinder")


class WheeledState(eqx.Module):
    """The plant's state: q, eta as the controller reads them, and the base's own velocity
    (x', y', phi') as MuJoCo has it (with ideal constraints G(q) eta's first three rows)."""

    theta: Float[Array, " m"]
    dtheta: Float[Array, " k"]
    base_rate: Float[Array, "3"]


def _f(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(np.asarray(x, dtype=float)))


def _quat(R) -> np.ndarray:
    q = np.zeros(4)
    _mujoco().mju_mat2Quat(q, np.asarray(R, dtype=float).ravel())
    return q


def _inertial(mass, com, inertia) -> str:
    I = np.asarray(inertia, dtype=float)
    full = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    return f'<inertial pos="{_f(com)}" mass="{float(mass):.17g}" fullinertia="{_f(full)}"/>'


def wheeled_mjcf(drive, *, friction=WHEEL_FRICTION, tyre: str = "ellipsoid") -> str:
    """The MJCF text of a `DifferentialDrive` on a floor plane (z = 0, gravity the tree's): the
    base body `base` on a free joint `base_free` (its frame: the base frame, on the floor under the
    middle of the axle), the wheels `wheel_right`, `wheel_left` (hinges, cylinders of the wheel
    radius in contact with the floor, sliding friction `friction[0]`), two frictionless caster
    spheres ahead of and behind the axle, the arm's bodies and joints as the tree holds them."""
    tree = drive.tree
    r, b = float(drive.wheel_radius), float(drive.track)
    n = tree.n_joints
    children = {i: [] for i in range(-1, n)}
    for i, p in enumerate(tree.parents):
        children[p].append(i)
    rc, reach = CASTER_RADIUS * r, CASTER_REACH * b
    if tyre not in TYRES:
        raise ValueError(f"tyre must be one of {', '.join(TYRES)}, got {tyre!r}")
    half = 0.5 * WHEEL_WIDTH * r
    size_2 = f"{half:.17g}" if tyre == "cylinder" else f"{r:.17g} {half:.17g}"
    wheel_quat = _quat(np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]))  # the cylinder's axis (z) along y

    def body(i: int, indent: str) -> list[str]:
        name = tree.body_names[i]
        lines = [f'{indent}<body name="{name}" pos="{_f(tree.body_pos[i])}" quat="{_f(_quat(tree.body_rot[i]))}">']
        lo, hi = float(tree.lower[i]), float(tree.upper[i])
        limited = math.isfinite(lo) and math.isfinite(hi)
        kind = "hinge" if tree.joint_types[i] == "revolute" else "slide"
        extra = f' limited="true" range="{lo:.17g} {hi:.17g}"' if limited else ' limited="false"'
        lines.append(f'{indent}  <joint name="{tree.joint_names[i]}" type="{kind}" axis="{_f(tree.joint_axis[i])}" '
                     f'pos="{_f(tree.joint_anchor[i])}" armature="{float(tree.armature[i]):.17g}"{extra}/>')
        lines.append(f"{indent}  {_inertial(tree.mass[i], tree.com[i], tree.inertia[i])}")
        if i in (3, 4):
            lines.append(f'{indent}  <geom name="{name}_tyre" type="{tyre}" size="{r:.17g} {size_2}" '
                         f'quat="{_f(wheel_quat)}" friction="{_f(friction)}" condim="3"/>')
        for c in children[i]:
            lines += body(c, indent + "  ")
        lines.append(f"{indent}</body>")
        return lines

    base = ['    <body name="base" pos="0 0 0">', '      <freejoint name="base_free"/>',
            f"      {_inertial(tree.mass[2], tree.com[2], tree.inertia[2])}"]
    for k, x in (("front", reach), ("back", -reach)):
        base.append(f'      <geom name="caster_{k}" type="sphere" size="{rc:.17g}" pos="{x:.17g} 0 {rc:.17g}" '
                    'condim="1" friction="0 0 0"/>')
    for c in children[2]:
        base += body(c, "      ")
    base.append("    </body>")
    g = np.asarray(tree.gravity_vector, dtype=float)
    return "\n".join([
        '<mujoco model="pathfollow-differential-drive">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="false"/>',
        f'  <option gravity="{_f(g)}" cone="elliptic"/>',
        '  <default><geom contype="1" conaffinity="1" density="0"/></default>',
        "  <worldbody>",
        # a contact takes the larger condim and friction of its geoms: the floor's are the least, so
        # the casters (condim 1) slide on it without friction and the wheels (condim 3) grip
        '    <geom name="floor" type="plane" size="0 0 1" friction="0 0 0" condim="1"/>',
        *base,
        "  </worldbody>",
        "</mujoco>"])


class WheeledMuJoCoPlant(AbstractPlant):
    """A `robots.DifferentialDrive` simulated by MuJoCo with its wheels in contact with a floor
    (`wheeled_mjcf`; the module's docstring). `xml` is the model's MJCF, `wheel_radius`, `track`
    the platform's (for the ideal base rate of `init`), `joint_names` the wheels' and the arm's
    joints (the order of eta). Timestep,
    integrator and torque limit as `MuJoCoPlant`'s. State: `WheeledState`; MuJoCo integrates it
    itself - run the loop with `simulation.simulate_mujoco`."""

    xml: str = eqx.field(static=True)
    joint_names: tuple[str, ...] = eqx.field(static=True)
    wheel_radius: Float[Array, ""]
    track: Float[Array, ""]
    timestep: float | None = eqx.field(static=True, default=None)
    integrator: str = eqx.field(static=True, default="RK4")
    torque_limit: Float[Array, " n"] | None = None

    def __check_init__(self):
        _integrator(self.integrator)
        if self.timestep is not None and not (math.isfinite(self.timestep) and self.timestep > 0):
            raise ValueError(f"timestep must be > 0 s, got {self.timestep!r}")

    @classmethod
    def of_drive(cls, drive, **kwargs) -> WheeledMuJoCoPlant:
        """The plant of a `DifferentialDrive` (with its model errors: payload, base numbers)."""
        return cls(xml=wheeled_mjcf(drive), joint_names=tuple(drive.tree.joint_names[3:]),
                   wheel_radius=jnp.asarray(float(drive.wheel_radius)), track=jnp.asarray(float(drive.track)), **kwargs)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def init(self, theta, dtheta) -> WheeledState:
        phi, r = theta[2], self.wheel_radius
        v, omega = 0.5 * r * (dtheta[0] + dtheta[1]), r * (dtheta[0] - dtheta[1]) / self.track
        return WheeledState(theta=theta, dtheta=dtheta, base_rate=jnp.stack([v * jnp.cos(phi), v * jnp.sin(phi), omega]))

    def measure(self, state: WheeledState):
        return state.theta, state.dtheta

    def actuate(self, torque):
        if self.torque_limit is None:
            return torque
        return jnp.clip(torque, -self.torque_limit, self.torque_limit)

    def observables(self, state: WheeledState) -> dict:
        """The base's motion as MuJoCo has it: `lateral_slip` = -sin phi x' + cos phi y' (m/s) and
        `constraint_residual` = |A(q) q'| with MuJoCo's q' (the wheels' rolling included)."""
        q, eta, (dx, dy, dphi) = state.theta, state.dtheta, state.base_rate
        c, s = jnp.cos(q[2]), jnp.sin(q[2])
        r, half = self.wheel_radius, 0.5 * self.track
        forward = c * dx + s * dy
        A_qdot = jnp.stack([-s * dx + c * dy, forward + half * dphi - r * eta[0], forward - half * dphi - r * eta[1]])
        return {"lateral_slip": A_qdot[0], "constraint_residual": jnp.linalg.norm(A_qdot)}

    def vector_field(self, t, state, torque):
        raise NotImplementedError("WheeledMuJoCoPlant is integrated by MuJoCo itself (mj_step), it has no vector field: "
                                  "run the loop with simulation.simulate_mujoco")

    # -- MuJoCo (host) ----------------------------------------------------------------------------
    def compile(self):
        mujoco = _mujoco()
        try:
            model = mujoco.MjModel.from_xml_string(self.xml)
        except Exception as exc:
            text = " ".join(str(exc).split()).removeprefix("Error: ")
            raise ArmFileError("the mobile base in MuJoCo", "model",
                               f"MuJoCo cannot simulate the bodies [robot] gives (a body's inertia, its mass): {text}") from None
        model.opt.integrator = _integrator(self.integrator)
        return model

    def simulator(self, timestep: float) -> WheeledSimulator:
        return WheeledSimulator(self, self.compile(), self.timestep or timestep)

    def steps(self, dt: float, substeps: int = 1) -> int:
        return mujoco_steps(self.timestep, dt, substeps)

    def step(self, t, state: WheeledState, torque, dt, substeps: int = 1) -> WheeledState:
        """The state after `dt` with `torque` held, by mj_step (on the host, as `MuJoCoPlant.step`)."""
        sim, n = host_simulator(self, state, torque, dt, substeps)
        sim.hold(np.asarray(torque), n)
        return jax.tree.map(jnp.asarray, sim.state())


class WheeledSimulator:
    """MuJoCo's model and data for one run of a `WheeledMuJoCoPlant`: reset to (q, eta) - the
    base on the floor at (x, y, phi) moving with G(q) eta -, hold a torque, read (q, eta) back:
    x, y the base frame's origin, phi its heading (continued across +-pi), the wheels' and the
    arm's joint angles and rates."""

    def __init__(self, plant: WheeledMuJoCoPlant, model, timestep: float):
        mujoco = _mujoco()
        self.model, self.timestep = model, float(timestep)
        model.opt.timestep = self.timestep
        self.data = mujoco.MjData(model)
        self.r, self.b = float(plant.wheel_radius), float(plant.track)
        joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in plant.joint_names]
        free = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "base_free")
        self.free_q, self.free_v = int(model.jnt_qposadr[free]), int(model.jnt_dofadr[free])
        self.qpos = np.array([model.jnt_qposadr[j] for j in joints])
        self.dof = np.array([model.jnt_dofadr[j] for j in joints])
        self.phi = 0.0
        self._bad = int(mujoco.mjtWarning.mjWARN_BADQACC)

    def reset(self, q, eta) -> None:
        mujoco = _mujoco()
        q, eta = np.asarray(q, dtype=float), np.asarray(eta, dtype=float)
        mujoco.mj_resetData(self.model, self.data)
        x, y, phi = q[:3]
        self.phi = float(phi)
        self.data.qpos[self.free_q:self.free_q + 7] = [x, y, 0.0, math.cos(phi / 2), 0.0, 0.0, math.sin(phi / 2)]
        v, omega = 0.5 * self.r * (eta[0] + eta[1]), self.r * (eta[0] - eta[1]) / self.b
        self.data.qvel[self.free_v:self.free_v + 6] = [v * math.cos(phi), v * math.sin(phi), 0.0, 0.0, 0.0, omega]
        self.data.qpos[self.qpos] = q[3:]
        self.data.qvel[self.dof] = eta
        mujoco.mj_forward(self.model, self.data)

    def _base(self) -> tuple[float, float, float, np.ndarray]:
        """(x, y, phi, (x', y', phi')) of the base frame."""
        qpos, qvel = self.data.qpos, self.data.qvel
        w, a, b_, c = qpos[self.free_q + 3:self.free_q + 7]
        yaw = math.atan2(2.0 * (w * c + a * b_), 1.0 - 2.0 * (b_ * b_ + c * c))
        phi = self.phi + math.remainder(yaw - self.phi, 2.0 * math.pi)
        R = np.zeros(9)
        _mujoco().mju_quat2Mat(R, qpos[self.free_q + 3:self.free_q + 7])
        omega_world = R.reshape(3, 3) @ qvel[self.free_v + 3:self.free_v + 6]  # the free joint's is in the body frame
        lin = qvel[self.free_v:self.free_v + 3]
        return float(qpos[self.free_q]), float(qpos[self.free_q + 1]), phi, np.array([lin[0], lin[1], omega_world[2]])

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        x, y, phi, _ = self._base()
        self.phi = phi
        return np.concatenate([[x, y, phi], self.data.qpos[self.qpos]]), self.data.qvel[self.dof].copy()

    def state(self):
        """The plant's state now (`WheeledState` of NumPy arrays)."""
        q, eta = self.read()
        return WheeledState(theta=q, dtheta=eta, base_rate=self._base()[3])

    def hold(self, torque, steps: int) -> tuple[np.ndarray, np.ndarray, bool]:
        """`torque` (the wheels', the joints') as joint forces over `steps` mj_steps: (q, eta) at
        the start and after each step, and whether MuJoCo stayed finite."""
        mujoco = _mujoco()
        self.data.qfrc_applied[:] = 0.0
        self.data.qfrc_applied[self.dof] = torque
        warned = self.data.warning[self._bad].number
        qs, etas = [], []
        q, eta = self.read()
        qs.append(q), etas.append(eta)
        for _ in range(steps):
            mujoco.mj_step(self.model, self.data)
            q, eta = self.read()
            qs.append(q), etas.append(eta)
        qs, etas = np.stack(qs), np.stack(etas)
        ok = self.data.warning[self._bad].number == warned and np.all(np.isfinite(qs)) and np.all(np.isfinite(etas))
        return qs, etas, bool(ok)


