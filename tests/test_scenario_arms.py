"""Arms other than the RTR in scenario files: URDF, MJCF and bundled arms build into a closed
loop with n joints; bad files, names and per-joint lists are one-line errors naming the key;
the Panda follows its bundled helix to 1e-6 m without reaching a joint limit."""

import shutil
from importlib import resources

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pathfollow.scenario import ScenarioError, build, load_scenario
from pathfollow.simulation import simulate

pytestmark = pytest.mark.slow  # compiles 6- and 7-joint arms (left out by `make test-fast`)

RTR_XML = resources.files("pathfollow.robots") / "models" / "rtr.xml"


def write(tmp_path, text, name="s.toml"):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


def bad(f, overrides=()):
    with pytest.raises(ScenarioError) as info:
        s, label = load_scenario(f, list(overrides))
        build(s, label)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f), msg
    return msg


def test_an_mjcf_file_relative_to_the_scenario_builds_the_rtr(tmp_path):
    shutil.copy(str(RTR_XML), tmp_path / "arm.xml")
    sub = tmp_path / "elsewhere"
    sub.mkdir()
    f = write(tmp_path, '[robot]\nmodel = "mjcf"\nfile = "arm.xml"\nend_effector = "ee"\n')
    s, label = load_scenario(f)
    assert s.robot.file == str(tmp_path / "arm.xml")
    b = build(s, label)
    assert b.loop.n == 3 and np.asarray(b.state0.plant.theta).shape == (3,)
    # the start is the same point as the closed-form RTR's (IK by damped least squares here)
    rtr = build(*load_scenario("paper-linear"))
    np.testing.assert_allclose(np.asarray(b.loop.controller.model.fk(b.state0.plant.theta)),
                               np.asarray(rtr.loop.controller.model.fk(rtr.state0.plant.theta)), atol=1e-9)


def test_file_errors_name_the_key(tmp_path):
    msg = bad(write(tmp_path, '[robot]\nmodel = "urdf"\nfile = "missing.urdf"\nend_effector = "tool0"\n'))
    assert "[robot] file" in msg and "missing.urdf" in msg
    (tmp_path / "broken.urdf").write_text("<robot name='x'><link name='a'>")
    msg = bad(write(tmp_path, '[robot]\nmodel = "urdf"\nfile = "broken.urdf"\nend_effector = "a"\n'))
    assert "[robot] file" in msg and "broken.urdf" in msg
    shutil.copy(str(RTR_XML), tmp_path / "arm.xml")
    msg = bad(write(tmp_path, '[robot]\nmodel = "mjcf"\nfile = "arm.xml"\nend_effector = "nowhere"\n'))
    assert "[robot] end_effector" in msg and "nowhere" in msg and "ee" in msg  # lists the valid names
    msg = bad(write(tmp_path, '[robot]\nmodel = "mjcf"\nfile = "arm.xml"\n'))
    assert "[robot] end_effector" in msg or "[robot] file" in msg


def test_keys_of_other_models_are_errors(tmp_path):
    assert "not used with" in bad(write(tmp_path, '[robot]\nmodel = "panda"\nl2 = 0.5\n'))
    assert "[controller] model_variant" in bad("paper-linear", ["robot.model=panda", "controller.model_variant=paper"])


def test_per_joint_lists_follow_the_arm():
    b = build(*load_scenario("panda-helix"))
    assert b.loop.n == 7 and len(b.scenario.controller.kd) == 7 and b.scenario.initial.dtheta == [0.0] * 7
    assert "needs 1 or 7 entries (the arm has 7 joints), got 3" in bad("panda-helix", ["controller.kd=[1.0, 2.0, 3.0]"])
    assert "[initial] theta" in bad("panda-helix", ["initial.theta=[0.0, 0.1, 0.2]"])
    assert "formulation" in bad("panda-helix", ["controller.formulation=paper"])


def test_a_start_outside_the_joint_limits_is_bad_input():
    # panda_joint4 must stay in [-3.0718, -0.0698] rad
    msg = bad("panda-helix", ["initial.theta=[0.0, -0.785, 0.0, 0.5, 0.0, 1.57, 0.785]"])
    assert "[initial] theta" in msg and "joint 4" in msg and "outside its limits" in msg


@eqx.filter_jit
def _lyapunov_rate(loop, t, y):
    """V' of (39) along the closed loop by jax.jvp (with the plant's M), and -e'^T K_d e' (40)."""
    model, arm = loop.controller.model, loop.plant.arm

    def V(t, y):
        th, dth = y.plant.theta, y.plant.dtheta
        e = dth - loop.controller.kinematic.theta_dot_ref(model, t, th, y.s, y.u)
        return 0.5 * e @ arm.mass_matrix(th) @ e, e

    (_, e), (dv, _) = jax.jvp(V, (t, y), (jnp.ones_like(t), loop(t, y)))
    return dv, -e @ (loop.controller.kd * e)


@pytest.mark.slow
@pytest.mark.long  # a whole 7-joint closed-loop run: `make test-long`
def test_the_panda_follows_its_helix():
    """7 joints: converges to 1e-6 m with no joint limit reached, the errors decay as exp(-K_p t)
    (the null-space motion does not disturb them), V (39) never increases and V' = -e'^T K_d e'."""
    b = build(*load_scenario("panda-helix", ["simulation.t_end=25", "simulation.output_dt=0.5"]))
    r = simulate(b.loop, b.state0, **b.simulate_kwargs())
    assert r.status == "done", r.reason
    e = np.abs(np.asarray(r.signals.e))
    assert e[-1].max() < 1e-6 and e[0].max() > 0.02
    lo, hi = (np.asarray(x) for x in b.loop.controller.model.joint_limits())
    theta = np.asarray(r.signals.kinematics.theta)
    assert np.all(theta > lo + 0.05) and np.all(theta < hi - 0.05)  # no limit reached, with room to spare
    V = np.asarray(r.signals.V)
    assert np.all(np.diff(V) <= 1e-12 * V[0])  # (39) never increases with 7 joints
    kp = np.asarray(b.loop.controller.kinematic.kp)
    window = r.t >= 8  # after the dynamic transient
    for j in (1, 2):  # e_2, e_3 start at 0.03 m: exp(-K_p t) over four decades
        slope = np.polyfit(r.t[window], np.log(e[window, j]), 1)[0]
        assert abs(slope + kp[j]) < 1e-3 * kp[j], (j, slope)
    rows = [0, 2, 5, 10]
    states = jax.tree.map(lambda x: jnp.asarray(x[rows]), r.states)
    dv, expected = jax.vmap(lambda t, y: _lyapunov_rate(b.loop, t, y))(jnp.asarray(r.t[rows]), states)
    np.testing.assert_allclose(np.asarray(dv), np.asarray(expected), rtol=1e-8, atol=1e-14)
    assert np.asarray(expected)[0] < -1e-6  # the transient, where V' is not negligible
