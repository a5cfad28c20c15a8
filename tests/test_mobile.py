"""Issue 22: a nonholonomic mobile manipulator - a differential-drive base of class (2,0) carrying
an arm, its constraints eliminated (Lagrange-d'Alembert; docs/mobile-manipulator.md).

The reduced model's identities by automatic differentiation; an independent check of M_r and the
bias against Pinocchio (the Panda's URDF on a planar base built in Pinocchio, G and G' written
here by hand from the constraint equations); a closed-loop run (the path errors decay at K_p
while the base moves, the constraint residual, V never increasing); bad input."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hostile import one_line
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.robots import BaseError, DifferentialDrive, differential_drive, from_dh

runner = CliRunner()
I3 = [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]
BASE = dict(wheel_radius=0.1, track=0.5, base_mass=20.0, base_inertia=(0.5, 0.6, 0.8), base_com=(-0.05, 0.01, 0.2),
            wheel_mass=1.0, wheel_inertia=(0.002, 0.005, 0.002), mount_xyz=(0.1, 0.02, 0.3), mount_rpy=(0.0, 0.0, 0.3))


def small_arm():
    """An elbow arm of three revolute joints (a DH table), its links with mass and inertia."""
    return from_dh([dict(type="revolute", d=0.3, alpha=math.pi / 2, mass=1.0, com=[0, -0.1, 0], inertia=I3),
                    dict(type="revolute", a=0.4, mass=1.0, com=[-0.2, 0, 0], inertia=I3),
                    dict(type="revolute", a=0.3, mass=0.5, com=[-0.15, 0, 0], inertia=I3)])


@pytest.fixture(scope="module")
def mobile() -> DifferentialDrive:
    return differential_drive(small_arm(), **BASE)


def random_states(model, count, seed=0):
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-2.0, 2.0, (count, model.n_coordinates))
    ETA = rng.uniform(-1.5, 1.5, (count, model.n_joints))
    return jnp.asarray(Q), jnp.asarray(ETA)


def test_sizes_and_the_constraints(mobile):
    assert (mobile.n_joints, mobile.n_coordinates, mobile.n_arm) == (5, 8, 3)
    for q, eta in zip(*(np.asarray(x) for x in random_states(mobile, 5))):
        A, G = np.asarray(mobile.constraint_matrix(q)), np.asarray(mobile.G(q))
        assert A.shape == (3, 8) and G.shape == (8, 5)
        assert np.abs(A @ G).max() < 1e-15  # G spans the null space of A ...
        assert np.linalg.matrix_rank(np.vstack([A, G.T])) == 8  # ... all of it
        obs = mobile.observables(q, eta)
        # the base's rates by the textbook formulas
        r, b = 0.1, 0.5
        assert float(obs["v_base"]) == pytest.approx(r * (eta[0] + eta[1]) / 2, abs=1e-15)
        assert float(obs["omega_base"]) == pytest.approx(r * (eta[0] - eta[1]) / b, abs=1e-15)
        assert float(obs["constraint_residual"]) < 1e-15


def test_the_jacobian_is_the_tool_velocity_along_the_constraints(mobile):
    for q, eta in zip(*random_states(mobile, 4, seed=1)):
        _, p_dot = jax.jvp(mobile.fk, (q,), (mobile.configuration_rate(q, eta),))
        np.testing.assert_allclose(mobile.jacobian(q) @ eta, p_dot, atol=1e-14)


def test_reduced_model_identities(mobile):
    """M_r symmetric positive definite; M_r' - 2 C_r skew-symmetric (M_r' by a jvp of M_r along
    q' = G eta); C_r eta + D_r the bias; the reference torque linear in the inertial parameters."""
    for q, eta in zip(*random_states(mobile, 5, seed=2)):
        M = np.asarray(mobile.mass_matrix(q))
        np.testing.assert_allclose(M, M.T, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() > 0
        M_dot = np.asarray(jax.jvp(mobile.mass_matrix, (q,), (mobile.configuration_rate(q, eta),))[1])
        C = np.asarray(mobile.coriolis(q, eta))
        S = M_dot - 2 * C
        assert np.abs(S + S.T).max() < 1e-13 * max(1.0, np.abs(M_dot).max())
        np.testing.assert_allclose(mobile.bias(q, eta), C @ eta + mobile.gravity(q), atol=1e-13)
        v, a = eta[::-1], jnp.sin(eta)
        pi = mobile.inertial_parameters()
        Y = jax.jacfwd(lambda p: mobile.reference_torque(q, eta, v, a, p))(pi)
        np.testing.assert_allclose(Y @ pi, mobile.reference_torque(q, eta, v, a), atol=1e-12)
        np.testing.assert_allclose(mobile.reference_torque(q, eta, v, a), M @ a + C @ v + mobile.gravity(q), atol=1e-12)
    # the floor is level: no gravity on the base or the wheels, whatever the pose
    assert np.abs(np.asarray(mobile.gravity(q))[:2]).max() < 1e-14


def test_the_energy_balances_with_no_torque(mobile):
    """Lagrange-d'Alembert: the constraint forces do no work, so with tau = 0 the total energy
    (kinetic 1/2 eta^T M_r eta plus the arm's potential) is constant along the reduced dynamics."""
    tree = mobile.tree
    g = tree.gravity_vector

    def energy(q, eta):
        R, p = tree.body_poses(q)
        com = p + jnp.einsum("nij,nj->ni", R, tree.com)
        return 0.5 * eta @ mobile.mass_matrix(q) @ eta - jnp.sum(tree.mass * (com @ g))

    def f(y):
        q, eta = y
        return mobile.configuration_rate(q, eta), mobile.forward_dynamics(q, eta, jnp.zeros(mobile.n_joints))

    q, eta = (x[0] for x in random_states(mobile, 1, seed=3))
    y, h, e0 = (q, eta), 1e-3, float(energy(q, eta))

    @jax.jit
    def rk4(y):
        add = lambda y, k, c: jax.tree.map(lambda a, b: a + c * b, y, k)  # noqa: E731
        k1 = f(y)
        k2 = f(add(y, k1, h / 2))
        k3 = f(add(y, k2, h / 2))
        k4 = f(add(y, k3, h))
        return jax.tree.map(lambda a, b, c, d, e: a + h / 6 * (b + 2 * c + 2 * d + e), y, k1, k2, k3, k4)

    for _ in range(300):
        y = rk4(y)
    assert abs(float(energy(*y)) - e0) < 1e-9 * max(1.0, abs(e0))
    assert np.abs(np.asarray(mobile.constraint_matrix(y[0]) @ mobile.configuration_rate(*y))).max() < 1e-14


# -- against Pinocchio: the Panda's URDF on a planar base, the platform by hand ----------------------
pin = pytest.importorskip("pinocchio")


def pinocchio_mobile(arm, path, base):
    """Pinocchio's model of the unconstrained system: prismatic x, prismatic y, revolute z (the base
    body), two revolute wheels on it, the arm's URDF (fingers locked) appended at the mount."""
    full = pin.buildModelFromUrdf(str(path))
    lock = [full.getJointId(n) for n in full.names[1:] if n not in arm.joint_names]
    arm_model = pin.buildReducedModel(full, lock, pin.neutral(full))
    # the arm's root link (fixed to the base) is not part of a TreeArm; its mass belongs in base_mass
    arm_model.inertias[0] = pin.Inertia.Zero()
    model = pin.Model()
    jx = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x")
    jy = model.addJoint(jx, pin.JointModelPY(), pin.SE3.Identity(), "y")
    jz = model.addJoint(jy, pin.JointModelRZ(), pin.SE3.Identity(), "phi")
    model.appendBodyToJoint(jz, pin.Inertia(base["base_mass"], np.asarray(base["base_com"]),
                                            np.diag(base["base_inertia"])), pin.SE3.Identity())
    r, b = base["wheel_radius"], base["track"]
    for name, y in (("wheel_right", -b / 2), ("wheel_left", b / 2)):
        j = model.addJoint(jz, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.0, y, r])), name)
        model.appendBodyToJoint(j, pin.Inertia(base["wheel_mass"], np.zeros(3), np.diag(base["wheel_inertia"])),
                                pin.SE3.Identity())
    mount_frame = model.addFrame(pin.Frame("mount", jz, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    yaw = base["mount_rpy"][2]
    Rm = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1.0]])
    model = pin.appendModel(model, arm_model, mount_frame, pin.SE3(Rm, np.asarray(base["mount_xyz"])))
    assert tuple(model.names[1:]) == ("x", "y", "phi", "wheel_right", "wheel_left", *arm.joint_names)
    fid = model.getFrameId(arm.tool_body)
    frame = model.frames[fid]
    tool = model.addFrame(pin.Frame("tool", frame.parentJoint, fid,
                                    frame.placement * pin.SE3(np.eye(3), np.asarray(arm.tool_offset)), pin.FrameType.OP_FRAME))
    return model, tool


