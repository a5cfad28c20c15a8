"""TreeArm, any fixed-base arm with its dynamics in JAX (CRBA, RNEA, Christoffel C), against two
independent rigid-body libraries on the same files: Pinocchio loading the URDF itself, and MuJoCo
on the model the loader compiled. Then the paper's RTR as a DH table and as an MJCF file against
its closed form (section 5), and every bad input as one line naming the file and the element."""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import math
import time
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import pathfollow  # noqa: F401  (turns on 64-bit floats)
from pathfollow.robots import (
    RTR,
    ArmFileError,
    DHRow,
    MissingMeshWarning,
    TreeArm,
    christoffel_coriolis,
    example_robot_data_file,
    from_dh,
    from_mjcf,
    from_urdf,
    mujoco_model,
    panda,
    resolve_mesh,
    ur5,
    xarm7,
)

pytestmark = pytest.mark.slow  # compiles 6- and 7-joint arms (left out by `make test-fast`)

pin = pytest.importorskip("pinocchio")

N_STATES = 100
TOL = 1e-9  # relative to the norm of the reference
ARMS = {
    "panda": (panda, "panda_description/urdf/panda.urdf"),
    "ur5": (ur5, "ur_description/urdf/ur5_robot.urdf"),
    "xarm7": (xarm7, "xarm_description/urdf/xarm7.urdf"),
}


def relative(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), 1e-300))


def worst(ours, ref) -> float:
    return max(relative(a, b) for a, b in zip(ours, ref))


def states(arm: TreeArm, n: int, seed: int):
    """n random (theta, theta') with theta uniform within the joint limits (a finite box)."""
    rng = np.random.default_rng(seed)
    lo, hi = (np.clip(np.asarray(x), -math.pi, math.pi) for x in arm.joint_limits())
    return rng.uniform(lo, hi, (n, arm.n_joints)), rng.uniform(-2.0, 2.0, (n, arm.n_joints))


@eqx.filter_jit
def everything(arm: TreeArm, theta, dtheta):
    """Every quantity of the arm at many states, one compiled call."""

    def one(q, dq):
        M = arm.mass_matrix(q)
        C = arm.coriolis(q, dq)
        Mdot = jax.jvp(arm.mass_matrix, (q,), (dq,))[1]
        R, p = arm.tool_pose(q)
        return dict(
            M=M, bias=arm.bias(q, dq), D=arm.gravity(q), CD=C @ dq + arm.gravity(q), C=C, Mdot=Mdot, R=R, p=p, fk=arm.fk(q),
            J=arm.jacobian(q), Jg=arm.geometric_jacobian(q), J_ad=jax.jacfwd(arm.fk)(q),
        )

    return jax.vmap(one)(theta, dtheta)


@eqx.filter_jit
def dynamics(arm: TreeArm, theta, dtheta):
    """M, C theta' + D, the tool pose and the geometric Jacobian at many states (less to compile)."""

    def one(q, dq):
        R, p = arm.tool_pose(q)
        return dict(M=arm.mass_matrix(q), bias=arm.bias(q, dq), R=R, p=p, Jg=arm.geometric_jacobian(q))

    return jax.vmap(one)(theta, dtheta)


def pinocchio_reference(arm: TreeArm, path, Q, DQ):
    """Pinocchio on the URDF: the joints off the arm locked (buildReducedModel, at 0), a frame at
    the tool (the end effector's frame with the same offset)."""
    full = pin.buildModelFromUrdf(str(path))
    lock = [full.getJointId(name) for name in full.names[1:] if name not in arm.joint_names]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    assert tuple(model.names[1:]) == arm.joint_names  # the same joints in the same order
    fid = model.getFrameId(arm.tool_body)
    frame = model.frames[fid]
    offset = pin.SE3(np.eye(3), np.asarray(arm.tool_offset))
    tool = model.addFrame(pin.Frame("tool", frame.parentJoint, fid, frame.placement * offset, pin.FrameType.OP_FRAME))
    data = model.createData()
    out = {k: [] for k in ("M", "bias", "R", "p", "Jg")}
    for q, dq in zip(Q, DQ):
        M = pin.crba(model, data, q)
        out["M"].append(np.triu(M) + np.triu(M, 1).T)
        out["bias"].append(pin.rnea(model, data, q, dq, np.zeros_like(q)).copy())
        pin.framesForwardKinematics(model, data, q)
        out["R"].append(data.oMf[tool].rotation.copy())
        out["p"].append(data.oMf[tool].translation.copy())
        out["Jg"].append(pin.computeFrameJacobian(model, data, q, tool, pin.LOCAL_WORLD_ALIGNED).copy())
    return out, (model, data, tool)


