"""The closed loop's parts kept apart: the start check is one traceable function (a single run
and a sweep give the same verdict however the start is given), the controller's model shapes the
torques but not how s is defined, the plant steps under a held torque, every outcome has one
message, and the plots leave matplotlib's backend alone."""

import os
import subprocess
import sys

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pathfollow.geometry import FrenetFrame, ParametricCurve
from pathfollow.plants import JointState, RigidBodyPlant
from pathfollow.robots import RTR
from pathfollow.scenario import ScenarioError, build, build_loop, load_scenario, start_arguments
from pathfollow.simulation import KINDS, RESULTS, LoopState, check_start, code_of, describe


def _theta_at(offset):
    """Joint angles that put the end-effector at r(0) + q2 N(0) + q3 B(0) of the paper's helix."""
    scenario, label = load_scenario("paper-linear", [f"initial.offset={list(offset)}"])
    return [float(v) for v in build(scenario, label).state0.plant.theta]


def test_a_start_outside_the_configured_tube_is_rejected_however_it_is_given():
    """Regression: r(0) + 0.6 B with tube = 0.2 (kappa |q| = 0.3) was rejected as an offset but
    accepted as joint angles (the projection ignored the configured tube) and then stopped at
    t = 8.25 s for leaving the tube."""
    theta = _theta_at((0.0, 0.6))
    for start, key in ((["initial.offset=[0, 0.6]"], "[initial] offset"), ([f"initial.theta={theta}"], "[initial] theta")):
        scenario, label = load_scenario("paper-linear", ["simulation.tube=0.2", *start])
        with pytest.raises(ScenarioError, match="tube") as info:
            build(scenario, label)
        assert f": {key}:" in str(info.value)
        resolved, loop = build_loop(scenario, label)
        check = check_start(loop, **start_arguments(resolved))
        assert not bool(check.inside_tube) and float(check.tube_measure) == pytest.approx(0.3, rel=1e-9)
        assert bool(check.reachable & check.regular & check.frame_exists & check.arm_margin & check.unique_projection)
    # the same point with the default tube 0.9 is a valid start both ways
    for start in (["initial.offset=[0, 0.6]"], [f"initial.theta={theta}"]):
        scenario, label = load_scenario("paper-linear", start)
        assert float(build(scenario, label).state0.s) == pytest.approx(0.0, abs=1e-9)


def test_a_sweep_gives_the_start_the_verdict_of_a_single_run():
    """The sweep's start of a case (traced, vmapped over the cases) is `check_start` too."""
    from pathfollow.sweep import apply_case, case_start, make_template

    theta = _theta_at((0.0, 0.6))
    for start in ("initial.offset=[0, 0.6]", f"initial.theta={theta}"):
        scenario, label = load_scenario("paper-linear", [start])
        tpl = make_template(scenario, label)
        starts = eqx.filter_jit(jax.vmap(lambda v: case_start(tpl, apply_case(tpl, {"simulation.tube": v}))))
        states, ok = starts(jnp.asarray([0.2, 0.9]))
        assert list(np.asarray(ok)) == [False, True], start
        np.testing.assert_allclose(np.asarray(states.plant.theta[1]), theta, rtol=0, atol=1e-12)


def test_the_controllers_model_changes_the_torque_not_the_path_coordinates():
    scenario, label = load_scenario("paper-linear")
    b = build(scenario, label)
    wrong = eqx.tree_at(lambda l: l.controller.model, b.loop, RTR(m3=jnp.asarray(35.0), variant="paper"))
    state = LoopState(plant=JointState(b.state0.plant.theta, jnp.asarray([0.2, -0.1, 0.4])), s=b.state0.s,
                      u=b.state0.u)
    right, bad = (eqx.filter_jit(lambda l: l.signals(jnp.asarray(3.0), state))(loop) for loop in (b.loop, wrong))
    for name in ("ds", "du", "e", "tube", "s_d"):
        np.testing.assert_allclose(np.asarray(getattr(right, name)), np.asarray(getattr(bad, name)), rtol=0, atol=1e-15,
                                   err_msg=name)
    np.testing.assert_allclose(np.asarray(right.kinematics.q), np.asarray(bad.kinematics.q), rtol=0, atol=1e-15)
    assert np.max(np.abs(np.asarray(right.torque) - np.asarray(bad.torque))) > 1.0


