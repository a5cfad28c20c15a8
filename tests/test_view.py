"""The pages (docs/pages.md): view.html is self-contained and light, its
body poses are the arm's forward kinematics, the downsampling keeps the ends; report.html picks
its plot by the number of swept keys, marks stopped and invalid cases and gives the command that
reruns each. No closed-loop run here but the last tests (marked slow)."""

import base64
import gzip
import json
import re
import shlex

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.geometry import FrenetFrame, Helix
from pathfollow.robots import MAX_FACES, RTR, bundled_file, file_meshes, from_dh, panda, stick_meshes, xarm7
from pathfollow.scenario import load_scenario, resolve
from pathfollow.view import (
    MAX_SAMPLES,
    page_data,
    quaternions,
    report_data,
    report_kind,
    rerun_commands,
    sample_indices,
    scene,
    view_html,
)

from support import one_error_line

runner = CliRunner()


def synthetic_columns(arm, rows: int, t_end: float, seed: int = 0) -> dict:
    """Trajectory columns of a made-up motion: smooth joint paths, p = fk(theta), the foot point's
    u along the helix."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, t_end, rows)
    base = np.asarray(getattr(arm, "home", jnp.array([0.3, 0.2, 1.0])))
    theta = base + 0.3 * np.sin(np.outer(t / t_end * 2 * np.pi, rng.uniform(0.5, 2.0, arm.n_joints)))
    p = np.asarray(jax.vmap(arm.fk)(jnp.asarray(theta)))
    cols = {"t": t, **{f"theta{i + 1}": theta[:, i] for i in range(arm.n_joints)}}
    cols.update(x=p[:, 0], y=p[:, 1], z=p[:, 2], u_path=0.1 * t, q2=0.1 * np.exp(-t / 10), q3=0.05 * np.exp(-t / 10),
                e_s=-0.01 * np.exp(-t), e_2=0.1 * np.exp(-t / 10), e_3=0.05 * np.exp(-t / 10))
    return cols


HELIX = FrenetFrame(curve=Helix(radius=jnp.asarray(1.0), rise=jnp.asarray(1.0)))


def tool_point(arm, R, p):
    """The tool point from the last body's pose (the RTR: l3 along link 3's x)."""
    if isinstance(arm, RTR):
        return p[..., 2, :] + float(arm.l3) * R[..., 2, :, 0]
    offset = np.asarray(arm.tool_pos) + np.asarray(arm.tool_rot) @ np.asarray(arm.tool_offset)
    return p[..., -1, :] + np.einsum("kij,j->ki", R[..., -1, :, :], offset)


def rotation(q):
    """Rotation matrices of quaternions (w, x, y, z)."""
    w, x, y, z = np.moveaxis(np.asarray(q), -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


@pytest.mark.parametrize("rows, most", [(1, 1000), (10, 1000), (1000, 1000), (3001, 1000), (3001, 7), (100_001, 2000)])
def test_downsampling_keeps_the_ends(rows, most):
    idx = sample_indices(rows, most)
    assert idx[0] == 0 and idx[-1] == rows - 1 and len(idx) <= most and np.all(np.diff(idx) > 0)
    assert len(idx) == min(rows, most)


def test_quaternions_are_the_rotations():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[:3] = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]]  # the branches of Shepperd's method
    got = quaternions(rotation(q))
    np.testing.assert_allclose(rotation(got), rotation(q), atol=1e-13)
    assert np.all(got[:, 0] >= 0)


@pytest.mark.parametrize("make", [RTR, panda])
def test_body_poses_reproduce_the_end_effector(make):
    arm = make()
    cols = synthetic_columns(arm, 3001, 300.0)
    s = scene(arm, HELIX, cols)
    idx = sample_indices(3001)
    R = rotation(s["rotation"])
    trace = np.stack([cols["x"], cols["y"], cols["z"]], 1)[idx]
    np.testing.assert_allclose(tool_point(arm, R, s["position"]), trace, atol=1e-9)
    np.testing.assert_allclose(s["t"], cols["t"][idx])
    data = page_data(s)  # the page's numbers, rounded to 1e-6
    R_page = rotation(np.asarray(data["rotation"]))
    np.testing.assert_allclose(tool_point(arm, R_page, np.asarray(data["position"])), trace, atol=1e-5)


def test_panda_shows_its_meshes_on_its_bodies():
    arm = panda()
    meshes = file_meshes(bundled_file("panda"), arm)
    assert {m.body for m in meshes} == set(range(-1, 7))
    assert sum(len(m.faces) for m in meshes) > 1500  # the meshes, not boxes
    R, p = (np.asarray(x) for x in arm.body_poses(arm.home))
    world = np.concatenate([m.vertices if m.body < 0 else m.vertices @ R[m.body].T + p[m.body] for m in meshes])
    tool = np.asarray(arm.fk(arm.home))
    lo, hi = world.min(0), world.max(0)
    assert np.all(lo - 0.1 < tool) and np.all(tool < hi + 0.1) and 0.6 < hi[2] < 1.0  # about 0.8 m tall at home


def test_large_meshes_are_decimated():
    meshes = file_meshes(bundled_file("xarm7"), xarm7())
    assert len(meshes) == 8 and max(len(m.faces) for m in meshes) <= MAX_FACES
    assert all(np.all(m.faces < len(m.vertices)) for m in meshes)


MJCF = """<mujoco>
  <worldbody>
    <geom name="floor-box" type="box" size="0.2 0.2 0.02"/>
    <body name="upper" pos="0 0 0.1">
      <joint name="j1" type="hinge" axis="0 0 1"/>
      <inertial pos="0.2 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <geom name="upper-look" type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" contype="0" conaffinity="0"/>
      <geom name="upper-hit" type="box" size="0.2 0.04 0.04" pos="0.2 0 0"/>
      <body name="lower" pos="0.4 0 0">
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <inertial pos="0.15 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
        <geom name="lower-look" type="cylinder" fromto="0 0 0 0.3 0 0" size="0.02" contype="0" conaffinity="0"/>
        <body name="tip" pos="0.3 0 0">
          <joint name="j3" type="slide" axis="1 0 0"/>
          <inertial pos="0 0 0" mass="0.1" diaginertia="0.001 0.001 0.001"/>
          <geom name="tip-look" type="sphere" size="0.03" contype="0" conaffinity="0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""