def full_mass_matrix(model, data) -> np.ndarray:
    M = np.zeros((model.nv, model.nv))
    if hasattr(data, "qM"):  # MuJoCo 3: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(model, M, data.qM)
    else:  # MuJoCo 4: mj_fullM(m, d, dst)
        mujoco.mj_fullM(model, data, M)
    return M


def mujoco_reference(arm: TreeArm, path, Q, DQ):
    """MuJoCo on the compiled model the arm was read from: the other joints at 0 and at rest, M
    and qfrc_bias restricted to the arm's dofs, mj_jac at the tool point."""
    model = mujoco_model(path)
    data = mujoco.MjData(model)
    dofs = [int(model.joint(n).dofadr[0]) for n in arm.joint_names]
    qadr = [int(model.joint(n).qposadr[0]) for n in arm.joint_names]
    body = model.body(arm.tool_body).id
    out = {k: [] for k in ("M", "bias", "R", "p", "Jg")}
    for q, dq in zip(Q, DQ):
        data.qpos[:] = 0.0
        data.qvel[:] = 0.0
        data.qpos[qadr] = q
        data.qvel[dofs] = dq
        mujoco.mj_forward(model, data)
        out["M"].append(full_mass_matrix(model, data)[np.ix_(dofs, dofs)])
        out["bias"].append(data.qfrc_bias[dofs].copy())
        R = data.xmat[body].reshape(3, 3).copy()
        p = data.xpos[body] + R @ np.asarray(arm.tool_offset)
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jac(model, data, jacp, jacr, p, body)
        out["R"].append(R)
        out["p"].append(p)
        out["Jg"].append(np.vstack([jacp, jacr])[:, dofs])
    return out


@pytest.fixture(scope="module", params=list(ARMS))
def case(request):
    make, relpath = ARMS[request.param]
    arm = make()
    path = example_robot_data_file(relpath)
    Q, DQ = states(arm, N_STATES, seed=list(ARMS).index(request.param))
    with_home = everything(arm, jnp.vstack([Q, arm.home[None]]), jnp.vstack([DQ, jnp.zeros((1, arm.n_joints))]))
    ours = {k: np.asarray(v[:-1]) for k, v in with_home.items()}
    home = {k: np.asarray(v[-1]) for k, v in with_home.items()}
    pin_ref, pin_model = pinocchio_reference(arm, path, Q, DQ)
    return dict(name=request.param, arm=arm, path=path, Q=Q, DQ=DQ, ours=ours, home=home, pin=pin_ref, pin_model=pin_model,
                mj=mujoco_reference(arm, path, Q, DQ))


def report(case, against, errors):
    print(f"\n{case['name']} vs {against} ({N_STATES} states), worst relative error: "
          + ", ".join(f"{k} {v:.1e}" for k, v in errors.items()))


@pytest.mark.parametrize("against", ["pin", "mj"])
def test_agrees_with_pinocchio_and_mujoco(case, against):
    ours, ref = case["ours"], case[against]
    errors = {
        "M": worst(ours["M"], ref["M"]),
        "C dtheta + D": worst(ours["bias"], ref["bias"]),
        "tool position": worst(ours["p"], ref["p"]),
        "tool rotation": worst(ours["R"], ref["R"]),
        "J": worst(ours["J"], [J[:3] for J in ref["Jg"]]),
        "J geometric": worst(ours["Jg"], ref["Jg"]),
    }
    report(case, {"pin": "Pinocchio", "mj": "MuJoCo"}[against], errors)
    assert max(errors.values()) < TOL, errors


