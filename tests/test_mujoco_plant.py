"""MuJoCo as the plant (`[plant] engine = "mujoco"`, `plants.MuJoCoPlant`,
`simulation.simulate_mujoco`): one period of MuJoCo against the JAX rigid-body plant, the closed
loop on both plants, the torque MuJoCo receives, the scenario's bad input and the command line."""

import json

import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.plants import JointState, MuJoCoPlant, MuJoCoSimulator, RigidBodyPlant
from pathfollow.robots import bundled_file, from_urdf, panda
from pathfollow.scenario import ScenarioError, build, load_scenario
from pathfollow.simulation import simulate, simulate_mujoco

from support import run_scenario

PERIOD = 1e-3


def random_state(arm, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(arm.lower), np.asarray(arm.upper)
    theta = rng.uniform(lo + 0.3, hi - 0.3)
    return JointState(jnp.asarray(theta), jnp.asarray(rng.uniform(-1.0, 1.0, arm.n_joints))), rng.uniform(-5, 5, arm.n_joints)


def damped_rk4(arm, state, torque, dt, steps):
    """Our RK4 step of the JAX plant with the file's joint damping (`TreeArm.damping`, as MuJoCo has
    it; `[plant] damping = "model"`)."""
    return RigidBodyPlant(arm, damping=arm.damping).step(0.0, state, jnp.asarray(torque), dt, steps)


def worst(a: JointState, b: JointState) -> float:
    return max(float(np.max(np.abs(np.asarray(a.theta) - np.asarray(b.theta)))),
               float(np.max(np.abs(np.asarray(a.dtheta) - np.asarray(b.dtheta)))))


# -- one period ---------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.long  # the Panda compiled for MuJoCo and three RK4 step counts
def test_one_period_of_mujoco_is_one_period_of_the_rigid_body_plant():
    """The Panda from its URDF, one 1 ms period from a random state under a random torque: MuJoCo's
    RK4 and ours (`rk4_steps` on `TreeArm.forward_dynamics` plus the URDF's joint damping, which
    MuJoCo simulates and the model leaves out) with the same 10 steps agree to rounding (measured
    ~1e-15); at 1 step against 64 they differ by RK4's own error, as ours does."""
    arm = panda()
    np.testing.assert_array_equal(arm.damping, 0.003)  # N m s/rad: the URDF's <dynamics damping> on every arm joint
    plant = MuJoCoPlant.of_arm(arm, bundled_file("panda"))
    state, torque = random_state(arm)
    same = worst(plant.step(0.0, state, torque, PERIOD, 10), damped_rk4(arm, state, torque, PERIOD, 10))
    assert same < 1e-13, same
    undamped = worst(plant.step(0.0, state, torque, PERIOD, 10), RigidBodyPlant(arm).step(0.0, state, jnp.asarray(torque),
                                                                                          PERIOD, 10))
    assert undamped > 1e-5, undamped  # the damping is simulated
    fine = damped_rk4(arm, state, torque, PERIOD, 64)
    ours, theirs = worst(damped_rk4(arm, state, torque, PERIOD, 1), fine), worst(plant.step(0.0, state, torque, PERIOD, 1), fine)
    assert theirs == pytest.approx(ours, rel=1e-6), (ours, theirs)


def test_payload_mass_scale_and_locked_joints_are_edited_into_mujocos_model():
    """What the controller does not know, in MuJoCo's model as in the JAX plant's arm: a scaled
    link and a payload on the tool (`TreeArm.with_mass_scale`, `with_payload`); the fingers
    locked open (a slide folded into the body's frame) and joint 7 locked at 0.5 rad (a hinge)."""
    arm = panda()
    scale, mass, com = [1.0, 1.0, 1.0, 1.2, 1.0, 0.8, 1.5], 2.0, (0.01, -0.02, 0.05)
    plant = MuJoCoPlant.of_arm(arm, bundled_file("panda")).with_mass_scale(scale).with_payload(mass, com)
    state, torque = random_state(arm, 1)
    heavy = arm.with_mass_scale(jnp.asarray(scale)).with_payload(mass, jnp.asarray(com))
    assert worst(plant.step(0.0, state, torque, PERIOD, 10), damped_rk4(heavy, state, torque, PERIOD, 10)) < 1e-13
    assert worst(plant.step(0.0, state, torque, PERIOD, 10), damped_rk4(arm, state, torque, PERIOD, 10)) > 1e-5

    locked = {"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.02, "panda_joint7": 0.5}
    six = from_urdf(bundled_file("panda"), "panda_hand", tool_offset=(0, 0, 0.1034), locked=locked)
    plant = MuJoCoPlant.of_arm(six, bundled_file("panda"), locked=locked)
    assert plant.n_joints == 6 and plant.compile().nq == 6
    state, torque = random_state(six, 2)
    assert worst(plant.step(0.0, state, torque, PERIOD, 10), damped_rk4(six, state, torque, PERIOD, 10)) < 1e-13


def test_mujoco_has_no_vector_field_and_runs_on_the_host():
    b = build(*load_scenario("paper-linear", ["plant.engine=mujoco", "control.period=0.01", "simulation.t_end=0.1"]))
    with pytest.raises(NotImplementedError, match="simulate_mujoco"):
        simulate(b.loop, b.state0, 0.1, 0.05)
    jax_plant = build(*load_scenario("paper-linear", ["control.period=0.01", "simulation.t_end=0.1"]))
    with pytest.raises(ValueError, match="needs a MuJoCoPlant"):
        simulate_mujoco(jax_plant.loop, jax_plant.state0, 0.1, 0.01, period=0.01)


# -- the closed loop ------------------------------------------------------------------------------

def errors_of(overrides, engine):
    return run_scenario("paper-linear", [*overrides, f"plant.engine={engine}"])[1]


@pytest.mark.slow
def test_mujoco_and_the_sampled_jax_plant_agree_on_the_papers_case():
    """Paper's case (helix (42), s_d = t/10, start 0.1 m off along N and B), control period 1 ms,
    t_end = 3 s: MuJoCo's RK4 at h = 0.1 ms (10 steps a period) and the JAX plant's RK4 at the same
    step, the same torque held, the same controller step (`simulation.controller_step`: the foot
    point advanced from the measured joints at the samples on both). Measured: max |delta e| =
    5.6e-17, 1.2e-16, 1.4e-17 m (e itself ~0.1 m): rounding, not the integrators. Not zero
    because the two evaluate different formulas for the same dynamics - MuJoCo's composite rigid
    body and recursive Newton-Euler in C against the RTR's closed form (section 5) - which differ
    at ~1e-16 relative in every one of the 30 000 steps."""
    overrides = [f"control.period={PERIOD}", "control.substeps=10", "simulation.t_end=3", "simulation.output_dt=0.01"]
    on_mujoco, on_jax = errors_of(overrides, "mujoco"), errors_of(overrides, "jax")
    assert on_mujoco.outcome_name == on_jax.outcome_name == "completed"
    np.testing.assert_array_equal(on_mujoco.t, on_jax.t)
    delta = np.max(np.abs(on_mujoco.signals.e - on_jax.signals.e), axis=0)
    print(f"\nMuJoCo vs sampled JAX plant, max |delta e| (e_s, e_2, e_3): {delta}")
    assert np.all(delta < [1e-14, 2e-15, 1e-15]), delta
    assert np.max(np.abs(on_jax.signals.e[-1])) > 1e-2  # the errors are still large: the runs are compared in motion
    assert on_mujoco.stats["num_steps"] == 30_000 and "MuJoCo" in on_mujoco.solver and "RK4" in on_mujoco.solver


@pytest.mark.slow
@pytest.mark.long
def test_noise_and_a_transported_frame_are_the_same_on_both_plants():
    """The bundled line (rotation-minimizing frame: N1 is the loop's state) with measurement noise:
    the same noise drawn at the same samples, the frame's state integrated from the measured
    joint velocities on both plants (measured: ~1e-15)."""
    overrides = ["control.period=0.002", "control.substeps=4", "simulation.t_end=0.5", "simulation.output_dt=0.01",
                 "plant.noise_theta=1e-4", "plant.noise_dtheta=1e-3", "plant.seed=3"]
    on_mujoco, on_jax = (run_scenario("line", [*overrides, f"plant.engine={e}"])[1] for e in ("mujoco", "jax"))
    assert on_mujoco.states.frame is not None
    np.testing.assert_allclose(on_mujoco.states.frame, on_jax.states.frame, rtol=0, atol=1e-13)
    np.testing.assert_allclose(on_mujoco.signals.e, on_jax.signals.e, rtol=0, atol=1e-13)
    np.testing.assert_allclose(on_mujoco.states.plant.noise, on_jax.states.plant.noise, rtol=1e-14, atol=0)
    assert np.all(np.any(on_mujoco.states.plant.noise != 0, axis=1))


@pytest.mark.slow
def test_a_stop_condition_ends_the_run_at_the_same_sample_on_both_plants():
    overrides = ["control.period=1e-3", "simulation.t_end=1", "simulation.output_dt=0.1", "simulation.tube=0.1",
                 "initial.dtheta=[2, 0, 0]"]
    on_mujoco, on_jax = (errors_of(overrides, e) for e in ("mujoco", "jax"))
    assert on_mujoco.outcome_name == on_jax.outcome_name == "tube" and on_mujoco.t_final == on_jax.t_final == 0.307
    np.testing.assert_array_equal(on_mujoco.t, on_jax.t)
    assert on_mujoco.stats["num_periods"] == 307 and on_mujoco.signals.tube[-2] < 0.1 <= on_mujoco.signals.tube[-1]


@pytest.mark.slow
def test_mujoco_never_receives_more_than_the_torque_limit(monkeypatch):
    """[plant] torque_limit on MuJoCo: the joint forces written into MuJoCo (data.qfrc_applied,
    read after every period) stay within the limit, equal the Result's torque at each sample, and
    the limit is reached (u1 and u3 saturate on the paper's case)."""
    applied = []
    hold = MuJoCoSimulator.hold

    def recording(self, torque, steps):
        out = hold(self, torque, steps)
        applied.append(self.data.qfrc_applied[self.dof].copy())
        return out

    monkeypatch.setattr(MuJoCoSimulator, "hold", recording)
    limit = np.array([2.0, 400.0, 0.03])
    _, r = run_scenario("paper-linear", ["plant.engine=mujoco", f"control.period={PERIOD}", "simulation.t_end=0.5",
                                         f"simulation.output_dt={PERIOD}", f"plant.torque_limit={limit.tolist()}"])
    applied = np.array(applied)
    assert applied.shape == (500, 3) and np.all(np.abs(applied) <= limit), np.abs(applied).max(axis=0)
    np.testing.assert_array_equal(applied, r.signals.torque[:-1])
    assert np.any(r.signals.saturated[:, 0]) and np.any(r.signals.saturated[:, 2])
    np.testing.assert_allclose(np.abs(applied[r.signals.saturated[:-1, 0], 0]), limit[0])


# -- bad input ------------------------------------------------------------------------------------

def write(tmp_path, text, name="bad.toml"):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


MJCF_WITH_TENDON = """<mujoco><worldbody>
<body name="b1"><joint name="j1" axis="0 0 1"/><inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
<body name="b2" pos="0.2 0 0"><joint name="j2" axis="0 1 0"/><inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
<body name="b3" pos="0.2 0 0"><joint name="j3" axis="0 1 0"/><inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
<site name="tip" pos="0.2 0 0"/>
<body name="finger"><joint name="f" type="slide" axis="1 0 0"/><inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>
</body></body></body></body></worldbody>
<tendon><fixed name="coupling"><joint joint="j3" coef="1"/><joint joint="f" coef="1"/></fixed></tendon></mujoco>"""

DH_ARM = """[robot]
model = "dh"
[[robot.joints]]
type = "revolute"
mass = 1.0
com = [0, 0, 0.1]
inertia = [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]
[[robot.joints]]
type = "revolute"
a = 0.5
mass = 1.0
com = [-0.25, 0, 0]
inertia = [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]
[[robot.joints]]
type = "revolute"
a = 0.5
mass = 1.0
com = [-0.25, 0, 0]
inertia = [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]
"""

MUJOCO = '[plant]\nengine = "mujoco"\n'
SAMPLED = "[control]\nperiod = 1e-3\n"


@pytest.mark.parametrize(("text", "key", "words"), [
    ('[plant]\nengine = "bullet"\n', "[plant] engine", "'jax' or 'mujoco'"),
    (MUJOCO, "[plant] engine", "set [control] period"),
    (MUJOCO + "timestep = 0\n" + SAMPLED, "[plant] timestep", "greater than 0"),
    (MUJOCO + "timestep = 3e-4\n" + SAMPLED, "[plant] timestep", "must divide [control] period = 0.001 s"),
    (MUJOCO + "timestep = 2e-3\n" + SAMPLED, "[plant] timestep", "must divide [control] period = 0.001 s"),
    (MUJOCO + 'integrator = "Verlet"\n' + SAMPLED, "[plant] integrator", "'RK4'"),
    ("[plant]\ntimestep = 1e-4\n" + SAMPLED, "[plant] timestep", 'only with engine = "mujoco"'),
    ('[plant]\nintegrator = "Euler"\n' + SAMPLED, "[plant] integrator", 'only with engine = "mujoco"'),
    ('[robot]\nvariant = "paper"\n' + MUJOCO + SAMPLED, "[plant] engine", 'use robot.variant = "physical"'),
    ("[robot]\nl2 = 1.0\n" + MUJOCO + SAMPLED, "[plant] engine", "has l2 = 0.9"),
    (DH_ARM + MUJOCO + SAMPLED, "[plant] engine", "a DH table has no file"),
    ('[robot]\nmodel = "mjcf"\nfile = "arm.xml"\nend_effector = "tip"\n' + MUJOCO + SAMPLED, "[plant] engine",
     "joint 'f' not found in tendon"),
])
def test_bad_mujoco_keys_name_the_key(tmp_path, text, key, words):
    (tmp_path / "arm.xml").write_text(MJCF_WITH_TENDON)
    f = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        build(*load_scenario(f))
    msg = str(info.value)
    assert "\n" not in msg and f": {key}" in msg and words in msg, msg


def test_the_resolved_scenario_names_mujocos_step():
    b = build(*load_scenario("paper-linear", ["plant.engine=mujoco", "control.period=2e-3", "control.substeps=4"]))
    assert b.scenario.plant.timestep == pytest.approx(5e-4) and b.scenario.plant.integrator == "RK4"
    assert isinstance(b.loop.plant, MuJoCoPlant) and b.loop.plant.steps(2e-3) == 4


# -- the command line -----------------------------------------------------------------------------

@pytest.mark.slow
def test_a_mujoco_run_writes_the_same_files_as_the_jax_plant(tmp_path):
    runner = CliRunner()
    common = ["--set", "control.period=0.005", "--set", "simulation.t_end=1", "--set", "simulation.output_dt=0.05"]
    for engine in ("mujoco", "jax"):
        res = runner.invoke(app, ["run", "paper-linear", "--out", str(tmp_path / engine), *common,
                                  "--set", f"plant.engine={engine}"])
        assert res.exit_code == 0, res.output
    header = {e: (tmp_path / e / "trajectory.csv").read_text().splitlines()[0] for e in ("mujoco", "jax")}
    assert header["mujoco"] == header["jax"]
    summary = {e: json.loads((tmp_path / e / "summary.json").read_text()) for e in ("mujoco", "jax")}
    assert summary["mujoco"].keys() == summary["jax"].keys() and summary["mujoco"]["rows"] == 21
    assert "MuJoCo" in summary["mujoco"]["solver"]["solver"]
    for k in ("e_s", "e_2", "e_3"):
        assert summary["mujoco"]["final"][k] == pytest.approx(summary["jax"]["final"][k], abs=1e-12)