def test_an_mjcf_shows_its_visual_geoms_in_their_bodies(tmp_path):
    from pathfollow.robots import from_mjcf

    path = tmp_path / "arm.xml"
    path.write_text(MJCF)
    arm = from_mjcf(path, "tip")
    meshes = file_meshes(path, arm)
    assert [(m.name, m.body) for m in meshes] == [("upper-look", 0), ("lower-look", 1), ("tip-look", 2)]
    upper = meshes[0].vertices  # the capsule from the joint along x, in its body's frame
    np.testing.assert_allclose([upper[:, 0].min(), upper[:, 0].max()], [-0.03, 0.43], atol=1e-9)
    np.testing.assert_allclose(np.abs(meshes[2].vertices).max(0), [0.03, 0.03, 0.03], atol=1e-9)


def test_an_arm_without_geometry_gets_capsules():
    rows = [dict(type="revolute", a=0.0, alpha=np.pi / 2, d=0.3, theta=0.0, mass=1.0, com=[0, 0, 0],
                 inertia=np.eye(3).tolist()),
            dict(type="revolute", a=0.4, alpha=0.0, d=0.0, theta=0.0, mass=1.0, com=[0, 0, 0], inertia=np.eye(3).tolist()),
            dict(type="revolute", a=0.3, alpha=0.0, d=0.0, theta=0.0, mass=1.0, com=[0, 0, 0], inertia=np.eye(3).tolist())]
    arm = from_dh(rows)
    meshes = stick_meshes(arm)
    assert [m.body for m in meshes] == [-1, 0, 1, 2] and all(len(m.faces) > 0 for m in meshes)


