"""The adaptive law (`control.AdaptiveController`, [controller] law = "adaptive"): the regressor by
automatic differentiation is exact (Y pi = M a + C v + D for any pi, the arm's own M, C, D as
reference), the law and its update are Y pi_hat - K_d e' and -Gamma Y^T e', the Lyapunov function
V = 1/2 e'^T M e' + 1/2 pi~^T Gamma^-1 pi~ has V' = -e'^T K_d e' at any state and never increases
along a run with a wrong initial estimate, and the path errors that the computed-torque law (37)
leaves with a 20 % mass error are driven below 1e-6 m."""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pathfollow.control import AdaptiveController, DynamicController, regressor
from pathfollow.robots import RTR, panda
from pathfollow.scenario import ScenarioError, build, load_scenario
from pathfollow.simulation import LoopState

RNG = np.random.default_rng(7)


def arm_cases():
    arm = panda()
    return [("rtr-physical", RTR(), RTR(m2=17.0, m3=26.0)),
            ("rtr-paper", RTR(variant="paper"), RTR(variant="paper", m2=23.0, m3=21.0)),
            ("panda+payload", arm, arm.with_payload(0.8, jnp.array([0.02, -0.01, 0.05])))]


@eqx.filter_jit
def own_torque(arm, theta, dtheta, v, a):
    """M a + C(theta, theta') v + D by the arm's own mass_matrix, coriolis (the matrix) and gravity."""
    return arm.mass_matrix(theta) @ a + arm.coriolis(theta, dtheta) @ v + arm.gravity(theta)


@pytest.mark.parametrize(("name", "model", "true"), arm_cases(), ids=lambda x: x if isinstance(x, str) else "")
def test_the_regressor_times_the_parameters_is_the_reference_torque(name, model, true):
    """Y at the model's parameters times the *true* arm's parameters equals the true arm's
    M a + C(theta, theta') v + D computed by its own mass_matrix, coriolis and gravity: the
    torque is linear in pi, and the parametrization is the dynamics' (1e-10 relative)."""
    n = model.n_joints
    for _ in range(3):
        theta, dtheta, v, a = (jnp.asarray(RNG.normal(size=n)) for _ in range(4))
        Y = regressor(model, theta, dtheta, v, a)
        want = own_torque(true, theta, dtheta, v, a)
        got = Y @ true.inertial_parameters()
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10 * float(jnp.max(jnp.abs(want))))
    assert Y.shape == (n, len(model.inertial_parameter_names()))


def test_inertial_parameters_round_trip():
    """with_inertial_parameters(inertial_parameters()) is the same arm (mass, com, inertia)."""
    arm = panda().with_payload(0.5, jnp.array([0.0, 0.03, 0.07]))
    back = arm.with_inertial_parameters(arm.inertial_parameters())
    for field in ("mass", "com", "inertia"):
        np.testing.assert_allclose(getattr(back, field), getattr(arm, field), rtol=1e-12, atol=1e-15)
    assert arm.inertial_parameter_names()[:2] == (f"{arm.body_names[0]}.m", f"{arm.body_names[0]}.mx")


def built(*overrides, name="paper-linear"):
    return build(*load_scenario(name, list(overrides)))


ADAPTIVE = ("plant.mass_scale=[1, 1, 1.2]", "controller.kp=1.0", "controller.law=adaptive", "controller.gamma=200")


def random_state(b, rng):
    """The start's state with random joint velocities and a wrong estimate."""
    st = b.state0
    plant = dataclasses.replace(st.plant, dtheta=jnp.asarray(rng.normal(size=b.loop.n)))
    return dataclasses.replace(st, plant=plant, controller=st.controller * (1 + 0.3 * rng.normal(size=st.controller.shape)))


