"""MuJoCo as the plant: the arm file that gives the controller its model (1) simulated by an
independent physics engine, `mj_step` with MuJoCo's own integrator.

What MuJoCo simulates is the file as read for the model (`robots.mujoco_spec`: geometry the
dynamics do not need deleted, static bodies kept), with these edits before compiling:

- the joints that are not the arm's (a gripper's fingers: off the chain to the end effector) are
  *removed*, each body folded at its locked value into its parent's frame, so that they are rigid
  exactly as in `TreeArm` (their links' inertia kept). An equality constraint or a stiff joint
  limit would hold them only approximately, add constraint forces the model does not have, and a
  step of the constraint solver. An equality constraint on removed joints (a URDF mimic joint) is
  removed with them; a tendon over one is MuJoCo's error.
- the file's actuators, sensors and keyframes are removed: the torque is applied as joint forces
  (`data.qfrc_applied` at the arm's dofs), which needs no actuator (a URDF has none) and keeps a
  file's position servos from pulling on the arm; contacts are off (the arm in free space, as the
  JAX plant).
- a payload is a body of its own, a point mass on the tool body; `mass_scale` scales the compiled
  mass and inertia of every body that moves with arm joint i (as `TreeArm.with_mass_scale`).

Everything else in the file is simulated as it is there, and not in the controller's model: joint
damping, friction loss, armature (also in `TreeArm`'s M), joint limits (MuJoCo's soft limit
constraints; a run stops `limit_margin` before them), springs, gravity compensation. Gravity is
the file's (`opt.gravity`) unless `gravity` is given (the RTR: (0, 0, -g)).

The plant's state is `JointState(theta, theta')` as for `RigidBodyPlant`: `measure` and
`actuate` (the torque limit) are JAX functions, so `simulation.ClosedLoop` is unchanged; MuJoCo
itself runs on the host (`simulator`, `step`), one case at a time on the CPU, driven by
`simulation.simulate_mujoco`."""

from __future__ import annotations

import dataclasses
import math
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..robots import PAPER_RTR, RTR, ArmFileError, MissingMeshWarning, TreeArm, mujoco_spec
from ._plant import AbstractPlant
from ._rigid_body import JointState

#: the numbers of RTR_MJCF (robots.RTR_MJCF, the paper's RTR): l2, l3 [m], m2, m3 [kg]
RTR_MJCF_NUMBERS = {k: PAPER_RTR[k] for k in ("l2", "l3", "m2", "m3")}
#: MuJoCo's integrators by the names a scenario uses
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
PAYLOAD_BODY = "pathfollow_payload"


def _mujoco():
    import mujoco

    return mujoco