def test_dynamics_are_consistent(case):
    o = case["ours"]
    skew = o["Mdot"] - 2 * o["C"]
    scale = np.linalg.norm(o["Mdot"], axis=(1, 2)) + np.linalg.norm(o["C"], axis=(1, 2))
    assert np.max(np.linalg.norm(skew + np.swapaxes(skew, 1, 2), axis=(1, 2)) / scale) < 1e-10  # (2)
    assert worst(o["CD"], o["bias"]) < 1e-10  # Christoffel C with the RNEA gravity = the RNEA bias
    assert worst(o["J"], o["J_ad"]) < 1e-12  # the closed-form J is dk/dtheta
    assert np.allclose(o["fk"], o["p"], rtol=0, atol=0)
    assert np.all(np.linalg.eigvalsh(o["M"]) > 0)


def test_limits_home_and_tool_point(case):
    arm, model = case["arm"], case["pin_model"][0]
    lo, hi = arm.joint_limits()
    ids = [model.getJointId(n) for n in arm.joint_names]
    idx = [model.joints[i].idx_q for i in ids]
    assert np.array_equal(lo, model.lowerPositionLimit[idx]) and np.array_equal(hi, model.upperPositionLimit[idx])
    assert np.array_equal(arm.velocity_limits, model.velocityLimit[idx])
    assert np.array_equal(arm.effort_limits, model.effortLimit[idx])
    assert np.all((lo < arm.home) & (arm.home < hi))
    at_home = case["home"]
    sv = np.linalg.svd(at_home["Jg"], compute_uv=False)
    assert sv.min() > 0.1  # home is away from singularities
    if case["name"] == "panda":  # the documented tool point is the URDF's own TCP frame
        assert np.allclose(arm.home, [0, -math.pi / 4, 0, -3 * math.pi / 4, 0, math.pi / 2, math.pi / 4])
        data = model.createData()
        pin.framesForwardKinematics(model, data, np.asarray(arm.home))
        tcp = data.oMf[model.getFrameId("panda_hand_tcp")]
        R, p = at_home["R"], at_home["p"]
        assert np.allclose(p, tcp.translation, atol=1e-14) and np.allclose(R, tcp.rotation, atol=1e-14)


def test_numbers_are_leaves_one_compilation():
    """A link mass changed by tree_at goes through the same compiled function; M is affine in a
    link's mass, so its derivative by jvp equals the difference."""
    arm, theta = rtr_dh("standard"), jnp.array([0.3, 0.2, 0.7])
    arm = eqx.tree_at(lambda a: a.home, arm, theta)
    f = jax.jit(lambda a, q: a.mass_matrix(q))
    heavier = eqx.tree_at(lambda a: a.mass, arm, arm.mass.at[-1].add(1.0))
    M0, M1 = f(arm, arm.home), f(heavier, arm.home)
    assert f._cache_size() == 1
    tangent = jax.tree_util.tree_map(jnp.zeros_like, arm)
    tangent = eqx.tree_at(lambda a: a.mass, tangent, jnp.zeros(3).at[-1].set(1.0))
    dM = eqx.filter_jit(lambda a, t: jax.jvp(lambda a: a.mass_matrix(a.home), (a,), (t,))[1])(arm, tangent)
    assert np.linalg.norm(M1 - M0) > 1e-3
    assert relative(dM, M1 - M0) < 1e-12


def test_per_state_cost(capsys):
    """Printed, not asserted: the Panda's M + bias + J over 1000 states in one compiled vmapped
    call, and Pinocchio's crba + rnea + frame Jacobian per call from Python."""
    arm = panda()
    Q, DQ = (jnp.asarray(x) for x in states(arm, 1000, seed=7))
    f = eqx.filter_jit(lambda a, q, dq: jax.vmap(lambda q, dq: (a.mass_matrix(q), a.bias(q, dq), a.jacobian(q)))(q, dq))
    jax.block_until_ready(f(arm, Q, DQ))
    t = time.perf_counter()
    jax.block_until_ready(f(arm, Q, DQ))
    ours = (time.perf_counter() - t) / 1000
    model = pin.buildReducedModel(*(lambda m: (m, [m.getJointId("panda_finger_joint1"), m.getJointId("panda_finger_joint2")],
                                                pin.neutral(m)))(pin.buildModelFromUrdf(str(example_robot_data_file(ARMS["panda"][1])))))
    data, fid = model.createData(), model.getFrameId("panda_hand_tcp")
    Qn, DQn, zero = np.asarray(Q), np.asarray(DQ), np.zeros(7)
    t = time.perf_counter()
    for q, dq in zip(Qn, DQn):
        pin.crba(model, data, q)
        pin.rnea(model, data, q, dq, zero)
        pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    theirs = (time.perf_counter() - t) / len(Qn)
    with capsys.disabled():
        print(f"\nPanda M + bias + J: TreeArm {ours * 1e6:.2f} us/state (one jit'd vmap over 1000 states); "
              f"Pinocchio {theirs * 1e6:.2f} us/call (crba + rnea + computeFrameJacobian from Python)")


