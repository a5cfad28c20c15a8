"""Issue 22, item 5: the mobile manipulator in MuJoCo - the base on a free joint, its wheels in
frictional contact with a floor, the controller unchanged (plants.WheeledMuJoCoPlant).

The MJCF written from the model's numbers against the reduced model (MuJoCo's own CRBA and RNEA
on the free base, G written here by hand from the constraint equations); the state read back
into (q, eta); a run of mobile-helix on MuJoCo (the path errors decay, the slip MuJoCo's contact
lets through is measured and small); the JAX plant's lateral slip at rounding; bad input."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.plants import WheeledMuJoCoPlant
from pathfollow.robots import differential_drive, from_dh

mujoco = pytest.importorskip("mujoco")
runner = CliRunner()
I3 = [[0.01, 0, 0], [0, 0.02, 0], [0, 0, 0.015]]


@pytest.fixture(scope="module")
def drive():
    arm = from_dh([dict(type="revolute", d=0.3, alpha=math.pi / 2, mass=1.0, com=[0, -0.1, 0.01], inertia=I3),
                   dict(type="prismatic", a=0.1, theta=0.2, mass=1.0, com=[-0.2, 0, 0], inertia=I3),
                   dict(type="revolute", a=0.3, mass=0.5, com=[-0.15, 0.02, 0], inertia=I3)])
    return differential_drive(arm, wheel_radius=0.12, track=0.45, base_mass=20.0, base_inertia=(0.5, 0.6, 0.8),
                              base_com=(-0.05, 0.01, 0.2), wheel_mass=1.2, wheel_inertia=(0.003, 0.005, 0.0025),
                              wheel_com=(0.0, -0.01, 0.0), mount_xyz=(0.1, 0.02, 0.3), mount_rpy=(0.1, -0.05, 0.3))


def hand_G(drive, sim, phi):
    """MuJoCo's qvel per unit eta with the ideal constraints: the free joint's linear velocity
    (world frame) (v cos phi, v sin phi, 0), its angular one (body frame, the base level)
    (0, 0, omega), the wheels' and the arm's hinges eta - from v = r (psi_R' + psi_L') / 2,
    omega = r (psi_R' - psi_L') / b."""
    r, b = float(drive.wheel_radius), float(drive.track)
    G = np.zeros((sim.model.nv, drive.n_joints))
    for k, e in enumerate(np.eye(drive.n_joints)):
        v, w = 0.5 * r * (e[0] + e[1]), r * (e[0] - e[1]) / b
        G[sim.free_v:sim.free_v + 6, k] = [v * math.cos(phi), v * math.sin(phi), 0.0, 0.0, 0.0, w]
        G[sim.dof, k] = e
    return G


def tiago_drive():
    from pathfollow.scenario import load_scenario, make_arm

    return make_arm(load_scenario("tiago-corridor", [])[0].robot)  # the URDF ships with example-robot-data


@pytest.mark.parametrize("which", ["dh", "tiago"])
def test_the_mjcf_has_the_reduced_models_dynamics(drive, which):
    """G^T M G and G^T (M G' eta + bias) by MuJoCo on the MJCF pathfollow writes = M_r and C_r eta
    + D_r of the model (the base on its free joint, level: the contacts are not in M or the bias);
    a DH arm with a prismatic joint and a tilted mount, and TIAGo (its platform and arm from its
    URDF: torso, 7 joints)."""
    drive = drive if which == "dh" else tiago_drive()
    sim = WheeledMuJoCoPlant.of_drive(drive).simulator(1e-3)
    m, d = sim.model, sim.data
    rng = np.random.default_rng(4)
    for _ in range(4):
        lo, hi = (np.asarray(x) for x in drive.joint_limits())
        q = rng.uniform(np.maximum(lo, -2.0), np.minimum(hi, 2.0))  # within the arm's limits (TIAGo's torso)
        if which == "dh":
            q[6] = rng.uniform(-0.2, 0.2)  # the prismatic joint
        eta = rng.uniform(-1.5, 1.5, drive.n_joints)
        sim.reset(q, eta)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        G = hand_G(drive, sim, q[2])
        r, b = float(drive.wheel_radius), float(drive.track)
        v, w = 0.5 * r * (eta[0] + eta[1]), r * (eta[0] - eta[1]) / b
        Gdot_eta = np.zeros(m.nv)
        Gdot_eta[sim.free_v:sim.free_v + 2] = [-v * w * math.sin(q[2]), v * w * math.cos(q[2])]
        np.testing.assert_allclose(G.T @ M @ G, drive.mass_matrix(jnp.asarray(q)), atol=1e-9, rtol=0)
        np.testing.assert_allclose(G.T @ (M @ Gdot_eta + d.qfrc_bias), drive.bias(jnp.asarray(q), jnp.asarray(eta)),
                                   atol=1e-9, rtol=0)


def test_the_state_is_read_back_as_q_and_eta(drive):
    """reset(q, eta) then read: q (x, y, phi - past pi, continued -, wheels, joints) and eta come
    back; the base's rate is G(q) eta's first rows; the plant's init agrees; a heading that goes
    round is continued, not wrapped."""
    plant = WheeledMuJoCoPlant.of_drive(drive)
    sim = plant.simulator(1e-3)
    q = np.array([0.3, -0.2, 7.0, 0.4, -0.5, 0.1, 0.05, -0.3])
    eta = np.array([1.0, -0.4, 0.2, 0.1, -0.3])
    sim.reset(q, eta)
    state = sim.state()
    np.testing.assert_allclose(state.theta, q, atol=1e-12)
    np.testing.assert_allclose(state.dtheta, eta, atol=1e-12)
    ideal = np.asarray(drive.configuration_rate(jnp.asarray(q), jnp.asarray(eta)))[:3]
    np.testing.assert_allclose(state.base_rate, ideal, atol=1e-12)
    np.testing.assert_allclose(plant.init(jnp.asarray(q), jnp.asarray(eta)).base_rate, ideal, atol=1e-12)
    obs = plant.observables(plant.init(jnp.asarray(q), jnp.asarray(eta)))
    assert abs(float(obs["lateral_slip"])) < 1e-15 and float(obs["constraint_residual"]) < 1e-15
    # the base turning in place (omega = 2 rad/s) from phi = 3 rad for 0.5 s: phi is read past pi
    omega_wheel = 2.0 * float(drive.track) / (2 * float(drive.wheel_radius))
    sim.reset(np.array([0.0, 0.0, 3.0, 0, 0, 0, 0, 0]), np.array([omega_wheel, -omega_wheel, 0.0, 0.0, 0.0]))
    for _ in range(5):
        sim.hold(np.zeros(5), 100)
    assert 3.6 < sim.read()[0][2] < 4.1


def test_the_jax_plant_has_no_lateral_slip(drive):
    """The lateral slip column from the model: -sin phi x' + cos phi y' with q' = G(q) eta, zero to
    rounding at any state (the JAX plant integrates q' = G(q) eta)."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, eta = rng.uniform(-3, 3, drive.n_coordinates), rng.uniform(-5, 5, drive.n_joints)
        assert abs(float(drive.observables(jnp.asarray(q), jnp.asarray(eta))["lateral_slip"])) < 1e-14


def test_a_body_mujoco_refuses_is_one_error_line(tmp_path):
    """Wheels whose inertia no body has (I_yy > I_xx + I_zz): the JAX plant takes them, MuJoCo not."""
    res = runner.invoke(app, ["run", "mobile-helix", "--out", str(tmp_path / "out"), "--no-view", "--set",
                              "plant.engine=mujoco", "--set", "control.period=0.002",
                              "--set", "robot.wheel_inertia=[0.002, 0.005, 0.002]"])
    assert res.exit_code == 2, res.output
    lines = [x for x in res.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), res.stderr
    assert "[plant] engine" in lines[0] and "A + B >= C" in lines[0] and "wheel_right" in lines[0]


@pytest.mark.slow  # about 22 s on 2 busy cores: 2000 periods of MuJoCo and the controller's step
def test_mobile_helix_on_mujoco(tmp_path):
    """The bundled mobile-helix (4 s) with MuJoCo as the plant, the controller unchanged: the run
    completes, the path errors decay at K_p = 1 (measured: |e| 6.3e-4 at 4 s, exp(-t) would give
    5.2e-4; fitted rate 0.99), and the slip MuJoCo's contact lets through is a column and a peak in
    summary.json (measured: lateral 4e-6 m/s, |A q'| 4e-5 m/s) - small, and not zero (MuJoCo's
    own velocities, not G eta)."""
    import json

    res = runner.invoke(app, ["run", "mobile-helix", "--out", str(tmp_path / "out"), "--no-view", "--set",
                              "plant.engine=mujoco", "--set", "control.period=0.002", "--set", "simulation.t_end=4"])
    assert res.exit_code == 0, res.output
    data = np.genfromtxt(tmp_path / "out" / "trajectory.csv", delimiter=",", names=True)
    cols = {name: data[name] for name in data.dtype.names}
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "done"
    t = cols["t"]
    assert t[-1] == pytest.approx(4.0)
    e = np.linalg.norm(np.stack([cols["e_s"], cols["e_2"], cols["e_3"]]), axis=0)
    assert e[-1] < 1e-3
    late = t >= 1.0
    assert -np.polyfit(t[late], np.log(e[late]), 1)[0] == pytest.approx(1.0, rel=0.1)
    slip = cols["lateral_slip"]
    assert 1e-9 < np.abs(slip).max() < 1e-4
    assert 1e-9 < cols["constraint_residual"].max() < 1e-3
    assert summary["base"]["peak_lateral_slip"] == pytest.approx(np.abs(slip).max(), rel=1e-6)
    assert summary["base"]["distance"] > 0.01  # the base moved