def by_hand(q, r, b, n):
    """G(q) and G'(q, q') from the constraints -sin(phi) x' + cos(phi) y' = 0,
    cos(phi) x' + sin(phi) y' +- (b/2) phi' = r psi'_R,L (numpy, not the package's)."""
    phi = q[2]
    G = np.zeros((5 + n, 2 + n))
    G[0, :2] = r / 2 * math.cos(phi)
    G[1, :2] = r / 2 * math.sin(phi)
    G[2, :2] = r / b, -r / b
    G[3:, :] = np.eye(2 + n)

    def G_dot(phi_dot):
        D = np.zeros_like(G)
        D[0, :2] = -r / 2 * math.sin(phi) * phi_dot
        D[1, :2] = r / 2 * math.cos(phi) * phi_dot
        return D

    return G, G_dot


def test_reduced_dynamics_agree_with_pinocchio():
    from pathfollow.robots import bundled_file, panda

    arm = panda()
    mobile = differential_drive(arm, **BASE)
    model, tool = pinocchio_mobile(arm, bundled_file("panda"), BASE)
    data = model.createData()
    Q, ETA = random_states(mobile, 5, seed=4)
    ours = jax.jit(lambda q, e: (mobile.mass_matrix(q), mobile.bias(q, e), mobile.fk(q), mobile.jacobian(q)))
    for q, eta in zip(np.asarray(Q), np.asarray(ETA)):
        G, G_dot = by_hand(q, BASE["wheel_radius"], BASE["track"], arm.n_joints)
        dq = G @ eta
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        M_r = G.T @ M @ G
        bias_r = G.T @ (M @ G_dot(dq[2]) @ eta + pin.rnea(model, data, q, dq, np.zeros_like(q)))
        pin.framesForwardKinematics(model, data, q)
        J = pin.computeFrameJacobian(model, data, q, tool, pin.LOCAL_WORLD_ALIGNED)[:3] @ G
        M_o, b_o, p_o, J_o = (np.asarray(x) for x in ours(jnp.asarray(q), jnp.asarray(eta)))
        assert np.abs(M_o - M_r).max() < 1e-9 * max(1.0, np.abs(M_r).max())
        assert np.abs(b_o - bias_r).max() < 1e-9 * max(1.0, np.abs(bias_r).max())
        np.testing.assert_allclose(p_o, data.oMf[tool].translation, atol=1e-12)
        np.testing.assert_allclose(J_o, J, atol=1e-12)


# -- bad input ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("key, value, words", [
    ("wheel_radius", 0.0, ["wheel_radius", "greater than 0"]),
    ("track", -0.5, ["track", "greater than 0"]),
    ("wheel_rate_limit", 0.0, ["wheel_rate_limit", "greater than 0"]),
])
def test_a_bad_base_number_is_refused(key, value, words):
    def build(**numbers):
        return differential_drive(small_arm(), **{**BASE, **numbers})

    with pytest.raises(BaseError, match=key):
        build(**{key: value})


def test_a_mount_that_is_not_finite_is_refused():
    with pytest.raises(BaseError, match="mount"):
        differential_drive(small_arm(), **{**BASE, "mount_xyz": (0.0, math.nan, 0.3)})
    with pytest.raises(BaseError, match="mount"):
        differential_drive(small_arm(), **{**BASE, "mount_rpy": (math.inf, 0.0, 0.0)})


DH_ROWS = "".join(
    f'[[robot.joints]]\ntype = "revolute"\n{geometry}\nmass = 1.0\ninertia = {I3}\n'
    for geometry in ("d = 0.3\nalpha = 1.5707963267948966\ncom = [0, -0.1, 0]", "a = 0.4\ncom = [-0.2, 0, 0]",
                     "a = 0.3\ncom = [-0.15, 0, 0]"))