GENERAL = """<mujoco model="general">
  <compiler angle="radian"/>
  <option gravity="0.3 -0.2 -9.7"/>
  <default><geom type="capsule" size="0.03"/></default>
  <asset><texture name="t" type="2d" file="no/such.png"/><material name="m" texture="t"/></asset>
  <worldbody>
    <body name="ball" pos="2 0 0"><freejoint/><geom type="sphere" size="0.1"/></body>
    <body name="b1" pos="0.1 0 0.2" quat="0.9 0.1 0.2 0.3">
      <joint name="j1" type="hinge" axis="0.2 0.3 1" pos="0.05 0.02 0" ref="0.3" armature="0.02"/>
      <geom fromto="0 0 0 0 0 0.3" material="m"/>
      <body name="b2" pos="0 0 0.3" euler="0.4 0 0.2">
        <joint name="j2" type="slide" axis="1 0 0.2" ref="0.05"/>
        <joint name="j3" type="hinge" axis="0 1 0" pos="0 0.03 0.01" armature="0.01"/>
        <inertial pos="0.1 0.02 0.03" mass="1.3" fullinertia="0.02 0.03 0.025 0.001 -0.002 0.003"/>
        <body name="b3" pos="0.3 0 0" quat="1 0 0 1">
          <joint name="j4" type="hinge" axis="1 0 0" ref="-0.2"/>
          <geom fromto="0 0 0 0.25 0 0"/>
          <body name="branch" pos="0.1 0.05 0">
            <joint name="lockme" type="hinge" axis="0 0 1" ref="0.1"/><geom type="box" size="0.02 0.03 0.04"/>
          </body>
          <body name="b4" pos="0.25 0 0" euler="0 0.3 0">
            <joint name="j5" type="hinge" axis="0 0 1" pos="0.01 0 0"/>
            <inertial pos="0 0 0.05" mass="0.4" diaginertia="0.001 0.002 0.0025"/>
            <site name="tcp" pos="0.02 0.01 0.1" euler="0.1 0.2 0.3"/>
            <body name="fixedtip" pos="0 0 0.12"><geom type="sphere" size="0.02"/></body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""


def test_general_mjcf_agrees_with_mujoco(tmp_path):
    """What the URDFs do not exercise: joint anchors and reference positions, two joints on one
    body, armature, body and site rotations, inertia from geoms, a side branch locked away from
    its reference, a free object in the world, a texture file that does not exist, off-axis gravity."""
    path = tmp_path / "general.xml"
    path.write_text(GENERAL)
    offset = (0.01, -0.02, 0.03)
    arm = from_mjcf(path, "tcp", tool_offset=offset, locked={"lockme": 0.4})
    assert arm.joint_names == ("j1", "j2", "j3", "j4", "j5") and arm.body_names[1:3] == ("b2", "b2")
    assert np.allclose(arm.home, [0.3, 0.05, 0.0, -0.2, 0.0])  # the reference positions (qpos0)
    Q, DQ = states(arm, 20, seed=5)
    ours = {k: np.asarray(v) for k, v in dynamics(arm, jnp.asarray(Q), jnp.asarray(DQ)).items()}
    model = mujoco_model(path)
    data = mujoco.MjData(model)
    dofs = [int(model.joint(n).dofadr[0]) for n in arm.joint_names]
    qadr = [int(model.joint(n).qposadr[0]) for n in arm.joint_names]
    site = model.site("tcp").id
    errors = dict(M=0.0, bias=0.0, p=0.0, R=0.0, Jg=0.0)
    for i, (q, dq) in enumerate(zip(Q, DQ)):
        data.qpos[:], data.qvel[:] = model.qpos0, 0.0
        data.qpos[qadr], data.qvel[dofs] = q, dq
        data.qpos[model.joint("lockme").qposadr[0]] = 0.4
        mujoco.mj_forward(model, data)
        R = data.site_xmat[site].reshape(3, 3)
        p = data.site_xpos[site] + R @ np.asarray(offset)
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jac(model, data, jacp, jacr, p, model.site_bodyid[site])
        ref = dict(M=full_mass_matrix(model, data)[np.ix_(dofs, dofs)], bias=data.qfrc_bias[dofs], p=p, R=R,
                   Jg=np.vstack([jacp, jacr])[:, dofs])
        errors = {k: max(errors[k], relative(ours[k][i], ref[k])) for k in errors}
    print(f"\ngeneral MJCF vs MuJoCo, worst relative error: {errors}")
    assert max(errors.values()) < TOL, errors


# -- the paper's RTR ----------------------------------------------------------------------------

L2, L3, M2, M3 = 0.9, 1.0, 20.0, 20.0
I2, I3 = M2 * L2**2 / 12, M3 * L3**2 / 12  # thin sticks: nothing about their own axis


def rtr_dh(convention: str) -> TreeArm:
    """The RTR as a DH table. Standard: frame 2 at the elbow (x2 radial, z2 = -y1 the theta3
    axis), frame 3 at the end effector; modified: frames at the joints, the tool l3 out along x3."""
    if convention == "standard":
        rows = [
            DHRow("revolute", a=0.0, alpha=0.0, d=0.0, theta=0.0),
            DHRow("prismatic", a=L2, alpha=math.pi / 2, d=0.0, theta=0.0, mass=M2, com=(-L2 / 2, 0, 0), inertia=(0, I2, I2)),
            dict(type="revolute", a=L3, alpha=0.0, d=0.0, theta=0.0, mass=M3, com=(-L3 / 2, 0, 0), inertia=np.diag([0, I3, I3])),
        ]
        return from_dh(rows, "standard")
    rows = [
        ("revolute", 0.0, 0.0, 0.0, 0.0),
        ("prismatic", 0.0, 0.0, 0.0, 0.0, M2, (L2 / 2, 0, 0), (0, I2, I2)),
        ("revolute", L2, math.pi / 2, 0.0, 0.0, M3, (L3 / 2, 0, 0), (0, I3, I3)),
    ]
    return from_dh(rows, "modified", tool_offset=(L3, 0, 0))


@eqx.filter_jit
def closed_form(rtr, Q, DQ):
    one = lambda q, dq: dict(fk=rtr.fk(q), J=rtr.jacobian(q), M=rtr.mass_matrix(q), C=rtr.coriolis(q, dq), D=rtr.gravity(q),
                             bias=rtr.bias(q, dq))
    return jax.vmap(one)(Q, DQ)


def rtr_model_file():
    return importlib.resources.files("pathfollow.robots").joinpath("models/rtr.xml")


@pytest.mark.parametrize("make", [lambda: rtr_dh("standard"), lambda: rtr_dh("modified"),
                                  lambda: from_mjcf(rtr_model_file(), "ee")], ids=["dh-standard", "dh-modified", "mjcf"])
def test_rtr_equals_its_closed_form(make):
    arm, rtr = make(), RTR(variant="physical")
    rng = np.random.default_rng(11)
    Q = jnp.asarray(rng.uniform([-math.pi, -1.0, -math.pi], [math.pi, 1.0, math.pi], (200, 3)))
    DQ = jnp.asarray(rng.uniform(-2.0, 2.0, (200, 3)))
    ours = everything(arm, Q, DQ)
    ref = closed_form(rtr, Q, DQ)
    errors = {key: worst(ours[key], ref[key]) for key in ("fk", "J", "M", "C", "D", "bias")}
    print(f"\nRTR vs its closed form, worst relative error: {errors}")
    assert max(errors.values()) < 1e-12, errors


# -- bad input --------------------------------------------------------------------------------

INERTIAL = ('<inertial><origin xyz="0 0 0.1"/><mass value="{m}"/>'
            '<inertia ixx="{i}" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>')


def urdf(joints: str, links=("l1", "l2"), mass=1.0, ixx=0.01) -> str:
    body = "".join(f'<link name="{n}">{INERTIAL.format(m=mass, i=ixx)}</link>' for n in links)
    return f'<robot name="bad"><link name="base"/>{body}{joints}</robot>'


def joint(name, parent, child, kind="revolute", extra=""):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="5" velocity="2"/>{extra}</joint>')


GOOD_JOINTS = joint("j1", "base", "l1") + joint("j2", "l1", "l2")

MJCF = """<mujoco><worldbody><body name="b1" pos="0 0 0.1">{j1}<inertial pos="0 0 0.1" mass="1" diaginertia="0.01 0.01 0.01"/>
<body name="b2" pos="0 0 0.2"><joint name="j2" type="hinge" axis="0 1 0"/>
<inertial pos="0 0 0.1" mass="1" diaginertia="0.01 0.01 0.01"/>
<site name="tip" pos="0 0 0.2"/><geom type="mesh" mesh="missing"/></body></body></worldbody>
<asset><mesh name="missing" file="no/such/mesh.stl"/></asset></mujoco>"""


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def expect(call, path, element, *words):
    with pytest.raises(ArmFileError) as info:
        call()
    text = str(info.value)
    assert "\n" not in text and text.startswith(f"{path}: "), text
    assert element in info.value.element, text
    for w in words:
        assert w in text, text
    return text


def test_a_good_small_file_reads(tmp_path):
    """The fixtures of the bad cases are one change away from good: this one reads (a missing
    mesh on a body with an explicit inertia is no error, only a warning)."""
    arm = from_urdf(write(tmp_path, "good.urdf", urdf(GOOD_JOINTS)), "l2", tool_offset=(0, 0, 0.2))
    assert arm.joint_names == ("j1", "j2") and np.allclose(arm.fk(jnp.zeros(2)), [0, 0, 0.4])
    path = write(tmp_path, "good.xml", MJCF.format(j1='<joint name="j1" type="slide" axis="0 0 1"/>'))
    with pytest.warns(MissingMeshWarning, match="mesh 'missing': no/such/mesh.stl not found"):
        arm = from_mjcf(path, "tip")
    assert arm.joint_types == ("prismatic", "revolute") and np.allclose(arm.fk(jnp.zeros(2)), [0, 0, 0.5])


def test_a_missing_mesh_is_one_warning_line_and_present_ones_are_found(tmp_path):
    """A URDF naming a mesh that is not there reads, with one warning naming the file and the
    mesh; the bundled Panda's package:// meshes all resolve (no warning)."""
    link = ('<link name="l1">' + INERTIAL.format(m=1.0, i=0.01)
            + '<collision><geometry><mesh filename="package://nowhere/meshes/l1.stl"/></geometry></collision></link>')
    text = f'<robot name="m"><link name="base"/>{link}<link name="l2">{INERTIAL.format(m=1.0, i=0.01)}</link>{GOOD_JOINTS}</robot>'
    path = write(tmp_path, "mesh.urdf", text)
    with pytest.warns(MissingMeshWarning) as record:
        from_urdf(path, "l2")
    assert len(record) == 1
    message = str(record[0].message)
    assert "\n" not in message and message.startswith(f"{path}: mesh ") and "package://nowhere/meshes/l1.stl" in message
    panda_file = example_robot_data_file("panda_description/urdf/panda.urdf")
    found = resolve_mesh(panda_file, "package://example-robot-data/robots/panda_description/meshes/collision/link0.stl")
    assert found is not None and found.is_file() and found.name == "link0.stl"
    assert resolve_mesh(panda_file, "package://example-robot-data/robots/panda_description/meshes/none.stl") is None
    with warnings.catch_warnings():
        warnings.simplefilter("error", MissingMeshWarning)
        panda()