@pytest.mark.parametrize("overrides", [ADAPTIVE, ADAPTIVE + ("controller.adapt=['m3']",)], ids=["all", "m3-only"])
def test_law_and_update_are_slotine_li_and_v_decreases_at_rate_kd(overrides):
    """At random states: u = Y pi_hat - K_d e', pi_hat' = -Gamma Y^T e' (Y formed explicitly
    here), and dV/dt = -e'^T K_d e' along the loop's vector field with the plant's true M and pi."""
    b = built(*overrides)
    loop, ctrl = b.loop, b.loop.controller
    assert isinstance(ctrl, AdaptiveController)
    true_arm = loop.plant.arm
    rng = np.random.default_rng(3)
    for t in (0.7, 4.1):
        st = random_state(b, rng)
        k, _, ref, dref, torque = loop.actuation(t, st)
        d = loop(t, st)
        e_dot = k.dtheta - ref
        Y = regressor(ctrl.model, k.theta, k.dtheta, ref, dref)
        idx = np.asarray(ctrl.adapted)
        pi_full = ctrl.model.inertial_parameters().at[idx].set(st.controller)
        np.testing.assert_allclose(torque, Y @ pi_full - ctrl.kd * e_dot, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(d.controller, -ctrl.gamma * (Y[:, idx].T @ e_dot), rtol=1e-12, atol=1e-12)
        M = true_arm.mass_matrix(k.theta)
        dM = jax.jvp(true_arm.mass_matrix, (k.theta,), (k.dtheta,))[1]
        pi_err = st.controller - true_arm.inertial_parameters()[idx]
        dV = e_dot @ M @ (d.plant.dtheta - dref) + 0.5 * e_dot @ dM @ e_dot + pi_err @ (d.controller / ctrl.gamma)
        assert float(dV) == pytest.approx(float(-e_dot @ (ctrl.kd * e_dot)), rel=1e-9)


def lyapunov(b, r):
    """V = 1/2 e'^T M e' + 1/2 pi~^T Gamma^-1 pi~ along a run, with the plant's M and pi."""
    arm, ctrl = b.loop.plant.arm, b.loop.controller
    e_dot = np.asarray(r.signals.kinematics.dtheta - r.signals.theta_dot_ref)
    M = np.asarray(jax.vmap(arm.mass_matrix)(r.signals.kinematics.theta))
    pi_err = np.asarray(r.states.controller) - np.asarray(arm.inertial_parameters())[np.asarray(ctrl.adapted)]
    return 0.5 * np.einsum("ti,tij,tj->t", e_dot, M, e_dot) + 0.5 * np.sum(pi_err**2 / np.asarray(ctrl.gamma), -1)


@pytest.mark.slow
def test_adaptive_law_removes_the_steady_error_that_computed_torque_leaves():
    """The paper's helix with m3 20 % heavier than the controller's model. (37) leaves a steady
    error (the missing gravity torque, 0.2 m3 g, is met only by K_d e' - measured |e| ~ 0.6 m);
    the adaptive law drives |e| below 1e-6 m by t = 30 s (measured ~1e-8 at Gamma = 200; the slow
    direction is m2 - m3, seen only through joint 3's gravity torque at cos theta3 = 0.1 on this
    helix) with V never increasing (to the solver's tolerance), and pi_hat -> (m2, 1.2 m3)."""
    common = ("plant.mass_scale=[1, 1, 1.2]", "controller.kp=1.0", "simulation.t_end=30", "simulation.output_dt=0.05")
    computed = built(*common)
    assert isinstance(computed.loop.controller, DynamicController)
    rc = computed.simulate()
    assert rc.outcome_name == "completed"
    assert np.max(np.abs(rc.signals.e[rc.t > 25])) > 0.1

    b = built(*common, "controller.law=adaptive", "controller.gamma=200")
    r = b.simulate()
    assert r.outcome_name == "completed"
    late = np.abs(r.signals.e[r.t > 25])
    assert np.max(late) < 1e-6, np.max(late)
    V = lyapunov(b, r)
    assert np.all(np.diff(V) <= 1e-8 * V[0]), np.max(np.diff(V))
    assert V[-1] < 1e-6 * V[0]
    np.testing.assert_allclose(r.states.controller[-1], [20.0, 24.0], rtol=1e-6)


@pytest.mark.slow
def test_sampled_adaptive_law_at_one_millisecond():
    """Sampled at 1 ms, the estimate updated once per period (Euler): the error still converges,
    more slowly than in the continuous loop. Why: e' and pi~ form an oscillator (M e'' ~ Y pi~ -
    K_d e', pi~' = -Gamma Y^T e'), omega^2 ~ Gamma |Y|^2 / M ~ 1e3 s^-2 here, damped at
    K_d / 2M ~ 0.6 s^-1; the zero-order hold's delay of T/2 takes ~omega^2 T / 2 ~ 0.5 s^-1 of
    that damping away. Measured: max |e| 9.3e-5, 4.7e-5, 2.4e-5 m over 15-20, 20-25, 25-30 s
    (halving every 5 s), estimate (20.014, 24.014) at 30 s; the computed-torque law with the
    true model, sampled the same way, reaches 2e-12 m."""
    b = built(*ADAPTIVE, "simulation.t_end=30", "simulation.output_dt=0.1", "control.period=1e-3", "control.substeps=2")
    r = b.simulate()
    assert r.outcome_name == "completed"
    e = np.abs(np.asarray(r.signals.e))
    before, last = np.max(e[(r.t > 20) & (r.t <= 25)]), np.max(e[r.t > 25])
    assert last < 5e-5 and last < 0.7 * before, (before, last)
    np.testing.assert_allclose(r.states.controller[-1], [20.0, 24.0], rtol=2e-3)


def test_loop_state_carries_the_estimate():
    b = built(*ADAPTIVE)
    assert isinstance(b.state0, LoopState)
    np.testing.assert_array_equal(b.state0.controller, [20.0, 20.0])
    assert b.loop.controller.parameter_names() == ("m2", "m3")


def write(tmp_path, text):
    f = tmp_path / "bad.toml"
    f.write_text('[robot]\nmodel = "rtr"\n[controller]\n' + text)
    return str(f)


@pytest.mark.parametrize(("text", "key", "words"), [
    ('law = "adaptive"\ngamma = 0\n', "[controller] gamma", "> 0"),
    ('law = "adaptive"\ngamma = [1, -2]\n', "[controller] gamma", "> 0"),
    ('law = "adaptive"\ngamma = [1, 2, 3]\n', "[controller] gamma", "one per adapted parameter"),
    ('law = "adaptive"\nadapt = ["m4"]\n', "[controller] adapt", "valid: m2, m3"),
    ('law = "adaptive"\nadapt = ["m2", "m2"]\n', "[controller] adapt", "twice"),
    ("gamma = 5\n", "[controller] gamma", 'only with law = "adaptive"'),
    ('law = "learned"\n', "[controller] law", "'computed' or 'adaptive'"),
])
def test_bad_adaptive_keys_name_the_key(tmp_path, text, key, words):
    with pytest.raises(ScenarioError) as info:
        build(*load_scenario(write(tmp_path, text)))
    msg = str(info.value)
    assert "\n" not in msg and f": {key}" in msg and words in msg, msg


def test_the_computed_torque_law_has_no_state_of_its_own():
    """(37) keeps the loop state's controller slot empty: None at the start and as its rate."""
    b = built()
    assert b.state0.controller is None
    assert b.loop(0.0, b.state0).controller is None