def _integrator(name: str):
    if name not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {name!r}")
    mujoco = _mujoco()
    return {"Euler": mujoco.mjtIntegrator.mjINT_EULER, "RK4": mujoco.mjtIntegrator.mjINT_RK4,
            "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
            "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}[name]


def _quat_of(spec, element) -> np.ndarray:
    """An element's orientation in its parent's frame as a quaternion, whatever the file wrote."""
    mujoco = _mujoco()
    if element.alt.type == mujoco.mjtOrientation.mjORIENTATION_QUAT:
        q = np.array(element.quat, dtype=float)
    else:
        q = np.array(spec.resolve_orientation(spec.compiler.degree, spec.compiler.eulerseq, element.alt), dtype=float)
    return q / np.linalg.norm(q)


def _rotate(q, v) -> np.ndarray:
    out = np.zeros(3)
    _mujoco().mju_rotVecQuat(out, np.asarray(v, dtype=float), np.asarray(q, dtype=float))
    return out


def _lock(spec, joint, value: float, label: str) -> None:
    """Remove `joint` from the spec, its body folded into its parent's frame at `value`."""
    mujoco = _mujoco()
    body = joint.parent
    delta = float(value) - float(joint.ref)
    if delta != 0.0:
        if joint.type not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise ArmFileError(label, f"locked joint '{joint.name}'", "only hinge and slide joints lock at a value")
        if body.first_joint().name != joint.name:
            raise ArmFileError(label, f"locked joint '{joint.name}'", f"locked at {value:g} but not the first joint of "
                                                                      f"body '{body.name}': lock it at its reference "
                                                                      f"position {float(joint.ref):g}")
        axis = np.array(joint.axis, dtype=float)
        axis /= np.linalg.norm(axis)
        q_body, pos = _quat_of(spec, body), np.array(body.pos, dtype=float)
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            q_joint = np.zeros(4)
            mujoco.mju_axisAngle2Quat(q_joint, axis, delta)
            anchor = np.array(joint.pos, dtype=float)
            pos = pos + _rotate(q_body, anchor - _rotate(q_joint, anchor))
            quat = np.zeros(4)
            mujoco.mju_mulQuat(quat, q_body, q_joint)
            body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
            body.quat = quat
        else:
            pos = pos + _rotate(q_body, axis * delta)
        body.pos = pos
    spec.delete(joint)


def _tool_frame(spec, name: str):
    """(body, position of the tool frame's origin in it, its orientation there) of the end
    effector `name`: a body (it wins a tie) or a site."""
    body = spec.body(name)
    if body is not None:
        return body, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    site = spec.site(name)
    return site.parent, np.array(site.pos, dtype=float), _quat_of(spec, site)


class MuJoCoPlant(AbstractPlant):
    """The arm of the file `source` (a path, or the XML text itself) simulated by MuJoCo: the
    joints `joint_names` (the controller's `TreeArm.joint_names`, in chain order) are driven,
    every other joint is locked (`locked`: name -> position, default 0; see the module's
    docstring), `payload` = (mass [kg], com [m] in the tool frame) is added to the tool (`tool` =
    (end-effector body or site, tool offset)), `mass_scale` scales link i's mass and inertia.
    MuJoCo steps by `timestep` [s] (None: the period / substeps it is stepped over) with
    `integrator` ("RK4" by default, so that against the JAX plant the engines are compared, not
    Euler's error; "Euler", "implicit", "implicitfast"). `torque_limit` (one per joint, > 0; None:
    none): the received torque is the commanded one clipped to [-limit, limit], as
    `RigidBodyPlant`. `balance_inertia`: read the file with MuJoCo's compiler option
    balanceinertia, as the arm was (`robots.from_urdf`). State: `JointState`; MuJoCo integrates it itself, so there is no
    `vector_field` - run the loop with `simulation.simulate_mujoco`."""

    source: str = eqx.field(static=True)
    joint_names: tuple[str, ...] = eqx.field(static=True)
    kind: str | None = eqx.field(static=True, default=None)
    locked: tuple[tuple[str, float], ...] = eqx.field(static=True, default=())
    balance_inertia: bool = eqx.field(static=True, default=False)
    tool: tuple[str, tuple[float, float, float]] | None = eqx.field(static=True, default=None)
    payload: tuple[float, tuple[float, float, float]] | None = eqx.field(static=True, default=None)
    mass_scale: tuple[float, ...] | None = eqx.field(static=True, default=None)
    gravity: tuple[float, float, float] | None = eqx.field(static=True, default=None)
    timestep: float | None = eqx.field(static=True, default=None)
    integrator: str = eqx.field(static=True, default="RK4")
    torque_limit: Float[Array, " n"] | None = None

    def __check_init__(self):
        _integrator(self.integrator)
        if self.timestep is not None and not (math.isfinite(self.timestep) and self.timestep > 0):
            raise ValueError(f"timestep must be > 0 s, got {self.timestep!r}")

    @classmethod
    def of_arm(cls, arm: TreeArm, source, *, kind: str | None = None, locked=None, balance_inertia: bool = False,
               **kwargs) -> MuJoCoPlant:
        """The plant of a `TreeArm` read from `source` (`robots.from_urdf` / `from_mjcf` with the
        same `locked` and `balance_inertia`): its joints, its tool (for a payload)."""
        return cls(source=str(source), joint_names=tuple(arm.joint_names), kind=kind,
                   locked=tuple(sorted((locked or {}).items())), balance_inertia=bool(balance_inertia),
                   tool=(arm.tool_body, tuple(float(x) for x in np.asarray(arm.tool_offset))), **kwargs)

    @classmethod
    def rtr(cls, arm: RTR, **kwargs) -> MuJoCoPlant:
        """The paper's RTR in MuJoCo: robots/models/rtr.xml (its physical variant; joints
        theta1, theta2, theta3), with the arm's gravity g along -z. The file has l2 = 0.9 m,
        l3 = 1 m, m2 = m3 = 20 kg; another arm is a ValueError (mass_scale scales m2, m3)."""
        if arm.variant != "physical":
            raise ValueError('the MuJoCo RTR is the physical variant (the printed (41) has no physical counterpart): '
                             'use variant = "physical"')
        for name, value in RTR_MJCF_NUMBERS.items():
            if not np.isclose(float(getattr(arm, name)), value, rtol=1e-12, atol=0.0):
                raise ValueError(f"the MuJoCo RTR (robots/models/rtr.xml) has {name} = {value:g}, the arm "
                                 f"{float(getattr(arm, name)):g}: use the file's numbers, or write an MJCF of this "
                                 'arm and use robot.model = "mjcf"')
        return cls(source=arm.source.file, joint_names=("theta1", "theta2", "theta3"), kind="mjcf", tool=("ee", (0.0,) * 3),
                   gravity=(0.0, 0.0, -float(arm.g)), **kwargs)

    def with_payload(self, mass, com=(0.0, 0.0, 0.0)) -> MuJoCoPlant:
        """This plant with a point mass `mass` [kg] at `com` [m] in the tool frame (from the tool
        point, along the tool's axes), as `TreeArm.with_payload`."""
        if self.tool is None:
            raise ValueError("a payload needs the plant's tool (MuJoCoPlant.of_arm or .rtr)")
        payload = (float(mass), tuple(float(x) for x in np.broadcast_to(np.asarray(com, dtype=float), (3,))))
        return dataclasses.replace(self, payload=payload)

    def with_mass_scale(self, scale) -> MuJoCoPlant:
        """This plant with link i's mass and inertia times scale[i], as `TreeArm.with_mass_scale`."""
        scale = tuple(float(x) for x in np.broadcast_to(np.asarray(scale, dtype=float), (self.n_joints,)))
        return dataclasses.replace(self, mass_scale=scale)

    # -- the plant, as the loop sees it (JAX) -----------------------------------------------------
    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def init(self, theta, dtheta) -> JointState:
        return JointState(theta=theta, dtheta=dtheta)

    def measure(self, state: JointState):
        return state.theta, state.dtheta

    def actuate(self, torque):
        if self.torque_limit is None:
            return torque
        return jnp.clip(torque, -self.torque_limit, self.torque_limit)

    def vector_field(self, t, state, torque):
        raise NotImplementedError("MuJoCoPlant is integrated by MuJoCo itself (mj_step), it has no vector field: run "
                                  "the loop with simulation.simulate_mujoco")

    # -- MuJoCo (host) ----------------------------------------------------------------------------
    @property
    def label(self) -> str:
        """The source as error messages name it."""
        return "<XML text>" if self.source.lstrip().startswith("<") else self.source

    def compile(self):
        """The `mujoco.MjModel` this plant simulates (see the module's docstring for the edits).
        A model MuJoCo cannot compile is an `ArmFileError` with MuJoCo's message."""
        mujoco = _mujoco()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MissingMeshWarning)  # the model's reading has warned already
            spec = mujoco_spec(self.source, self.kind, balance_inertia=self.balance_inertia)
        label, ours, locked = self.label, set(self.joint_names), dict(self.locked)
        names = [j.name for j in spec.joints]
        missing = [n for n in self.joint_names if n not in names]
        if missing:
            raise ArmFileError(label, f"joint '{missing[0]}'", f"no such joint; valid: {', '.join(n for n in names if n)}")
        removed = set()
        for joint in list(spec.joints):
            if joint.name not in ours:
                _lock(spec, joint, locked.get(joint.name, 0.0), label)
                removed.add(joint.name)
        for eq in list(spec.equalities):
            if eq.type == mujoco.mjtEq.mjEQ_JOINT and {eq.name1, eq.name2} & removed:
                spec.delete(eq)
        for group in (spec.actuators, spec.sensors, spec.keys):
            for item in list(group):
                spec.delete(item)
        if self.payload is not None:
            body, origin, quat = _tool_frame(spec, self.tool[0])
            mass, com = self.payload
            carrier = body.add_body(name=PAYLOAD_BODY, pos=origin + _rotate(quat, np.add(self.tool[1], com)))
            carrier.mass, carrier.ipos, carrier.inertia, carrier.explicitinertial = mass, [0.0] * 3, [0.0] * 3, True
        try:
            model = spec.compile()
        except Exception as exc:
            text = " ".join(str(exc).split()).removeprefix("Error: ")
            raise ArmFileError(label, "model", f"MuJoCo cannot simulate it with the joints off the arm locked "
                                               f"(removed): {text}") from None
        model.opt.integrator = _integrator(self.integrator)
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        if self.gravity is not None:
            model.opt.gravity[:] = self.gravity
        if self.mass_scale is not None:
            link = self._links(model)
            for b, i in link.items():
                model.body_mass[b] *= self.mass_scale[i]
                model.body_inertia[b] *= self.mass_scale[i]
        return model

    def _links(self, model) -> dict[int, int]:
        """body id -> the arm joint (index in `joint_names`) it moves with, for every moving body
        but the payload."""
        mujoco = _mujoco()
        link = {}
        for b in range(1, model.nbody):
            if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) == PAYLOAD_BODY:
                continue
            a = b
            while a != 0 and model.body_jntnum[a] == 0:
                a = int(model.body_parentid[a])
            if a != 0:
                last = model.body_jntadr[a] + model.body_jntnum[a] - 1
                link[b] = self.joint_names.index(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, last))
        return link

    def simulator(self, timestep: float) -> MuJoCoSimulator:
        """A fresh MuJoCo model and data stepping by `timestep` (this plant's own, if it has one)."""
        return MuJoCoSimulator(self, self.compile(), self.timestep or timestep)

    def steps(self, dt: float, substeps: int = 1) -> int:
        """MuJoCo steps over `dt`: dt / timestep (dt / substeps without a timestep of its own)."""
        return mujoco_steps(self.timestep, dt, substeps)

    def step(self, t, state: JointState, torque, dt, substeps: int = 1) -> JointState:
        """The state after `dt` with `torque` (the received one) held, by MuJoCo's `mj_step`
        (dt / timestep steps; without a timestep, `substeps` steps). Runs on the host: NumPy
        values in, not traceable (`simulation.simulate_mujoco` drives it)."""
        sim, n = host_simulator(self, state, torque, dt, substeps)
        thetas, dthetas, _ = sim.hold(np.asarray(torque), n)
        return JointState(theta=jnp.asarray(thetas[-1]), dtheta=jnp.asarray(dthetas[-1]))