def test_the_plant_steps_under_a_held_torque():
    """RigidBodyPlant.step (RK4 with the torque held) against diffrax at 1e-12 on the same field."""
    plant = RigidBodyPlant(RTR())
    state = plant.init(jnp.asarray([0.3, 0.1, 0.8]), jnp.asarray([0.5, -0.2, 1.0]))
    torque = jnp.asarray([2.0, 400.0, -5.0])
    dt = 0.05
    sol = diffrax.diffeqsolve(diffrax.ODETerm(lambda t, y, a: plant.vector_field(t, y, torque)), diffrax.Dopri8(),
                              0.0, dt, None, state, stepsize_controller=diffrax.PIDController(rtol=1e-12, atol=1e-12))
    exact = np.concatenate([sol.ys.theta[-1], sol.ys.dtheta[-1]])
    errors = []
    for substeps in (5, 10):
        y = eqx.filter_jit(plant.step)(0.0, state, torque, dt, substeps)
        errors.append(np.max(np.abs(np.concatenate([y.theta, y.dtheta]) - exact)))
    assert errors[1] < 1e-9 and errors[0] / errors[1] > 12  # fourth order: ~16x per halving
    moved = np.max(np.abs(np.concatenate([state.theta, state.dtheta]) - exact))
    assert moved > 1e-2


def test_every_outcome_has_a_kind_and_a_complete_message():
    values = {"singular_margin": 0.01, "tube": 0.9, "kappa_min": 1e-6, "q2_switch": 1e-3, "max_steps": 50, "u_zero": 0.5,
              "limit_margin": 1e-3, "length": 1.5}
    assert set(KINDS) == {name for name in RESULTS._name_to_item}
    for name, kind in KINDS.items():
        text = describe(code_of(name), values)
        assert (text is None) == (name == "completed")
        assert text is None or ("{" not in text and "nan" not in text)
        assert kind.status in ("done", "stopped", "invalid")
        assert (kind.exit_code == 0) == (kind.status == "done")
    assert "u = 0.5" in describe(code_of("curvature_zero"), values)
    assert "50" in describe(code_of("max_steps"), values)


def test_the_frenet_frame_locates_the_zeros_of_the_curvature():
    """y = 0.3 u^3 has its inflection at u = 0: the frame stops a run that starts at u < 0 there."""
    frame = FrenetFrame(ParametricCurve(x=lambda u: u, y=lambda u: 1.2 + 0.3 * u**3, z=lambda u: 1.0 + 0 * u))
    ready = frame.prepare(-2.0, 2.0)
    np.testing.assert_allclose(np.asarray(ready.zeros), [0.0], atol=1e-8)
    assert ready.prepare(-5.0, 5.0) is ready  # located once
    conds = ready.stop_conditions(jnp.asarray(-1.0))
    names = [c[0] for c in conds]
    assert names == ["curvature", "curvature_zero", "curvature_zero"]
    point = ready.point(jnp.asarray(-0.5))
    below, above = (float(c[1](point, jnp.asarray(-0.5))) for c in conds[1:])
    assert below > 1e200 and above == pytest.approx(0.5 - 1e-6, abs=1e-8)
    assert conds[2][2]["u_zero"] == pytest.approx(0.0, abs=1e-8)


def test_the_plots_leave_the_matplotlib_backend_alone():
    code = "import matplotlib; import pathfollow.plots, pathfollow.paper; print(matplotlib.get_backend())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "MPLBACKEND": "svg"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().lower() == "svg"