def test_missing_file(tmp_path):
    path = tmp_path / "nope.urdf"
    expect(lambda: from_urdf(path, "l1"), path, "file", "no such file")


@pytest.mark.parametrize("suffix", ["urdf", "xml"])
def test_malformed_xml(tmp_path, suffix):
    path = write(tmp_path, f"broken.{suffix}", "<robot><link name='l1'></robot>")
    load = from_urdf if suffix == "urdf" else from_mjcf
    expect(lambda: load(path, "l1"), path, "link", "XML")


def test_unknown_end_effector_lists_the_names(tmp_path):
    path = write(tmp_path, "arm.urdf", urdf(GOOD_JOINTS))
    expect(lambda: from_urdf(path, "hand"), path, "hand", "valid: base, l1, l2")
    path = write(tmp_path, "arm.xml", MJCF.format(j1='<joint name="j1" type="slide" axis="0 0 1"/>'))
    expect(lambda: from_mjcf(path, "hand"), path, "hand", "valid: b1, b2, tip")


def test_unknown_locked_joint_lists_the_joints(tmp_path):
    path = write(tmp_path, "arm.urdf", urdf(GOOD_JOINTS))
    expect(lambda: from_urdf(path, "l2", locked={"j9": 0.0}), path, "j9", "valid: j1, j2")


