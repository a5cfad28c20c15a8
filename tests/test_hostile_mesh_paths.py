"""Hostile input, meshes from elsewhere (issue 25, item 5): an arm file's mesh that lies outside
the arm's folder (`../x.obj`, `file://`, an absolute path, a `meshdir`, a link, a package:// path
that climbs out of its package) is refused: view.html is a page made to be sent to others, and it
must not embed a file the scenario's folder does not hold. The allowed folders: the arm file's
own, or its ROS package's (the folder with package.xml), and for `package://<name>/` the package
folder it resolves to. Each case: exit 2, one `error:` line naming the key, the mesh and the
folder, nothing written, no traceback."""

import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.robots import ArmFileError, file_meshes, from_mjcf, from_urdf, mesh_root, resolve_mesh

from support import one_error_line

runner = CliRunner()

OBJ = "v 0.123456 0 0\nv 0 0.654321 0\nv 0 0 0.5\nv 0 0 0\nf 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n"  # a tetrahedron
INERTIAL = ('<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
            "</inertial>")


def urdf(mesh: str) -> str:
    return (f'<robot name="r"><link name="base"/><link name="l1">{INERTIAL}<collision><geometry>'
            f'<mesh filename="{mesh}"/></geometry></collision></link>'
            '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>'
            '<limit lower="-1" upper="1" effort="10" velocity="1"/></joint></robot>')


def mjcf(mesh: str, meshdir: str = "", inertial: bool = True) -> str:
    compiler = f'<compiler meshdir="{meshdir}"/>' if meshdir else ""
    body_inertia = '<inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>' if inertial else ""
    return (f'<mujoco>{compiler}<asset><mesh name="m" file="{mesh}"/></asset><worldbody><body name="l1">'
            f'<joint name="j1" type="hinge" axis="0 0 1"/>{body_inertia}<geom type="mesh" mesh="m"/>'
            '</body></worldbody></mujoco>')


@pytest.fixture
def layout(tmp_path):
    """tmp/outside/x.obj (the file that must not leak) and tmp/ws/arm_pkg/ (a ROS package: package.xml,
    urdf/, meshes/ink.obj) with a scenario in it."""
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "x.obj").write_text(OBJ)
    pkg = tmp_path / "ws" / "arm_pkg"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    (pkg / "package.xml").write_text("<package><name>arm_pkg</name></package>")
    (pkg / "meshes" / "ink.obj").write_text(OBJ)
    return tmp_path


# name: (arm file name under arm_pkg/, its text given the outside mesh's absolute path)
CASES = {
    "../ out of the package": ("urdf/arm.urdf", lambda x: urdf("../../../outside/x.obj")),
    "file://": ("urdf/arm.urdf", lambda x: urdf(f"file://{x}")),
    "absolute path": ("urdf/arm.urdf", lambda x: urdf(str(x))),
    "package:// climbing out": ("urdf/arm.urdf", lambda x: urdf("package://arm_pkg/../../outside/x.obj")),
    "a link to outside": ("urdf/arm.urdf", lambda x: urdf("../meshes/link.obj")),
    "MJCF: meshdir outside": ("arm.xml", lambda x: mjcf("x.obj", meshdir=str(x.parent))),
    "MJCF: absolute, inertia from it": ("arm.xml", lambda x: mjcf(str(x), inertial=False)),
}


@pytest.mark.parametrize("name, text", list(CASES.values()), ids=list(CASES))
def test_a_mesh_outside_the_arms_folder_is_refused(layout, name, text):
    pkg = layout / "ws" / "arm_pkg"
    (pkg / "meshes" / "link.obj").symlink_to(layout / "outside" / "x.obj")
    arm = pkg / name
    arm.write_text(text(layout / "outside" / "x.obj"))
    model = "urdf" if name.endswith(".urdf") else "mjcf"
    scenario = pkg / "s.toml"
    scenario.write_text(f'[robot]\nmodel = "{model}"\nfile = "{name}"\nend_effector = "l1"\n')
    before = sorted(layout.rglob("*"))
    out = pkg / "out"
    res = runner.invoke(app, ["run", str(scenario), "--out", str(out)])
    one_error_line(res, "[robot] file", str(arm), "mesh '", "lies outside", str(pkg))
    assert "Traceback" not in res.output and "0.123456" not in res.output
    assert not out.exists() and sorted(layout.rglob("*")) == before


def test_meshes_inside_the_folder_or_the_package_are_read_and_shown(layout):
    """A ROS package's urdf/ names ../meshes/ (the package's folder holds package.xml); an MJCF
    beside its mesh; both are embedded."""
    pkg = layout / "ws" / "arm_pkg"
    assert mesh_root(pkg / "urdf" / "arm.urdf") == pkg.resolve()
    for name, text in (("urdf/arm.urdf", urdf("../meshes/ink.obj")), ("urdf/p.urdf", urdf("package://arm_pkg/meshes/ink.obj")),
                       ("meshes/arm.xml", mjcf("ink.obj", inertial=False))):
        path = pkg / name
        path.write_text(text)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            arm = (from_urdf if name.endswith(".urdf") else from_mjcf)(path, "l1")
        meshes = file_meshes(path, arm)
        assert len(meshes) == 1 and meshes[0].faces.shape == (4, 3), name
        extent = meshes[0].vertices.max(0) - meshes[0].vertices.min(0)  # in the body's frame, as in the file
        np.testing.assert_allclose(extent, [0.123456, 0.654321, 0.5], atol=1e-6, err_msg=name)


def test_resolve_mesh_never_returns_a_file_outside(layout):
    arm = layout / "ws" / "arm_pkg" / "urdf" / "arm.urdf"
    x = layout / "outside" / "x.obj"
    for ref in ("../../../outside/x.obj", f"file://{x}", str(x), "package://outside/x.obj",
                "package://arm_pkg/../../outside/x.obj"):
        assert resolve_mesh(arm, ref) is None, ref
    assert resolve_mesh(arm, "package://arm_pkg/meshes/ink.obj") == layout / "ws" / "arm_pkg" / "meshes" / "ink.obj"


def test_the_library_refuses_too(layout):
    arm = layout / "ws" / "arm_pkg" / "urdf" / "arm.urdf"
    arm.write_text(urdf(str(layout / "outside" / "x.obj")))
    with pytest.raises(ArmFileError, match="lies outside"):
        from_urdf(arm, "l1")


@pytest.mark.parametrize("include", ["../../outside/inc.xml", "ABSOLUTE", "file://ABSOLUTE"])
def test_an_mjcf_include_from_outside_the_arms_folder_is_refused(layout, include):
    """An MJCF's <include file=...> reads another file into the arm (MuJoCo merges it): only from
    the arm's folder, as its meshes."""
    outside = layout / "outside" / "inc.xml"
    outside.write_text('<mujoco><compiler angle="radian"/></mujoco>')
    include = include.replace("ABSOLUTE", str(outside))
    arm = layout / "ws" / "arm.xml"
    arm.write_text(f'<mujoco><include file="{include}"/><worldbody><body name="l1"><joint name="j1" type="hinge"/>'
                   '<inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/></body></worldbody></mujoco>')
    with pytest.raises(ArmFileError, match="lies outside"):
        from_mjcf(arm, end_effector="l1")
    (arm.parent / "inc.xml").write_text('<mujoco><compiler angle="radian"/></mujoco>')
    arm.write_text(arm.read_text().replace(f'file="{include}"', 'file="inc.xml"'))
    assert from_mjcf(arm, end_effector="l1").n_joints == 1  # one beside it is read