def mujoco_steps(timestep, dt: float, substeps: int = 1) -> int:
    """MuJoCo steps over `dt`: dt / timestep (dt / substeps without a timestep); the timestep must
    divide dt."""
    h = timestep or dt / substeps
    n = round(dt / h)
    if n < 1 or abs(dt / h - n) > 1e-9 * max(n, 1):
        raise ValueError(f"the MuJoCo timestep ({h:g} s) must divide the period ({dt:g} s)")
    return n


def host_simulator(plant, state, torque, dt, substeps: int = 1):
    """A MuJoCo plant's `step` on the host: (its simulator reset to `state`, the steps over dt).
    TypeError inside jax.jit / vmap (MuJoCo runs on the host)."""
    if any(isinstance(x, jax.core.Tracer) for x in (state.theta, state.dtheta, torque)):
        raise TypeError(f"{type(plant).__name__}.step runs MuJoCo on the host: call it outside jax.jit / vmap")
    n = plant.steps(float(dt), substeps)
    sim = plant.simulator(float(dt) / n)
    sim.reset(np.asarray(state.theta), np.asarray(state.dtheta))
    return sim, n


class MuJoCoSimulator:
    """MuJoCo's model and data for one run of a `MuJoCoPlant`: reset to (theta, theta'), hold a
    torque for a number of steps, read (theta, theta') - all in the arm's joint order."""

    def __init__(self, plant: MuJoCoPlant, model, timestep: float):
        mujoco = _mujoco()
        self.model, self.timestep = model, float(timestep)
        model.opt.timestep = self.timestep
        self.data = mujoco.MjData(model)
        mujoco.mj_setConst(model, self.data)  # subtree masses etc. after a mass scale
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in plant.joint_names]
        self.qpos = np.array([model.jnt_qposadr[j] for j in ids])
        self.dof = np.array([model.jnt_dofadr[j] for j in ids])
        self._bad = int(mujoco.mjtWarning.mjWARN_BADQACC)

    def reset(self, theta, dtheta) -> None:
        mujoco = _mujoco()
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.qpos] = theta
        self.data.qvel[self.dof] = dtheta

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.qpos[self.qpos].copy(), self.data.qvel[self.dof].copy()

    def hold(self, torque, steps: int) -> tuple[np.ndarray, np.ndarray, bool]:
        """`torque` applied as joint forces over `steps` mj_steps: (theta, theta') at the start and
        after each step ((steps + 1) x n each), and whether MuJoCo stayed finite (it resets its
        data on a bad acceleration: then False)."""
        mujoco = _mujoco()
        self.data.qfrc_applied[:] = 0.0
        self.data.qfrc_applied[self.dof] = torque
        warned = self.data.warning[self._bad].number
        thetas, dthetas = np.empty((steps + 1, len(self.dof))), np.empty((steps + 1, len(self.dof)))
        thetas[0], dthetas[0] = self.read()
        for i in range(1, steps + 1):
            mujoco.mj_step(self.model, self.data)
            thetas[i], dthetas[i] = self.read()
        ok = self.data.warning[self._bad].number == warned and np.all(np.isfinite(thetas)) and np.all(np.isfinite(dthetas))
        return thetas, dthetas, bool(ok)