def test_floating_base(tmp_path):
    path = write(tmp_path, "free.xml", MJCF.format(j1='<freejoint name="root"/>'))
    expect(lambda: from_mjcf(path, "tip"), path, "joint 'root'", "floating base")
    floating = '<link name="world"/><joint name="root" type="floating"><parent link="world"/><child link="base"/></joint>'
    base = f'<link name="base">{INERTIAL.format(m=1.0, i=0.01)}</link>'
    path = write(tmp_path, "free.urdf", urdf(GOOD_JOINTS).replace('<link name="base"/>', floating + base))
    expect(lambda: from_urdf(path, "l2"), path, "root", "floating base")


def test_ball_joint_on_the_chain(tmp_path):
    path = write(tmp_path, "ball.xml", MJCF.format(j1='<joint name="shoulder" type="ball"/>'))
    expect(lambda: from_mjcf(path, "tip"), path, "joint 'shoulder'", "ball joint")


def test_unsupported_joint_type(tmp_path):
    path = write(tmp_path, "screw.urdf", urdf(joint("j1", "base", "l1", kind="screw") + joint("j2", "l1", "l2")))
    expect(lambda: from_urdf(path, "l2"), path, "joint", "invalid joint type")


def test_mimic_joint_on_the_chain_but_not_off_it(tmp_path):
    mimic = '<mimic joint="{leader}" multiplier="1" offset="0"/>'
    joints = joint("j1", "base", "l1") + joint("j2", "base", "l2", extra=mimic.format(leader="j1"))
    path = write(tmp_path, "mimic.urdf", urdf(joints))
    expect(lambda: from_urdf(path, "l2"), path, "joint 'j2'", "equality constraint", "'j2' follows 'j1'")
    fingers = joint("j1", "base", "l1") + joint("f1", "l1", "l2") + joint("f2", "l1", "l3", extra=mimic.format(leader="f1"))
    path = write(tmp_path, "fingers.urdf", urdf(fingers, links=("l1", "l2", "l3")))
    arm = from_urdf(path, "l1")  # the mimic pair is off the chain: locked at 0, its inertia kept
    assert arm.joint_names == ("j1",) and np.isclose(arm.mass[0], 3.0)


