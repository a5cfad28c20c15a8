"""The plant where it differs from the controller's model (issue 10): torque limits applied where
the plant receives the torque, and reported."""

from __future__ import annotations

import numpy as np
import pytest

from pathfollow.io import summarize, trajectory_columns
from pathfollow.scenario import build, load_scenario
from pathfollow.simulation import simulate

pytestmark = pytest.mark.slow  # a whole closed-loop run


def test_the_plant_never_receives_more_than_its_torque_limit():
    limit = np.array([3.0, 395.0, 6.0])  # peaks without limits: 3.83, 395.9, 7.68
    b = build(*load_scenario("paper-linear", [f"plant.torque_limit={limit.tolist()}", "simulation.t_end=30"]))
    r = simulate(b.loop, b.state0, **b.simulate_kwargs())
    cols = trajectory_columns(r)
    u = np.stack([cols[f"u{i}"] for i in (1, 2, 3)], axis=1)
    flags = np.stack([cols[f"saturated{i}"] for i in (1, 2, 3)], axis=1).astype(bool)
    assert np.all(np.abs(u) <= limit * (1 + 1e-15))
    assert flags.any() and not flags.all()  # the limits bite, somewhere, sometimes
    np.testing.assert_array_equal(np.abs(u[flags]), np.broadcast_to(limit, u.shape)[flags])
    assert np.all(np.abs(u[~flags]) <= np.broadcast_to(limit, u.shape)[~flags])
    summary = summarize(r, scenario_name="limited", state0=b.state0, loop=b.loop)
    fraction = summary["saturated_fraction"]
    assert set(fraction) == {"u1", "u2", "u3"} and all(0.0 <= v <= 1.0 for v in fraction.values())
    assert max(fraction.values()) > 0.0


def test_a_control_period_runs_the_sampled_loop_from_the_scenario():
    """[control] period and substeps route `Built.simulate` to the sampled loop with those numbers
    (how close it is to the continuous run: tests/test_sampled.py)."""
    from pathfollow.simulation import simulate_sampled

    b = build(*load_scenario("paper-linear", ["control.period=0.002", "control.substeps=3", "simulation.t_end=4",
                                              "simulation.output_dt=0.01"]))
    r = b.simulate()
    assert r.status == "done" and "zero-order hold" in r.solver and "0.002" in r.solver and "(3 per period)" in r.solver
    direct = simulate_sampled(b.loop, b.state0, 4.0, 0.01, period=0.002, substeps=3)
    np.testing.assert_array_equal(np.asarray(r.signals.e), np.asarray(direct.signals.e))
    np.testing.assert_array_equal(r.t, direct.t)
    assert r.t[-1] == pytest.approx(4.0) and len(r.t) == 401


def test_measurement_noise_is_gaussian_per_sample_and_reproducible():
    """NoisyMeasurement: sample k's noise is N(0, sigma^2) per component, independent across
    samples, the same for the same seed and sample, held by the vector field (rate 0)."""
    import jax
    import jax.numpy as jnp

    from pathfollow.plants import NoisyMeasurement, RigidBodyPlant
    from pathfollow.robots import RTR

    plant = NoisyMeasurement.seeded(RigidBodyPlant(RTR()), [1e-3, 2e-3, 3e-3], 0.5, seed=7)
    state = plant.init(jnp.array([0.1, 0.2, 0.3]), jnp.zeros(3))
    draws = jax.vmap(lambda k: jnp.concatenate(plant.measure(plant.sample(state, k))))(jnp.arange(20000))
    noise = np.asarray(draws) - np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    sigma = np.array([1e-3, 2e-3, 3e-3, 0.5, 0.5, 0.5])
    np.testing.assert_allclose(noise.std(axis=0), sigma, rtol=0.03)
    assert np.all(np.abs(noise.mean(axis=0)) < 4 * sigma / np.sqrt(len(noise)))
    assert abs(np.corrcoef(noise[:-1, 0], noise[1:, 0])[0, 1]) < 0.03  # independent across samples
    again = NoisyMeasurement.seeded(RigidBodyPlant(RTR()), [1e-3, 2e-3, 3e-3], 0.5, seed=7)
    np.testing.assert_array_equal(np.asarray(again.sample(state, 5).noise), noise[5] * 0 + np.asarray(plant.sample(state, 5).noise))
    other = NoisyMeasurement.seeded(RigidBodyPlant(RTR()), [1e-3, 2e-3, 3e-3], 0.5, seed=8)
    assert not np.allclose(np.asarray(other.sample(state, 5).noise), np.asarray(plant.sample(state, 5).noise))
    rate = plant.vector_field(0.0, plant.sample(state, 3), jnp.zeros(3))
    assert np.all(np.asarray(rate.noise) == 0)


def test_noise_leaves_an_error_floor_that_scales_with_it():
    """A sampled run with noisy joint positions: the path error settles at a floor proportional
    to the noise (sigma 1e-5 vs 1e-4 rad: ten times smaller), and the same seed repeats the run."""
    def run(sigma, seed=1):
        b = build(*load_scenario("paper-linear", ["control.period=0.01", "control.substeps=2", "simulation.t_end=150",
                                                  "simulation.output_dt=0.5", "controller.kp=0.2",
                                                  f"plant.noise_theta={sigma}", f"plant.seed={seed}"]))
        r = b.simulate()
        late = r.t > 100
        return np.sqrt(np.mean(np.asarray(r.signals.e)[late, 1:] ** 2)), r

    big, r1 = run(1e-4)
    small, _ = run(1e-5)
    _, r1_again = run(1e-4)
    assert 6 < big / small < 15, (big, small)
    np.testing.assert_array_equal(np.asarray(r1.signals.e), np.asarray(r1_again.signals.e))
