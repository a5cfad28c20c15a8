"""Hostile input, arm files as they come (issue 25, item 8): a xacro file, a file MuJoCo cannot
decode, links without <inertial>, an inertia that violates the triangle inequality or is not
positive definite (TIAGo's), effort="0" under torque_limit = "model", an MJCF whose inertia needs
a missing mesh, keys of another model - each is exit 2 with one `error:` line naming the key, the
file and what to do, nothing written, no traceback. What can be read is: `[robot]
balance_inertia = true` (MuJoCo's balanceinertia), an end_effector naming a joint (its child
link), a DH table's `tool_rotation` (checked against the same tool as a fixed joint of a URDF:
the Panda's hand)."""

import math
import shutil
from importlib import resources

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.robots import example_robot_data_file, from_dh, from_mjcf, from_urdf, panda
from pathfollow.scenario import load_scenario, make_arm

from support import one_error_line

runner = CliRunner()


def inertial(ixx=0.01, iyy=0.01, izz=0.01) -> str:
    return (f'<inertial><mass value="1"/><inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/>'
            "</inertial>")


def joint(name, parent, child, xyz="0 0 0", axis="0 0 1", kind="revolute", effort="10") -> str:
    limit = f'<limit lower="-3" upper="3" effort="{effort}" velocity="2"/>' if kind != "fixed" else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>{limit}</joint>')


INERTIAL = inertial()


def arm3(l1=INERTIAL, l2=INERTIAL, effort=("10", "10", "10")) -> str:
    """A 3-joint arm (z, y, y) with a tool link on a fixed joint `ee_fixed_joint`."""
    return ('<robot name="r"><link name="base"/>'
            f'<link name="l1">{l1}</link><link name="l2">{l2}</link><link name="l3">{INERTIAL}</link><link name="tool"/>'
            + joint("j1", "base", "l1", effort=effort[0]) + joint("j2", "l1", "l2", "0 0 0.3", "0 1 0", effort=effort[1])
            + joint("j3", "l2", "l3", "0.4 0 0", "0 1 0", effort=effort[2])
            + joint("ee_fixed_joint", "l3", "tool", "0.3 0 0", kind="fixed") + "</robot>")


MESH_MJCF = ('<mujoco><asset><mesh name="shell" file="meshes/shell.stl"/></asset><worldbody><body name="l1">'
             '<joint name="j1" type="hinge" axis="0 0 1"/><geom type="mesh" mesh="shell"/></body></worldbody></mujoco>')
SCENARIO = '[robot]\nmodel = "{model}"\nfile = "{file}"\nend_effector = "{ee}"\n'

# name: (arm file name, its text (None: the name is example-robot-data's file), model, extra scenario lines,
#        what the error line must hold)
CASES = {
    "a .xacro file": ("hector_description/robots/quadrotor_base.urdf.xacro", None, "urdf", "",
                      ["[robot] file", "quadrotor_base.urdf.xacro", "expanded",
                       "xacro quadrotor_base.urdf.xacro > quadrotor_base.urdf"]),
    "an inertia that is not positive definite (TIAGo)": ("tiago_description/robots/tiago.urdf", None, "urdf", "",
                                                         ["[robot] file", "tiago.urdf", "base_antenna_left_link",
                                                          "not positive definite"]),
    "xacro elements in a .urdf": ("arm.urdf", '<robot xmlns:xacro="x" name="r"><xacro:macro name="m"/></robot>', "urdf",
                                  "", ["[robot] file", "arm.urdf", "xacro arm.urdf > arm.urdf"]),
    "no XML at all": ("arm.xml", "not xml at all\n", "mjcf", "", ["[robot] file", "arm.xml", "not an XML file"]),
    "a suffix MuJoCo cannot decode": ("arm.URDF", arm3(), "urdf", "", ["[robot] file", "arm.URDF", "rename it",
                                                                       "arm.urdf"]),
    "links without <inertial>": ("arm.urdf", arm3(l1="", l2=""), "urdf", "", ["[robot] file", "arm.urdf",
                                                                              "links without mass", "l1, l2"]),
    "inertia against the triangle inequality": ("arm.urdf", arm3(l2=inertial(0.01, 0.01, 0.05)), "urdf", "",
                                                ["[robot] file", "triangle inequality", "balance_inertia = true"]),
    'effort="0" under torque_limit = "model"': ("arm.urdf", arm3(effort=("10", "0", "0")), "urdf",
                                                '[plant]\ntorque_limit = "model"\n',
                                                ["[plant] torque_limit", "j2, j3", 'effort="0"']),
    "inertia from a missing mesh": ("arm.xml", MESH_MJCF, "mjcf", "", ["[robot] file", "meshes/shell.stl not found",
                                                                       "inertia of body 'l1'"]),
    "tool_rotation of an arm file": ("arm.urdf", arm3(), "urdf", "tool_rotation = [0.0, 0.0, 1.0]\n",
                                     ["[robot] tool_rotation", "not used with", "end_effector"]),
}