@pytest.mark.parametrize("mass", [0.0, -1.0])
def test_non_positive_mass(tmp_path, mass):
    path = write(tmp_path, "light.urdf", urdf(GOOD_JOINTS, mass=mass))
    expect(lambda: from_urdf(path, "l2"), path, "l1", "mass")


def test_non_positive_definite_inertia(tmp_path):
    path = write(tmp_path, "odd.urdf", urdf(GOOD_JOINTS, ixx=-0.01))
    expect(lambda: from_urdf(path, "l2"), path, "l1", "inertia")


def test_bad_dh_rows():
    rows = [DHRow("revolute", 0.1, 0.0, 0.0, 0.0, mass=1.0, inertia=(1, 1, 1))]
    assert from_dh(rows).n_joints == 1
    for bad, words in [
        ([rows[0]._replace(type="helical")], "valid: revolute, prismatic"),
        ([rows[0]._replace(mass=-1.0)], "mass"),
        ([rows[0]._replace(inertia=(1.0, -1.0, 1.0))], "positive semi-definite"),
        ([dict(type="revolute", a=0.0, offset=1.0)], "fields"),
        ([dict(type="revolute", limits=[1.0])], "fields"),
    ]:
        with pytest.raises(ArmFileError, match=words) as info:
            from_dh(bad)
        assert str(info.value).startswith("DH table: row 0: ") and "\n" not in str(info.value)
    with pytest.raises(ArmFileError, match="valid: standard, modified"):
        from_dh(rows, convention="craig")