def page_parts(text: str) -> tuple[dict, str]:
    data = json.loads(re.search(r'<script type="application/json" id="pathfollow-data">(.*?)</script>', text, re.S).group(1))
    gz = re.search(r'<script type="application/octet-stream" id="plotly-gz">(.*?)</script>', text, re.S).group(1)
    return data, gzip.decompress(base64.b64decode(gz)).decode("utf-8")


def test_the_page_is_self_contained_and_a_300_s_run_stays_light():
    from plotly.offline import get_plotlyjs

    arm = RTR()
    s = scene(arm, HELIX, synthetic_columns(arm, 3001, 300.0), title="paper-linear: rtr")
    text = view_html(s)
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", text, re.I)  # nothing fetched
    assert "<link" not in text and not re.search(r"<script[^>]*\ssrc=", text)
    data, plotly = page_parts(text)
    assert plotly == get_plotlyjs()  # the installed package's plotly.js, whole
    assert len(data["t"]) == MAX_SAMPLES and data["t"][0] == 0 and data["t"][-1] == 300
    assert len(text.encode()) < 2.6e6, f"{len(text.encode()) / 1e6:.2f} MB"  # plotly.js (~1.9 MB inlined) + the run
    panda_page = view_html(scene(panda(), HELIX, synthetic_columns(panda(), 3001, 300.0), robot=load_scenario("panda-helix")[0].robot))
    assert len(panda_page.encode()) < 3.2e6, f"{len(panda_page.encode()) / 1e6:.2f} MB"


# -- the sweep's report -----------------------------------------------------------------------


def table(keys: dict, statuses=None) -> dict:
    """A metrics table: the product of the keys' values, two metrics."""
    grids = np.meshgrid(*keys.values(), indexing="ij")
    n = grids[0].size
    out = {"case": np.arange(n), **{k: g.ravel() for k, g in zip(keys, grids)}}
    status = np.array(statuses if statuses is not None else ["done"] * n, dtype=object)
    out.update(status=status, event=np.where(status == "done", "", "tube"), reason=np.where(status == "done", "", "why"))
    out["final_e_2"] = np.where(status == "invalid", np.nan, np.linspace(1e-3, 1e-6, n))
    out["peak_u1"] = np.linspace(1.0, 2.0, n)
    return out


def test_report_picks_its_plot_by_the_number_of_keys():
    assert report_kind(["controller.kp"], table({"controller.kp": [0.02, 0.05, 0.1]})) == "scatter"
    two = table({"controller.kp": [0.02, 0.05], "controller.kd": [30.0, 50.0, 70.0]})
    assert report_kind(["controller.kp", "controller.kd"], two) == "heatmap"
    sampled = {**two, "controller.kd": np.array([30.0, 31.0, 32.0, 33.0, 34.0, 35.0])}  # --samples: no grid
    assert report_kind(["controller.kp", "controller.kd"], sampled) == "scatter2"
    keys = {"controller.kp": [0.02, 0.05], "controller.kd": [30.0, 50.0], "initial.s0": [0.0, 1.0]}
    assert report_kind(list(keys), table(keys)) == "parcoords"