LINE = """
[path]
type = "line"
start = [0.7, 0.2, 0.7]
end = [3.7, 1.2, 0.7]

[reference]
s_d = "linear"
rate = 0.3

[controller]
kp = 1.0
nullspace = "posture"

[initial]
s0 = 0.0
offset = [0.02, 0.02]
seed = [0, 0, 0, 0, 0, 0.0, 0.6, -1.2]
"""


def mobile_scenario(base: str, t_end: float = 2.0) -> str:
    return (f'name = "mobile-line"\n[robot]\nmodel = "dh"\n{base}\n' + DH_ROWS + LINE
            + f"\n[simulation]\nt_end = {t_end}\noutput_dt = 0.02\n")


GOOD_BASE = ('base = "differential-drive"\nwheel_radius = 0.1\ntrack = 0.5\nbase_mass = 20.0\n'
             'base_inertia = [0.5, 0.6, 0.8]\nbase_com = [-0.05, 0.0, 0.2]\nwheel_mass = 1.0\n'
             'wheel_inertia = [0.002, 0.005, 0.002]\nmount = { xyz = [0.1, 0.0, 0.3] }')


@pytest.mark.parametrize("base, words", [
    (GOOD_BASE.replace("wheel_radius = 0.1", "wheel_radius = 0.0"), ["[robot] wheel_radius", "greater than 0"]),
    (GOOD_BASE.replace("track = 0.5", "track = -1.0"), ["[robot] track", "greater than 0"]),
    (GOOD_BASE.replace("[0.1, 0.0, 0.3]", "[0.1, nan, 0.3]"), ["[robot] mount"]),
    (GOOD_BASE + "\nwheel_rate_limit = 0.0", ["[robot] wheel_rate_limit", "greater than 0"]),
    (GOOD_BASE + "\nbase_speed_limit = -1.0", ["[robot] base_speed_limit", "greater than 0"]),
    (GOOD_BASE + "\nbase_accel_limit = 0.0", ["[robot] base_accel_limit", "greater than 0"]),
    (GOOD_BASE + "\nbase_yaw_accel_limit = -2.0", ["[robot] base_yaw_accel_limit", "greater than 0"]),
    ("base_accel_limit = 1.0", ["[robot] base_accel_limit", 'base = "differential-drive"']),
    ("wheel_radius = 0.1\ntrack = 0.5", ["[robot] wheel_radius", 'base = "differential-drive"']),
    ('base = "differential-drive"\nwheel_radius = 0.1', ["[robot] track", "needs wheel_radius and track"]),
    ('base = "differential-drive"', ["[robot] wheel_radius", "needs wheel_radius and track"]),  # a DH table: no wheels
    ('base = "omni"\nwheel_radius = 0.1\ntrack = 0.5', ["[robot] base"]),
])
def test_bad_base_input_is_one_error_line(tmp_path, base, words):
    f = tmp_path / "bad.toml"
    f.write_text(mobile_scenario(base))
    one_line(runner.invoke(app, ["run", str(f), "--out", str(tmp_path / "out")]), *words)
    assert not (tmp_path / "out").exists()


# -- a closed-loop run ----------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.long  # about 40 s of CPU, mostly compiling the loop of an 8-coordinate tree
def test_the_path_errors_decay_at_kp_while_the_base_moves(tmp_path):
    from pathfollow.scenario import build, load_scenario

    from support import Columns

    f = tmp_path / "mobile.toml"
    f.write_text(mobile_scenario(GOOD_BASE, t_end=3.0))
    built = build(*load_scenario(str(f), []))
    result = built.simulate()
    r = Columns(result)
    assert r.status == "done", r.status
    t = r.t
    # the base drives: the tool point travels 0.9 m along a line no fixed arm of 0.7 m reach follows
    assert np.hypot(r["x_base"][-1] - r["x_base"][0], r["y_base"][-1] - r["y_base"][0]) > 0.6
    assert r.peak("v_base") > 0.2
    # the constraints hold along the run (the JAX plant integrates q' = G(q) eta)
    assert r.peak("constraint_residual") <= 1e-10 and r.peak("lateral_slip") <= 1e-10
    # and the base's pose is the integral of v (cos phi, sin phi): checked on the rows (trapezoids)
    v, phi = r["v_base"], r["phi_base"]
    x = r["x_base"][0] + np.concatenate([[0.0], np.cumsum(np.diff(t) * 0.5 * (v[1:] * np.cos(phi[1:]) + v[:-1] * np.cos(phi[:-1])))])
    assert np.abs(x - r["x_base"]).max() < 1e-4
    # V = 1/2 e'^T M_r e' never increases (a matched model)
    assert np.all(np.diff(r["V"]) <= 1e-12 * max(1.0, r["V"][0]))
    # once the velocity errors have died out (K_d), |e_xi| decays as exp(-K_p t), K_p = 1
    late = t >= 1.0
    e = np.linalg.norm(np.stack([r["e_s"], r["e_2"], r["e_3"]]), axis=0)[late]
    rate = -np.polyfit(t[late], np.log(e), 1)[0]
    assert rate == pytest.approx(1.0, rel=0.05)
    # summary.json: the base's trace and its peaks, from the same columns
    from pathfollow.io import summarize

    base = summarize(result, scenario_name="mobile", state0=built.state0)["base"]
    assert base["distance"] == pytest.approx(float(np.sum(np.hypot(np.diff(r["x_base"]), np.diff(r["y_base"])))))
    assert base["peak_v"] == pytest.approx(r.peak("v_base")) and base["peak_constraint_residual"] <= 1e-10


def test_the_base_columns_are_documented():
    from pathfollow.io import MORE_DOCS
    from pathfollow.robots import BASE_OBSERVABLES

    documented = [c for d in MORE_DOCS for c in d.names.split(", ")]
    assert all(name in documented for name in BASE_OBSERVABLES)