@pytest.mark.parametrize("name, text, model, extra, words", list(CASES.values()), ids=list(CASES))
def test_an_arm_file_that_cannot_be_read_says_what_to_do(tmp_path, name, text, model, extra, words):
    if text is None:
        arm = example_robot_data_file(name)
    else:
        arm = tmp_path / name
        arm.write_text(text)
    lines = SCENARIO.format(model=model, file=arm, ee="l1" if model == "mjcf" else "tool")
    if extra.startswith("["):
        lines += extra
    else:
        lines = lines.replace("\n", f"\n{extra}", 1) if extra else lines
    scenario = tmp_path / "s.toml"
    scenario.write_text(lines)
    before = sorted(tmp_path.rglob("*"))
    out = tmp_path / "out"
    res = runner.invoke(app, ["run", str(scenario), "--out", str(out)])
    one_error_line(res, *words)
    assert "Traceback" not in res.output and "mjMINVAL" not in res.output and "decoder" not in res.output
    assert not out.exists() and sorted(tmp_path.rglob("*")) == before


@pytest.mark.parametrize("lines, words", [
    ('[robot]\nmodel = "rtr"\nbalance_inertia = true\n', ["[robot] balance_inertia", "not used with"]),
    ('[robot]\nmodel = "panda"\ntool_rotation = [0.0, 0.0, 1.0]\n', ["[robot] tool_rotation", "not used with"]),
    ('[robot]\nmodel = "dh"\ntool_rotation = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0]]\n'
     '[[robot.joints]]\na = 0.4\n[[robot.joints]]\na = 0.3\n[[robot.joints]]\na = 0.2\n',
     ["[robot] tool_rotation", "rotation matrix"]),
])
def test_the_new_keys_are_checked(tmp_path, lines, words):
    scenario = tmp_path / "s.toml"
    scenario.write_text(lines)
    res = runner.invoke(app, ["run", str(scenario), "--out", str(tmp_path / "out")])
    one_error_line(res, *words)
    assert not (tmp_path / "out").exists()


def test_balance_inertia_reads_the_file_with_moments_that_satisfy_it(tmp_path):
    (tmp_path / "arm.urdf").write_text(arm3(l2=inertial(0.01, 0.01, 0.05)))
    (tmp_path / "s.toml").write_text(SCENARIO.format(model="urdf", file="arm.urdf", ee="tool")
                                     + "balance_inertia = true\n")
    scenario, label = load_scenario(str(tmp_path / "s.toml"))
    assert scenario.robot.balance_inertia is True
    arm = make_arm(scenario.robot, label=label)
    a, b, c = np.linalg.eigvalsh(np.asarray(arm.inertia[1]))  # l2 (0.01, 0.01, 0.05 in the file), balanced
    assert arm.n_joints == 3 and a > 0 and a + b >= c
    (tmp_path / "t.toml").write_text(SCENARIO.format(model="urdf", file="arm.urdf", ee="tool"))
    assert load_scenario(str(tmp_path / "t.toml"))[0].robot.balance_inertia is False  # the default, written out