def test_report_marks_stopped_and_invalid_cases_and_reruns_each():
    scenario, label = load_scenario("paper-linear")
    scenario = resolve(scenario, 3, label)
    keys = {"controller.kp": [0.02, 0.05], "initial.offset[1]": [0.1, 2.5]}
    t = table(keys, ["done", "invalid", "stopped", "invalid"])
    commands = rerun_commands("paper-linear", ["simulation.t_end=30"], scenario, list(keys), t)
    data = report_data(t, list(keys), commands, "sweep")
    assert data["kind"] == "heatmap" and data["status"] == ["done", "invalid", "stopped", "invalid"]
    assert data["columns"]["final_e_2"][1] is None and data["metrics"] == ["final_e_2", "peak_u1"]
    assert commands[1] == ("pathfollow run paper-linear --set simulation.t_end=30 --set controller.kp=0.02 "
                           "--set 'initial.offset=[0.1, 2.5]' --out out/case-1")
    for i, command in enumerate(commands):  # each command's --set items make its case
        words = shlex.split(command)
        items = [words[j + 1] for j, w in enumerate(words) if w == "--set"]
        case, _ = load_scenario("paper-linear", items)
        assert case.controller.kp == [t["controller.kp"][i]] * 3 and case.initial.offset[1] == t["initial.offset[1]"][i]
        assert case.initial.offset[0] == 0.1 and case.simulation.t_end == 30


# -- the command line (short closed-loop runs) ----------------------------------------------------


@pytest.mark.slow
def test_view_rewrites_the_page_of_a_run_and_refuses_a_folder_without_one(tmp_path, monkeypatch):
    out = tmp_path / "run"
    res = runner.invoke(app, ["run", "paper-linear", "--out", str(out), "--no-view", "--set", "simulation.t_end=5"])
    assert res.exit_code == 0, res.output
    assert not (out / "view.html").exists()
    opened = []
    monkeypatch.setattr("webbrowser.open", opened.append)
    res = runner.invoke(app, ["view", str(out)])
    assert res.exit_code == 0, res.output
    assert opened == [(out / "view.html").resolve().as_uri()]
    data, _ = page_parts((out / "view.html").read_text(encoding="utf-8"))
    csv = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    np.testing.assert_allclose(data["t"], csv["t"], atol=1e-6)
    np.testing.assert_allclose(data["trace"], np.stack([csv["x"], csv["y"], csv["z"]], 1), atol=1e-6)
    assert data["title"].startswith("paper-linear") and data["frame_name"] == "frenet"
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "summary.json").write_text("{}")
    res = runner.invoke(app, ["view", str(empty), "--no-open"])
    line = one_error_line(res, f"error: {empty}", "trajectory.csv", "scenario.toml")
    assert res.stdout == "" and "summary.json" not in line
    assert not (empty / "view.html").exists()


@pytest.mark.parametrize("name", ["waypoints", "line"])
def test_a_transported_frame_is_the_frames_own(name):
    from pathfollow.scenario import build_loop
    from pathfollow.view import transported_normals

    scenario, label = load_scenario(name)
    frame = build_loop(scenario, label)[1].controller.kinematic.frame
    lo, hi = frame.curve.domain()
    u = np.linspace(lo, hi, 25)
    exact = np.asarray(jax.vmap(frame.init_state)(jnp.asarray(u)))  # dN1/du = -(N1, dT/du) T by Dopri8
    np.testing.assert_allclose(transported_normals(frame, u), exact, atol=1e-6)


def test_a_case_is_written_as_its_leaves():
    """A rerun command sets each leaf a case changes, whole, by its name (`scenario.case_items`):
    two entries of one list are one item, the payload's mass and com two of its leaves."""
    from pathfollow.scenario import NUMBERS, case_items

    scenario, label = load_scenario("panda-helix")
    scenario = resolve(scenario, 7, label)
    items = case_items(scenario, {"plant.payload.mass": 1.5, "plant.payload.com[2]": 0.05, "controller.kd[1]": 3.0,
                                  "controller.kd[6]": 0.5, "controller.kp": 0.2}, compact=True)
    kd = list(scenario.controller.kd)
    kd[1], kd[6] = 3.0, 0.5
    assert items == ["plant.payload.mass=1.5", "plant.payload.com=[0.0, 0.0, 0.05]", f"controller.kd={kd!r}",
                     "controller.kp=0.2"]
    assert {item.partition("=")[0] for item in items} <= {number.key for number in NUMBERS}
    case, _ = load_scenario("panda-helix", items)
    assert case.plant.payload.mass == 1.5 and list(case.plant.payload.com) == [0.0, 0.0, 0.05] and case.controller.kd == kd