def test_the_run_figure_has_a_top_view_of_the_base():
    import matplotlib

    matplotlib.use("Agg")
    from pathfollow.plots import run_figure

    t = np.linspace(0.0, 3.0, 31)
    cols = {"t": t, "e_s": 1e-2 * np.exp(-t), "e_2": 2e-2 * np.exp(-t), "e_3": 3e-2 * np.exp(-t), "w_nullspace": 0 * t,
            "x": np.cos(t), "y": np.sin(t), "z": 0.6 + 0 * t, "r_x": np.cos(t), "r_y": np.sin(t), "r_z": 0.6 + 0 * t,
            "x_base": 0.5 * np.cos(t), "y_base": 0.5 * np.sin(t), "phi_base": t + np.pi / 2}
    cols.update({f"theta{i}": np.sin(i * t) for i in range(1, 6)})
    cols.update({f"u{i}": np.cos(i * t) for i in range(1, 6)})
    lower = np.concatenate([np.full(5, -np.inf), [-1.0, -2.0, -3.0]])  # q's limits: 8 coordinates, 5 joints
    fig = run_figure(cols, lower=lower, upper=-lower)
    titles = [ax.get_title() for ax in fig.axes]
    assert any(title.startswith("f – top view") for title in titles), titles
    top = next(ax for ax in fig.axes if ax.get_title().startswith("f – top view"))
    base = next(line for line in top.get_lines() if line.get_label() == "base $(x, y)$")
    np.testing.assert_allclose(base.get_xdata(), cols["x_base"])


@pytest.mark.slow
@pytest.mark.long  # about a minute of CPU: the bundled mobile-helix, shortened
def test_the_bundled_mobile_helix_goes_beyond_the_arms_reach():
    from support import Columns, run_scenario

    built, result = run_scenario("mobile-helix", ["simulation.t_end=8.0"])
    r = Columns(result)
    assert r.status == "done"
    # the arm reaches 0.3 + 0.4 + 0.3 m from its mount; the tool point ends farther than that from
    # where the mount started, so the base carried it
    mount0 = np.array([0.55, 0.1, 0.3])  # the mount (0.1 m ahead of the base) at the start, facing +y
    p_end = np.array([r.final("x"), r.final("y"), r.final("z")])
    assert np.linalg.norm(p_end - mount0) > 1.0
    assert r.peak("constraint_residual") <= 1e-10 and r.peak("lateral_slip") <= 1e-10
    e = np.linalg.norm(np.stack([r["e_s"], r["e_2"], r["e_3"]]), axis=0)
    late = r.t >= 2.0
    assert -np.polyfit(r.t[late], np.log(e[late]), 1)[0] == pytest.approx(1.0, rel=0.05)


# -- TIAGo: the platform read from its URDF --------------------------------------------------------------
def tiago_pinocchio():
    """Pinocchio's reading of the bundled TIAGo's URDF: the wheels, the torso and the arm free, the
    rest locked at 0 (head and hand merged into their parents, the links fixed to the root into the
    universe's inertia)."""
    from pathfollow.robots import tiago_file

    full = pin.buildModelFromUrdf(str(tiago_file()))
    keep = {"wheel_right_joint", "wheel_left_joint", "torso_lift_joint", *(f"arm_{i}_joint" for i in range(1, 8))}
    lock = [full.getJointId(n) for n in full.names[1:] if n not in keep]
    return pin.buildReducedModel(full, lock, pin.neutral(full))


def test_tiagos_platform_is_read_from_its_urdf():
    """Wheel radius, track, the wheels' and the base's inertia as `platform_from_urdf` reads them,
    against Pinocchio's reading of the same file (the wheel joints' placements, the wheel bodies'
    inertia, the universe's inertia: every link fixed to the root)."""
    from pathfollow.robots import platform_from_urdf, tiago, tiago_file

    arm = tiago()
    assert arm.joint_names == ("torso_lift_joint", *(f"arm_{i}_joint" for i in range(1, 8)))
    got = platform_from_urdf(tiago_file(), arm.joint_names)
    model = tiago_pinocchio()
    right, left = (model.getJointId(n) for n in ("wheel_right_joint", "wheel_left_joint"))
    pr, pl = model.jointPlacements[right].translation, model.jointPlacements[left].translation
    assert got["track"] == pytest.approx(pl[1] - pr[1], abs=1e-12) and got["track"] == pytest.approx(0.4044)
    assert got["wheel_radius"] == pytest.approx(0.0985) and pr[2] == pytest.approx(got["wheel_radius"])  # on the floor
    Rw = model.jointPlacements[right].rotation
    wheel = model.inertias[right]
    assert got["wheel_mass"] == pytest.approx(wheel.mass, rel=1e-12)
    np.testing.assert_allclose(got["wheel_com"], Rw @ wheel.lever, atol=1e-12)
    np.testing.assert_allclose(got["wheel_inertia"], Rw @ wheel.inertia @ Rw.T, atol=1e-12)
    base = model.inertias[0]
    assert got["base_mass"] == pytest.approx(base.mass, rel=1e-12)
    np.testing.assert_allclose(got["base_com"], base.lever, atol=1e-12)
    np.testing.assert_allclose(got["base_inertia"], base.inertia, atol=1e-9)


