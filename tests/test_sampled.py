"""Sampled control on the JAX plant (`simulate_sampled`): the torque is computed at the samples and
held over each period (the plant's own held-torque step gives the same states), the sampled run
converges to the continuous one at first order in the period (zero-order hold), a stop condition
ends the run at the first sample past it, and bad arguments are one-line ValueErrors."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pathfollow.scenario import build, load_scenario
from pathfollow.simulation import prepared, simulate, simulate_sampled

SUBSTEPS = 2  # one value throughout: the runs below of as many output rows share one compilation


def built(*overrides, name="paper-linear"):
    return build(*load_scenario(name, list(overrides)))


@pytest.fixture(scope="module")
def linear():
    return built("simulation.t_end=20")


@pytest.mark.slow
def test_converges_to_the_continuous_run_at_first_order_in_the_period(linear):
    b = linear
    cont = simulate(b.loop, b.state0, 20.0, 1.0, solver=b.solver, stepsize_controller=b.stepsize_controller)
    errors = []
    for period in (0.02, 0.01):
        r = simulate_sampled(b.loop, b.state0, 20.0, 1.0, period=period, substeps=SUBSTEPS)
        assert r.outcome_name == "completed" and r.t_final == pytest.approx(20.0)
        np.testing.assert_allclose(r.t, cont.t, atol=1e-12)
        errors.append(np.max(np.abs(r.signals.e[-1] - cont.signals.e[-1])))
    ratio = errors[0] / errors[1]
    assert ratio >= 1.6 and ratio <= 2.6, (errors, ratio)  # zero-order hold: first order
    assert errors[1] < 1e-3, errors  # measured 3.6e-4 m at period = 0.01 s
    assert errors[1] > 1e-6, errors  # the hold is seen: the sampled run is not the continuous one


@pytest.mark.slow
def test_the_torque_is_held_over_each_period(linear):
    """Twenty periods of the sampled run, each redone by hand: the torque from the loop's
    actuation at the sample, then the plant's own held-torque step (AbstractPlant.step, RK4)."""
    b, period = linear, 0.01
    r = simulate_sampled(b.loop, b.state0, 20 * period, period, period=period, substeps=SUBSTEPS)
    assert len(r.t) == 21 and r.stats["num_steps"] == 20 * SUBSTEPS
    loop = prepared(b.loop, b.state0, jnp.asarray(r.t))
    states = jax.tree.map(jnp.asarray, r.states)
    for k in range(20):
        state_k = jax.tree.map(lambda x: x[k], states)
        torque = loop.actuation(jnp.asarray(r.t[k]), state_k)[-1]
        np.testing.assert_allclose(r.signals.torque[k], np.asarray(torque), rtol=1e-12, atol=1e-12)
        expected = loop.plant.step(r.t[k], state_k.plant, torque, period, SUBSTEPS)
        np.testing.assert_allclose(r.states.plant.theta[k + 1], np.asarray(expected.theta), rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.states.plant.dtheta[k + 1], np.asarray(expected.dtheta), rtol=0, atol=1e-12)
    assert np.ptp(r.signals.torque[:, 0]) > 1e-3  # the torque does change from sample to sample
    assert np.all(np.diff(r.states.s) != 0)  # the foot point moves with the plant


@pytest.mark.slow
def test_a_stop_condition_ends_the_run_at_a_sample():
    b, period = built("simulation.tube=0.1", "initial.dtheta=[2, 0, 0]", "simulation.t_end=20"), 0.01
    cont = simulate(b.loop, b.state0, 20.0, 0.5, solver=b.solver, stepsize_controller=b.stepsize_controller)
    assert cont.outcome_name == "tube"
    r = simulate_sampled(b.loop, b.state0, 20.0, period, period=period, substeps=SUBSTEPS)
    assert r.outcome_name == r.event == "tube" and r.status == "stopped" and "tube" in r.reason
    assert abs(r.t_final - cont.t_final) <= period, (r.t_final, cont.t_final)
    assert r.t[-1] == r.t_final and r.t_final / period == pytest.approx(round(r.t_final / period), abs=1e-9)
    # the first sample where the tube measure reached the tube, not one later
    assert r.signals.tube[-2] < 0.1 <= r.signals.tube[-1], r.signals.tube[-3:]
    assert r.stats["num_periods"] == round(r.t_final / period)


def test_bad_arguments_are_one_line_value_errors(linear):
    b = linear
    cases = [
        (dict(period=0.0), "period must be > 0"),
        (dict(period=-0.01), "period must be > 0"),
        (dict(period=30.0), "must not exceed t_end"),
        (dict(period=0.01, substeps=0), "substeps must be an integer >= 1"),
        (dict(period=0.03), "must be a multiple of the control period"),  # output_dt = 1
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message) as info:
            simulate_sampled(b.loop, b.state0, 20.0, 1.0, **kwargs)
        assert "\n" not in str(info.value)
    paper = built("simulation.t_end=20", "controller.formulation=paper")
    with pytest.raises(ValueError, match="formulation 'consistent'") as info:
        simulate_sampled(paper.loop, paper.state0, 20.0, 1.0, period=0.01)
    assert "\n" not in str(info.value)


@pytest.mark.slow
def test_an_output_step_a_float_multiple_of_the_period_is_accepted(linear):
    """0.3 / 0.1 is 2.9999999999999996 in floating point: within 1e-9, a multiple."""
    b = linear
    r = simulate_sampled(b.loop, b.state0, 0.6, 0.3, period=0.1, substeps=1)
    np.testing.assert_allclose(r.t, [0.0, 0.3, 0.6], atol=1e-12)