# -- a mobile base: the floor it drives on ------------------------------------------------------------
def mobile_columns(drive, rows: int = 200, t_end: float = 10.0) -> dict:
    """Columns of a made-up motion of a mobile manipulator: the base along an arc (x_base, y_base,
    phi_base), the wheels and joints moving, p = fk(q)."""
    t = np.linspace(0.0, t_end, rows)
    q = np.tile(np.asarray(drive.home), (rows, 1))
    q[:, 0], q[:, 1], q[:, 2] = 2.0 * np.sin(0.2 * t), 2.0 * (1 - np.cos(0.2 * t)) - 0.7, 0.2 * t
    q[:, 3:] += 0.3 * np.sin(np.outer(t, np.linspace(0.5, 1.5, drive.n_coordinates - 3)))
    p = np.asarray(jax.vmap(drive.fk)(jnp.asarray(q)))
    cols = {"t": t, "x_base": q[:, 0], "y_base": q[:, 1], "phi_base": q[:, 2],
            **{f"theta{i + 1}": q[:, 3 + i] for i in range(drive.n_joints)}}
    cols.update(x=p[:, 0], y=p[:, 1], z=p[:, 2], u_path=0.1 * t, q2=0.01 + 0 * t, q3=0.01 + 0 * t,
                e_s=0 * t, e_2=0.01 + 0 * t, e_3=0.01 + 0 * t)
    return cols


def test_a_mobile_base_moves_on_a_floor_grid_and_a_fixed_arm_has_none():
    """The page of a mobile manipulator has the floor (z = 0) as a grid of 1/2/5 x 10^k m under the
    base's and the tool's traces, and the base's trace on it; the scene's box holds the floor; a
    fixed arm's page has no floor."""
    from pathfollow.robots import differential_drive
    from pathfollow.view import nice_step

    assert [nice_step(s, 10) for s in (1.0, 3.0, 7.0, 0.04, 12.0)] == [0.1, 0.5, 1.0, 0.005, 2.0]
    arm = from_dh([dict(type="revolute", d=0.3, alpha=np.pi / 2, mass=1.0), dict(type="revolute", a=0.4, mass=1.0),
                   dict(type="revolute", a=0.3, mass=0.5)])
    drive = differential_drive(arm, wheel_radius=0.1, track=0.5, base_mass=20.0, mount_xyz=(0.1, 0.0, 0.3))
    cols = mobile_columns(drive)
    s = scene(drive, HELIX, cols)
    text = view_html(s)
    data, _ = page_parts(text)
    floor = data["floor"]
    assert floor is not None and "floor (grid" in text
    step = floor["step"]
    for key in ("x", "y"):
        lines = np.asarray(floor[key])
        np.testing.assert_allclose(np.diff(lines), step, rtol=1e-9)  # evenly spaced ...
        np.testing.assert_allclose(lines / step, np.round(lines / step), atol=1e-6)  # ... on multiples of the step
        for values in (cols[f"{key}_base"], cols[key]):  # under the base and the tool, with a margin
            assert lines[0] <= values.min() - 0.5 and lines[-1] >= values.max() + 0.5
    assert 8 <= max(len(floor["x"]), len(floor["y"])) <= 2 * 12 + 1
    base = np.asarray(data["base_trace"])
    np.testing.assert_allclose(base[:, 0], cols["x_base"][: len(base)], atol=1e-6)
    np.testing.assert_allclose(base[:, 2], 0.0)
    lo, hi = data["bounds"]
    assert lo[2] <= 0.0 <= hi[2] and lo[0] <= floor["lo"][0] and hi[1] >= floor["hi"][1]
    # the base's body moves with x_base, y_base, phi_base: its position is (x_base, y_base, 0)
    np.testing.assert_allclose(np.asarray(s["position"])[:, 2, :2], np.stack([cols["x_base"], cols["y_base"]], 1), atol=1e-12)
    fixed = page_parts(view_html(scene(RTR(), HELIX, synthetic_columns(RTR(), 50, 5.0))))[0]
    assert fixed["floor"] is None and fixed["base_trace"] is None