def test_bundled_arms_without_example_robot_data(monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", missing)
    with pytest.raises(ImportError, match=r"pip install pathfollow\[robots\]"):
        ur5()


def test_coriolis_times_a_vector_is_the_christoffel_matrix_times_it():
    """C v (what (37) uses) and the C matrix - the TreeArm's by polarization of the RNEA, the
    EnergyArm's by two jvps and a gradient of M - equal the Christoffel C of the CRBA M by
    derivatives of M (`christoffel_coriolis`, an independent path), times v."""
    from pathfollow.robots import rtr_as_sticks

    rng = np.random.default_rng(37)
    for arm in (panda(), rtr_as_sticks()):
        n = arm.n_joints
        both = jax.jit(lambda th, dth, v, arm=arm: (christoffel_coriolis(arm.mass_matrix, th, dth), arm.coriolis(th, dth),
                                                    arm.coriolis_times(th, dth, v)))
        for _ in range(5):
            th, dth, v = (jnp.asarray(rng.normal(size=n)) for _ in range(3))
            C_ref, C, fast = (np.asarray(x) for x in both(th, dth, v))
            full = C_ref @ np.asarray(v)
            np.testing.assert_allclose(C, C_ref, rtol=1e-12, atol=1e-12 * np.abs(C_ref).max())
            np.testing.assert_allclose(fast, full, rtol=1e-12, atol=1e-12 * np.abs(full).max())
            assert np.abs(full).max() > 1e-3


def test_pose_inverse_kinematics_reaches_a_position_and_a_rotation():
    """Damped least squares on the 6-D pose (the start of an orientation task): from home, poses
    the Panda can take (its own forward kinematics at random joints near home) are reached to
    1e-9 m and 1e-9 rad (the angle of R^T R*, from scipy), inside the limits."""
    from scipy.spatial.transform import Rotation

    from pathfollow.robots import damped_least_squares

    arm = panda()
    rng = np.random.default_rng(8)
    solve = jax.jit(lambda p, R: damped_least_squares(arm, p, arm.home, rotation=R))
    for _ in range(3):
        target = np.asarray(arm.home) + rng.uniform(-0.3, 0.3, size=7)
        R_star, p_star = (np.asarray(x) for x in arm.tool_pose(jnp.asarray(target)))
        theta, ok = solve(jnp.asarray(p_star), jnp.asarray(R_star))
        R, p = (np.asarray(x) for x in arm.tool_pose(theta))
        assert bool(ok)
        assert np.linalg.norm(p - p_star) < 1e-9
        assert Rotation.from_matrix(R.T @ R_star).magnitude() < 1e-9


def test_a_payload_adds_a_point_mass_at_the_tool():
    """with_payload merges a point mass into the last body; independently, a point mass m at the
    tool point + com adds m J_c^T J_c to M and -m J_c^T g to D (J_c: that point's Jacobian, from
    the arm's own Jacobian with the tool offset moved there). mass_scale scales M's link terms."""
    arm = panda()
    com = jnp.asarray([0.01, -0.02, 0.05])
    heavy = arm.with_payload(0.7, com)
    shifted = eqx.tree_at(lambda a: a.tool_offset, arm, arm.tool_offset + com)
    rng = np.random.default_rng(3)
    lo, hi = (np.asarray(x) for x in arm.joint_limits())
    f = jax.jit(lambda th: (heavy.mass_matrix(th), arm.mass_matrix(th), shifted.jacobian(th), heavy.gravity(th), arm.gravity(th)))
    for _ in range(3):
        th = jnp.asarray(rng.uniform(lo, hi))
        M1, M0, Jc, D1, D0 = (np.asarray(x) for x in f(th))
        np.testing.assert_allclose(M1, M0 + 0.7 * Jc.T @ Jc, rtol=0, atol=1e-12)
        np.testing.assert_allclose(D1, D0 - 0.7 * Jc.T @ np.asarray(arm.gravity_vector), rtol=0, atol=1e-11)
    assert float(heavy.mass[-1]) == pytest.approx(float(arm.mass[-1]) + 0.7)
    doubled = arm.with_mass_scale(2.0)
    th = jnp.asarray(arm.home)
    np.testing.assert_allclose(np.asarray(doubled.mass_matrix(th)) - np.diag(np.asarray(arm.armature)),
                               2 * (np.asarray(arm.mass_matrix(th)) - np.diag(np.asarray(arm.armature))), rtol=1e-12)