def test_effort_zero_is_no_limit_and_an_arm_without_mass_on_a_tool_link_reads(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(arm3(effort=("0", "7", "0")))
    arm = from_urdf(path, "tool")
    np.testing.assert_array_equal(np.asarray(arm.effort_limits), [np.inf, 7.0, np.inf])


def test_an_end_effector_may_name_a_joint_its_child_link():
    ur5 = example_robot_data_file("ur_description/urdf/ur5_robot.urdf")
    by_joint, by_link = from_urdf(ur5, "ee_fixed_joint"), from_urdf(ur5, "ee_link")
    assert by_joint.tool_body == "ee_link"
    theta = jnp.asarray([0.1, -0.7, 0.9, -0.3, 0.5, 0.2])
    np.testing.assert_allclose(np.asarray(by_joint.fk(theta)), np.asarray(by_link.fk(theta)), atol=1e-15)


def test_an_mjcf_end_effector_may_name_a_joint_its_body(tmp_path):
    rtr = tmp_path / "rtr.xml"
    shutil.copy(str(resources.files("pathfollow.robots") / "models" / "rtr.xml"), rtr)
    by_body = from_mjcf(rtr, "ee")
    names = by_body.body_names
    by_joint = from_mjcf(rtr, by_body.joint_names[-1])
    assert by_joint.tool_body == names[-1]


# RTB's Panda as a modified DH table (a, alpha, d per joint) with the flange's 0.107 m and the hand
PANDA_DH = [(0.0, 0.0, 0.333), (0.0, -math.pi / 2, 0.0), (0.0, math.pi / 2, 0.316), (0.0825, math.pi / 2, 0.0),
            (-0.0825, -math.pi / 2, 0.384), (0.0, math.pi / 2, 0.0), (0.088, math.pi / 2, 0.0)]


def _panda_dh(tool_rotation):
    rows = [dict(type="revolute", a=a, alpha=alpha, d=d, mass=1.0, inertia=[0.01, 0.01, 0.01]) for a, alpha, d in PANDA_DH]
    return from_dh(rows, convention="modified", tool_offset=(0.0, 0.0, 0.107 + 0.1034), tool_rotation=tool_rotation)


@pytest.mark.parametrize("form", ["rpy", "matrix"])
def test_a_dh_tool_rotation_is_the_same_tool_as_a_urdf_fixed_joint(form):
    """The bundled Panda (URDF: panda_hand on a fixed joint rpy = (0, 0, -pi/4) from link8, the
    tool 0.1034 m along its z) against the DH table with tool_offset and tool_rotation Rz(-pi/4)."""
    c, s = math.cos(-math.pi / 4), math.sin(-math.pi / 4)
    rotation = [0.0, 0.0, -math.pi / 4] if form == "rpy" else [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    dh, urdf = _panda_dh(rotation), panda()
    for theta in jax.random.uniform(jax.random.PRNGKey(0), (5, 7), minval=-1.5, maxval=1.5):
        R_dh, p_dh = dh.tool_pose(theta)
        R_urdf, p_urdf = urdf.tool_pose(theta)
        np.testing.assert_allclose(np.asarray(p_dh), np.asarray(p_urdf), atol=1e-12)
        np.testing.assert_allclose(np.asarray(R_dh), np.asarray(R_urdf), atol=1e-12)
    R_plain, p_plain = _panda_dh(None).tool_pose(theta)  # the rotation turns the tool, not the tool point
    np.testing.assert_allclose(np.asarray(p_plain), np.asarray(p_dh), atol=1e-15)
    assert not np.allclose(np.asarray(R_plain), np.asarray(R_dh))


def test_a_dh_scenario_takes_tool_offset_and_tool_rotation(tmp_path):
    rows = "".join(f"[[robot.joints]]\na = {a!r}\nalpha = {alpha!r}\nd = {d!r}\n" for a, alpha, d in PANDA_DH)
    (tmp_path / "s.toml").write_text('[robot]\nmodel = "dh"\nconvention = "modified"\ntool_offset = [0.0, 0.0, 0.2104]\n'
                                     f"tool_rotation = [0.0, 0.0, {-math.pi / 4!r}]\n{rows}")
    scenario, label = load_scenario(str(tmp_path / "s.toml"))
    arm, urdf = make_arm(scenario.robot, label=label), panda()
    theta = jnp.asarray([0.3, -0.5, 0.2, -1.8, 0.1, 1.2, 0.4])
    for a, b in zip(arm.tool_pose(theta), urdf.tool_pose(theta)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), atol=1e-12)