@pytest.mark.long  # compiling TIAGo's 13-coordinate reduced model
def test_tiago_on_its_wheels_agrees_with_pinocchio():
    """TIAGo as a scenario builds it (the platform from the URDF) against Pinocchio's whole URDF on
    a PX-PY-RZ base (its continuous wheel joints as (cos, sin)), G and G' by hand."""
    from pathfollow.robots import platform_from_urdf, tiago, tiago_file

    arm = tiago()
    mobile = differential_drive(arm, **platform_from_urdf(tiago_file(), arm.joint_names))
    robot = tiago_pinocchio()
    model = pin.Model()
    jx = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "x")
    jy = model.addJoint(jx, pin.JointModelPY(), pin.SE3.Identity(), "y")
    jz = model.addJoint(jy, pin.JointModelRZ(), pin.SE3.Identity(), "phi")
    frame = model.addFrame(pin.Frame("mount", jz, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    model = pin.appendModel(model, robot, frame, pin.SE3.Identity())
    ours_names = ("x", "y", "phi", "wheel_right_joint", "wheel_left_joint", *arm.joint_names)
    assert sorted(model.names[1:]) == sorted(ours_names)
    ids = [model.getJointId(n) for n in ours_names]  # Pinocchio's joints in our order (it may order them otherwise)
    perm = [model.joints[j].idx_v for j in ids]
    data = model.createData()
    r, b = float(mobile.wheel_radius), float(mobile.track)
    Q, ETA = random_states(mobile, 4, seed=5)
    ours = jax.jit(lambda q, e: (mobile.mass_matrix(q), mobile.bias(q, e), mobile.fk(q)))
    tool = model.getFrameId("arm_tool_link")
    for q, eta in zip(np.asarray(Q), np.asarray(ETA)):
        lo, hi = np.asarray(mobile.tree.lower), np.asarray(mobile.tree.upper)
        finite = np.isfinite(lo)
        q = np.where(finite, np.where(finite, lo, 0.0) + np.where(finite, hi - lo, 0.0) * (0.5 + 0.4 * np.sin(q)), q)
        q_pin = np.zeros(model.nq)
        for k, j in enumerate(ids):
            a, value = model.joints[j].idx_q, q[k]
            if model.joints[j].nq == 2:  # a continuous joint: (cos, sin)
                q_pin[a:a + 2] = math.cos(value), math.sin(value)
            else:
                q_pin[a] = value
        G, G_dot = by_hand(q, r, b, arm.n_joints)
        dq = G @ eta
        dq_pin = np.zeros(model.nv)
        dq_pin[perm] = dq
        M = pin.crba(model, data, q_pin)
        M = (np.triu(M) + np.triu(M, 1).T)[np.ix_(perm, perm)]
        M_r = G.T @ M @ G
        bias_r = G.T @ (M @ G_dot(dq[2]) @ eta + pin.rnea(model, data, q_pin, dq_pin, np.zeros(model.nv))[perm])
        pin.framesForwardKinematics(model, data, q_pin)
        M_o, b_o, p_o = (np.asarray(x) for x in ours(jnp.asarray(q), jnp.asarray(eta)))
        assert np.abs(M_o - M_r).max() < 1e-9 * max(1.0, np.abs(M_r).max())
        assert np.abs(b_o - bias_r).max() < 1e-9 * max(1.0, np.abs(bias_r).max())
        np.testing.assert_allclose(p_o, data.oMf[tool].translation, atol=1e-12)


FLOATING = """<mujoco><worldbody><body name="base"><freejoint name="float"/><geom size="0.1" mass="5"/>
<body name="l1"><joint name="j1" type="hinge" axis="0 0 1"/><geom size="0.05" mass="1"/>
<body name="l2" pos="0 0 0.3"><joint name="j2" type="hinge" axis="0 1 0"/><geom size="0.05" mass="1"/>
<body name="l3" pos="0.3 0 0"><joint name="j3" type="hinge" axis="0 1 0"/><geom size="0.05" mass="1"/>
<site name="tool" pos="0.3 0 0"/></body></body></body></body></worldbody></mujoco>"""


def test_a_base_on_an_arm_that_already_floats_is_refused(tmp_path):
    (tmp_path / "floating.xml").write_text(FLOATING)
    f = tmp_path / "bad.toml"
    f.write_text(mobile_scenario(GOOD_BASE).replace('model = "dh"', 'model = "mjcf"\nfile = "floating.xml"\n'
                                                     'end_effector = "tool"').replace(DH_ROWS, ""))
    one_line(runner.invoke(app, ["run", str(f), "--out", str(tmp_path / "out")]), "[robot] base", "floating base",
             "'float'")


def test_the_weighted_minimum_norm_still_meets_the_task(mobile):
    """With velocity weights w (a wheel rate limit), (36)'s eta_ref = W (A_w^+ v + null space) still
    gives A eta_ref = v exactly; with w = 1 it is the unweighted solution; the weighting moves the
    motion towards the inputs with the larger w."""
    import equinox as eqx

    from pathfollow.control import KinematicController, Linear, Reference, TowardsPosture
    from pathfollow.geometry import FrenetFrame, Helix

    ctrl = KinematicController(frame=FrenetFrame(Helix(radius=jnp.asarray(1.0), rise=jnp.asarray(0.5))),
                               reference=Reference(s_d=Linear(rate=jnp.asarray(0.2))), kp=jnp.full(3, 1.0),
                               secondary=TowardsPosture(gain=jnp.asarray(0.5)))
    q = mobile.home.at[5:].set(jnp.array([0.3, 0.6, -1.2]))
    args = (jnp.asarray(0.3), q, jnp.asarray(0.1), jnp.asarray(0.1))
    point, _, off, _, v = ctrl.path_state(mobile, *args)
    A = ctrl.frame.coordinate_matrix(point, off) @ mobile.jacobian(q)
    plain = ctrl.theta_dot_ref(mobile, *args)
    assert mobile.velocity_weights() is not None and np.allclose(mobile.velocity_weights(), 1.0)
    fast = eqx.tree_at(lambda m: m.wheel_rate_limit, mobile, jnp.asarray(50.0))
    weighted = ctrl.theta_dot_ref(fast, *args)
    np.testing.assert_allclose(A @ plain, v, atol=1e-13)
    np.testing.assert_allclose(A @ weighted, v, atol=1e-13)
    # w = 1 is the unweighted formula
    A_pinv = ctrl.inverse(A)
    z = ctrl.secondary(mobile, q)
    np.testing.assert_allclose(plain, A_pinv @ v + z - A_pinv @ (A @ z), atol=1e-13)
    # cheap wheels: they carry a larger share of the motion
    J = mobile.jacobian(q)
    share = lambda eta: float(jnp.linalg.norm(J[:, :2] @ eta[:2]) / jnp.linalg.norm(J[:, 2:] @ eta[2:]))  # noqa: E731
    assert share(weighted) > share(plain)


def test_the_view_moves_the_base(mobile):
    """The 3-D view of a mobile run: every body posed from (x_base, y_base, phi_base, the joints),
    the base body where the columns put it, the tool where fk puts it."""
    from pathfollow.geometry import FrenetFrame, Helix
    from pathfollow.view import scene

    t = np.linspace(0.0, 2.0, 21)
    q = np.stack([0.5 * t, 0.1 * t, 0.3 * t, t, 2 * t, 0.2 + 0 * t, 0.6 + 0 * t, -1.2 + 0 * t], 1)
    p = np.asarray(jax.vmap(mobile.fk)(jnp.asarray(q)))
    cols = {"t": t, "x": p[:, 0], "y": p[:, 1], "z": p[:, 2], "u_path": 0.1 * t, "q2": 0 * t, "q3": 0 * t,
            "e_s": 0 * t, "e_2": 0 * t, "e_3": 0 * t, "x_base": q[:, 0], "y_base": q[:, 1], "phi_base": q[:, 2]}
    cols.update({f"theta{i + 1}": q[:, 3 + i] for i in range(5)})
    s = scene(mobile, FrenetFrame(curve=Helix(radius=jnp.asarray(1.0), rise=jnp.asarray(1.0))), cols)
    base = mobile.tree.body_names.index("base")
    np.testing.assert_allclose(s["position"][:, base, :2], q[:, :2], atol=1e-12)
    assert s["meshes"]  # sticks between the tree's bodies, the wheels' among them


@pytest.mark.slow
@pytest.mark.long  # TIAGo's 13-coordinate loop: minutes of CPU
def test_tiago_drives_the_corridor():
    """The bundled tiago-corridor, its first 6 s: the path errors decay at K_p = 1 while the base
    drives off (the platform read from the URDF), the torso within its 0.07 m/s."""
    from support import Columns, run_scenario

    built, result = run_scenario("tiago-corridor", ["simulation.t_end=6.0"])
    r = Columns(result)
    assert r.status == "done", r.reason
    assert float(built.loop.controller.model.wheel_radius) == pytest.approx(0.0985)
    assert r.final("x_base") > 0.8 and r.peak("constraint_residual") <= 1e-10
    assert r.peak("dtheta3") < 0.07  # the torso
    e = np.linalg.norm(np.stack([r["e_s"], r["e_2"], r["e_3"]]), axis=0)
    late = r.t >= 2.0
    assert -np.polyfit(r.t[late], np.log(e[late]), 1)[0] == pytest.approx(1.0, rel=0.05)


def test_the_base_numbers_are_sweepable(tmp_path):
    """robot.wheel_radius, robot.track, robot.base_mass set in a case: the plant's arm and the
    controller's model alike, the wheels' centres moved with them (G and M_r change)."""
    from pathfollow.scenario import build_loop, load_scenario, numbers_of, sweepable_keys

    f = tmp_path / "mobile.toml"
    f.write_text(mobile_scenario(GOOD_BASE))
    resolved, loop = build_loop(*load_scenario(str(f), []))
    keys = sweepable_keys(loop.n)
    case = {"loop": loop, "arm": loop.controller.model}
    for key, value in (("robot.wheel_radius", 0.15), ("robot.track", 0.6), ("robot.base_mass", 30.0)):
        assert key in numbers_of(resolved, loop) and keys[key].needs == 'robot.base = "differential-drive"'
        keys[key].place(case, jnp.asarray(value), None)
    for m in (case["loop"].plant.arm, case["loop"].controller.model, case["arm"]):
        assert (float(m.wheel_radius), float(m.track), float(m.tree.mass[2])) == (0.15, 0.6, 30.0)
        np.testing.assert_allclose(m.tree.body_pos[3:5], [[0, -0.3, 0.15], [0, 0.3, 0.15]])
    _, again = build_loop(*load_scenario(str(f), ["robot.wheel_radius=0.15", "robot.track=0.6", "robot.base_mass=30.0"]))
    fresh = again.controller.model  # the scenario built with those numbers
    q = jnp.linspace(-1.0, 1.0, 8)
    np.testing.assert_allclose(case["loop"].controller.model.mass_matrix(q), fresh.mass_matrix(q), atol=1e-14)


def test_noisy_measurement_of_a_mobile_base(mobile):
    """Sensor noise on the joints (wheels and arm); the base's pose ahead of them unchanged."""
    from pathfollow.plants import NoisyMeasurement, RigidBodyPlant

    plant = NoisyMeasurement.seeded(RigidBodyPlant(mobile), 1e-3, 1e-2, seed=3)
    state = plant.sample(plant.init(mobile.home, jnp.zeros(mobile.n_joints)), 1)
    theta, dtheta = plant.measure(state)
    assert theta.shape == (8,) and dtheta.shape == (5,)
    np.testing.assert_array_equal(theta[:3], mobile.home[:3])
    assert np.all(np.asarray(theta[3:]) != np.asarray(mobile.home[3:])) and np.all(np.asarray(dtheta) != 0)


def test_the_mujoco_plant_of_a_mobile_base_needs_a_control_period(tmp_path):
    """MuJoCo (the base on its wheels, tests/test_mobile_mujoco.py) runs sampled control: without
    [control] period, one error line."""
    res = runner.invoke(app, ["run", "mobile-helix", "--out", str(tmp_path / "out"), "--no-view", "--set",
                              "plant.engine=mujoco"])
    one_line(res, "[plant] engine", "[control] period")


def test_the_platform_velocity_limits_stop_a_run(tmp_path):
    """base_speed_limit, base_yaw_rate_limit: the margin min(v_max - |v|, omega_max - |omega|) is one of
    the loop's velocity_limit stop conditions."""
    from pathfollow.scenario import build_loop, load_scenario

    f = tmp_path / "mobile.toml"
    f.write_text(mobile_scenario(GOOD_BASE + "\nbase_speed_limit = 0.5\nbase_yaw_rate_limit = 0.4"))
    _, loop = build_loop(*load_scenario(str(f), []))
    model = loop.controller.model
    eta = jnp.array([3.0, 1.0, 0.0, 0.0, 0.0])  # v = 0.2 m/s, omega = 0.4 rad/s (r = 0.1, b = 0.5)
    assert float(model.base_velocity_margin(model.home, eta)) == pytest.approx(0.0, abs=1e-15)
    assert float(model.base_velocity_margin(model.home, 2 * eta)) == pytest.approx(-0.4)
    names = [name for name, _, _ in loop.stop_conditions(0.0)]
    assert names.count("velocity_limit") == 2  # the wheels' and the arm's rates, the base's v and omega


def test_the_platform_acceleration_limits_stop_on_the_commanded_acceleration(tmp_path):
    """base_accel_limit, base_yaw_accel_limit act on the accelerations the dynamic law
    commands: v'_ref = r (psi_R''_ref + psi_L''_ref) / 2, omega'_ref = r (psi_R''_ref - psi_L''_ref) / b
    from theta''_ref (the loop's signals); the stop condition `acceleration_limit` is
    min(a_max - |v'_ref|, alpha_max - |omega'_ref|), present only where a limit is given; the
    margin by hand at given accelerations; a DifferentialDrive limit <= 0 is a BaseError."""
    from pathfollow.scenario import build, load_scenario

    f = tmp_path / "mobile.toml"
    f.write_text(mobile_scenario(GOOD_BASE + "\nbase_accel_limit = 0.3\nbase_yaw_accel_limit = 0.7"))
    built = build(*load_scenario(str(f), []))
    loop, s0 = built.loop, built.state0
    model = loop.controller.model
    deta = jnp.array([2.0, -1.0, 0.5, 0.0, 0.0])  # v' = 0.05 m/s^2, omega' = 0.6 rad/s^2 (r = 0.1, b = 0.5)
    assert float(model.base_acceleration_margin(deta)) == pytest.approx(min(0.3 - 0.05, 0.7 - 0.6), abs=1e-15)
    conds = {name: g for name, g, _ in loop.stop_conditions(s0.u)}
    margin = float(conds["acceleration_limit"](0.0, loop.kinematics(s0), s0))
    dref = np.asarray(loop.signals(0.0, s0).theta_ddot_ref)
    dv, dw = 0.1 * (dref[0] + dref[1]) / 2, 0.1 * (dref[0] - dref[1]) / 0.5
    assert abs(dv) + abs(dw) > 1e-3  # the start's transient commands some acceleration
    assert margin == pytest.approx(min(0.3 - abs(dv), 0.7 - abs(dw)), abs=1e-12)
    # without limits: no such condition (the event is part of the structure)
    from pathfollow.scenario import build_loop

    g = tmp_path / "plain.toml"
    g.write_text(mobile_scenario(GOOD_BASE))

    _, plain = build_loop(*load_scenario(str(g), []))
    assert "acceleration_limit" not in [name for name, _, _ in plain.stop_conditions(0.0)]
    with pytest.raises(BaseError, match="base_accel_limit"):
        differential_drive(small_arm(), **BASE, acceleration_limit=0.0)


def test_the_platform_limits_are_scenario_numbers(tmp_path):
    """The velocity limits are sweepable numbers of every mobile scenario, the acceleration limits
    of one that gives them; placed, they are the model's (its margins change), as a scenario
    built with them; a limit <= 0 in a --grid is one error line."""
    from pathfollow.scenario import build_loop, load_scenario, numbers_of, sweepable_keys

    f = tmp_path / "mobile.toml"
    f.write_text(mobile_scenario(GOOD_BASE + "\nbase_accel_limit = 0.3"))
    resolved, loop = build_loop(*load_scenario(str(f), []))
    present = numbers_of(resolved, loop)
    for key in ("robot.wheel_rate_limit", "robot.base_speed_limit", "robot.base_yaw_rate_limit",
                "robot.base_accel_limit"):
        assert key in present
    assert "robot.base_yaw_accel_limit" not in present  # not given: no stop condition to move
    keys = sweepable_keys(loop.n)
    case = {"loop": loop, "arm": loop.controller.model}
    for key, value in (("robot.wheel_rate_limit", 7.0), ("robot.base_speed_limit", 0.4),
                       ("robot.base_yaw_rate_limit", 0.9), ("robot.base_accel_limit", 0.25)):
        keys[key].place(case, jnp.asarray(value), None)
    _, again = build_loop(*load_scenario(str(f), ["robot.wheel_rate_limit=7.0", "robot.base_speed_limit=0.4",
                                                  "robot.base_yaw_rate_limit=0.9", "robot.base_accel_limit=0.25"]))
    q, eta, deta = jnp.linspace(-1.0, 1.0, 8), jnp.array([3.0, 1.0, 0.2, 0.0, 0.0]), jnp.array([2.0, -1.0, 0.0, 0.0, 0.0])
    for m in (case["loop"].controller.model, case["arm"], case["loop"].plant.arm):
        fresh = again.controller.model
        np.testing.assert_allclose(m.velocity_limits, fresh.velocity_limits)
        assert float(m.base_velocity_margin(q, eta)) == pytest.approx(float(fresh.base_velocity_margin(q, eta)))
        assert float(m.base_acceleration_margin(deta)) == pytest.approx(float(fresh.base_acceleration_margin(deta)))
    np.testing.assert_allclose(case["loop"].controller.model.velocity_weights(), again.controller.model.velocity_weights())
    res = runner.invoke(app, ["sweep", str(f), "--out", str(tmp_path / "sweep"), "--grid", "robot.base_speed_limit=0,1"])
    one_line(res, "robot.base_speed_limit", "greater than 0")


# -- null-space objectives of a mobile base -----------------------------------------------------------------
def test_the_heading_objective_gradient_is_its_autodiff(mobile):
    """HeadingAlongPath: z written by hand = gain G^T grad w with grad w by automatic differentiation
    of w = cos(phi - phi_T) - 1; w = 0 aligned with the tangent seen from above, -2 facing back,
    -1 across; a vertical tangent leaves the heading free."""
    from pathfollow.control import HeadingAlongPath
    from pathfollow.geometry import PathPoint

    objective = HeadingAlongPath(gain=jnp.asarray(0.7))
    rng = np.random.default_rng(5)

    def point(T):
        T = jnp.asarray(T) / jnp.linalg.norm(jnp.asarray(T))
        z = jnp.zeros(3)
        zero = jnp.asarray(0.0)
        return PathPoint(r=z, T=T, N1=z, N2=z, k1=zero, k2=zero, w=zero, speed=jnp.asarray(1.0))

    for _ in range(6):
        q = jnp.asarray(rng.uniform(-3, 3, mobile.n_coordinates))
        p = point(rng.normal(size=3))
        by_hand = objective(mobile, q, p)
        auto = 0.7 * mobile.G(q).T @ jax.grad(lambda x: objective.value(mobile, x, p))(q)
        np.testing.assert_allclose(by_hand, auto, atol=1e-14)
        assert np.all(np.asarray(by_hand[2:]) == 0)  # the arm's joints: only through the null space
    q = mobile.home.at[2].set(0.3)
    assert float(objective.value(mobile, q, point([math.cos(0.3), math.sin(0.3), 0.4]))) == pytest.approx(0.0, abs=1e-15)
    assert float(objective.value(mobile, q, point([-math.cos(0.3), -math.sin(0.3), 0.0]))) == pytest.approx(-2.0)
    assert float(objective.value(mobile, q, point([-math.sin(0.3), math.cos(0.3), 0.0]))) == pytest.approx(-1.0)
    np.testing.assert_array_equal(objective(mobile, q, point([0.0, 0.0, 1.0])), 0.0)


def test_the_arm_manipulability_is_the_arms_own(mobile):
    """ArmManipulability: w = sqrt(det(J_a J_a^T)), J_a the arm's columns of J G (for this 3-joint arm
    |det J_a|, the same as the arm's own Jacobian off the base: the base's pose does not change it);
    z = gain G^T grad w against central differences of w along each eta direction."""
    from pathfollow.control import ArmManipulability

    objective = ArmManipulability(gain=jnp.asarray(1.3))
    arm = small_arm()
    rng = np.random.default_rng(6)
    for _ in range(4):
        q = jnp.asarray(rng.uniform(-2, 2, mobile.n_coordinates))
        w = float(objective.value(mobile, q))
        assert w == pytest.approx(abs(float(jnp.linalg.det(arm.jacobian(q[5:])))), rel=1e-10)
        z = np.asarray(objective(mobile, q))
        h = 1e-6
        for k in range(mobile.n_joints):
            e = jnp.zeros(mobile.n_joints).at[k].set(1.0)
            up, down = mobile.advance(q, h * e), mobile.advance(q, -h * e)
            fd = (float(objective.value(mobile, up)) - float(objective.value(mobile, down))) / (2 * h)
            assert z[k] == pytest.approx(1.3 * fd, abs=1e-6)
        assert np.all(np.abs(z[:2]) < 1e-12)  # the wheels do not change the arm's own manipulability


def test_the_mobile_objectives_need_a_mobile_base(tmp_path):
    for name in ("heading", "arm-manipulability"):
        res = runner.invoke(app, ["run", "panda-helix", "--out", str(tmp_path / "out"), "--no-view", "--set",
                                  f"controller.nullspace={name}"])
        one_line(res, "[controller] nullspace", "mobile base")


def heading_error(built, r):
    """phi_base - phi_T at each row, wrapped to (-pi, pi]: phi_T the heading of the path's tangent
    at the foot point (u_path), seen from above."""
    T = np.asarray(built.loop.frame.along(jnp.asarray(r["u_path"])).T)
    return np.remainder(r["phi_base"] - np.arctan2(T[:, 1], T[:, 0]) + np.pi, 2 * np.pi) - np.pi


@pytest.mark.slow
@pytest.mark.long  # three runs of mobile-helix for 6 s: about 10 minutes on 2 busy cores
def test_the_base_objectives_do_what_they_say_in_a_run():
    """mobile-helix for 6 s, nullspace "none" against "heading" and "arm-manipulability" (gain 10):
    the heading follows the tangent closer (measured at 6 s: -0.42 rad against -1.06 rad; mean
    |phi - phi_T| over 2-6 s 0.27 against 0.69 rad), the arm's own manipulability stays larger
    (ArmManipulability's w computed from the rows of every run; measured at 6 s: 0.020 against
    0.0020), and the path errors are the same (the null-space motion does not disturb the task: |e|
    8.36e-5 and 8.46e-5 against 8.38e-5 m)."""
    from pathfollow.control import ArmManipulability

    from support import Columns, run_scenario

    runs = {}
    for ns in ("none", "heading", "arm-manipulability"):
        built, result = run_scenario("mobile-helix", ["simulation.t_end=6.0", f"controller.nullspace={ns}",
                                                      "controller.nullspace_gain=10.0"])
        r = Columns(result)
        assert r.status == "done", (ns, r.status)
        model = built.loop.controller.model
        q = np.stack([r["x_base"], r["y_base"], r["phi_base"], *(r[f"theta{i}"] for i in range(1, 6))], 1)
        manip = np.asarray(jax.vmap(lambda x: ArmManipulability().value(model, x))(jnp.asarray(q)))
        e = np.linalg.norm(np.stack([r["e_s"], r["e_2"], r["e_3"]]), axis=0)
        runs[ns] = dict(d=heading_error(built, r), t=r.t, manip=manip, e=e, w=r["w_nullspace"])
    none, heading, manip = runs["none"], runs["heading"], runs["arm-manipulability"]
    late = none["t"] >= 2.0
    assert abs(heading["d"][-1]) < 0.5 * abs(none["d"][-1])
    assert np.abs(heading["d"][late]).mean() < 0.5 * np.abs(none["d"][late]).mean()
    np.testing.assert_allclose(heading["w"], np.cos(heading["d"]) - 1.0, atol=1e-9)  # w_nullspace is w
    assert manip["manip"][-1] > 2.0 * none["manip"][-1]
    np.testing.assert_allclose(manip["w"], manip["manip"], rtol=1e-9)
    for run in (heading, manip):
        assert run["e"][-1] == pytest.approx(none["e"][-1], rel=0.05)


def test_a_base_numbers_case_items_keep_the_derived_kd(tmp_path):
    """K_d left out is derived from the model's inertia (`control.damping_gains`), which the base's
    numbers change; a sweep's case keeps the base scenario's K_d, so its --set items (the rerun
    command, `scenario.case_items`) name it: the scenario built from them has the case's K_d, one
    built from the number alone another."""
    from pathfollow.scenario import build_loop, case_items, load_scenario

    f = tmp_path / "mobile.toml"
    f.write_text(mobile_scenario(GOOD_BASE))
    resolved, loop = build_loop(*load_scenario(str(f), []))
    items = case_items(resolved, {"robot.track": 0.9, "robot.base_mass": 60.0})
    assert sum(item.startswith("controller.kd=") for item in items) == 1
    _, rebuilt = build_loop(*load_scenario(str(f), items))
    np.testing.assert_array_equal(rebuilt.controller.kd, loop.controller.kd)
    _, anew = build_loop(*load_scenario(str(f), ["robot.track=0.9", "robot.base_mass=60.0"]))
    assert not np.array_equal(np.asarray(anew.controller.kd), np.asarray(loop.controller.kd))
    assert case_items(resolved, {"controller.kp": 2.0}) == ["controller.kp=[2.0, 2.0, 2.0]"]