NODE_STUB = r"""
const fs = require("fs");
const [script, data] = [fs.readFileSync(process.argv[2], "utf8"), fs.readFileSync(process.argv[3], "utf8")];
const els = {};
const el = id => els[id] || (els[id] = {id, textContent: data, dataset: {}, checked: false, value: "0",
                                        addEventListener() {}, add() {}, on() {}});
global.document = {getElementById: el, title: "", body: {dataset: {}}};
global.Option = function () {};
global.performance = {now: () => 0};
global.requestAnimationFrame = () => {};
let plotted = null;
global.Plotly = {newPlot(div, traces) { if (div.id === "arm-view") plotted = traces; }, restyle() {}, relayout() {}, update() {}};
global.loadPlotly = () => ({then(f) { f(); return {catch() {}}; }});
eval(script);
console.log(JSON.stringify({ready: document.body.dataset.ready, traces: plotted.map(t => ({name: t.name, x: t.x, y: t.y, z: t.z}))}));
"""


@pytest.mark.parametrize("mobile", [True, False])
def test_the_pages_script_draws_the_floor_of_a_mobile_base(tmp_path, mobile):
    """view.html's script run by Node (plotly and the DOM stubbed): for a mobile base it draws the
    floor grid (one segment per grid line, at z = 0, spanning the floor's box) and the base's
    trace; a fixed arm's page draws neither. (The real browser: tests/test_view_browser.py.)"""
    import shutil
    import subprocess

    node = shutil.which("node")
    if node is None:
        pytest.skip("no Node.js to run the page's script (apt install nodejs)")
    from pathfollow.robots import differential_drive

    if mobile:
        arm = from_dh([dict(type="revolute", d=0.3, alpha=np.pi / 2, mass=1.0), dict(type="revolute", a=0.4, mass=1.0),
                       dict(type="revolute", a=0.3, mass=0.5)])
        drive = differential_drive(arm, wheel_radius=0.1, track=0.5, base_mass=20.0, mount_xyz=(0.1, 0.0, 0.3))
        data = page_data(scene(drive, HELIX, mobile_columns(drive)))
    else:
        data = page_data(scene(RTR(), HELIX, synthetic_columns(RTR(), 50, 5.0)))
    from importlib import resources

    page = (resources.files("pathfollow.view") / "view.html").read_text(encoding="utf-8")
    script = re.findall(r"<script>(.*?)</script>", page, re.S)[-1]
    (tmp_path / "view.js").write_text(script)
    (tmp_path / "data.json").write_text(json.dumps(data))
    (tmp_path / "stub.js").write_text(NODE_STUB)
    out = subprocess.run([node, str(tmp_path / "stub.js"), str(tmp_path / "view.js"), str(tmp_path / "data.json")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    drawn = json.loads(out.stdout.splitlines()[-1])
    assert drawn["ready"] == "1"
    names = [t["name"] for t in drawn["traces"]]
    if not mobile:
        assert not any(n.startswith("floor") for n in names) and "base (x, y)" not in names
        return
    floor = next(t for t in drawn["traces"] if t["name"].startswith("floor"))
    F = data["floor"]
    assert floor["name"] == f"floor (grid {F['step']} m)"
    assert len(floor["x"]) == 3 * (len(F["x"]) + len(F["y"]))  # two ends and a gap per line
    assert all(z in (0, None) for z in floor["z"])
    xs = [v for v in floor["x"] if v is not None]
    assert min(xs) == F["lo"][0] and max(xs) == F["hi"][0]
    base = next(t for t in drawn["traces"] if t["name"] == "base (x, y)")
    assert base["x"] == [p[0] for p in data["base_trace"]]
