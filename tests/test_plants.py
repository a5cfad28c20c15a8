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
    """[control] period routes `Built.simulate` to the sampled loop: the torque rows are the ones
    held over each period (constant between samples: rows every output_dt = 5 periods differ), and
    with a 1 ms period the errors follow the continuous run's closely."""
    b = build(*load_scenario("paper-linear", ["control.period=0.001", "control.substeps=1", "simulation.t_end=10",
                                              "simulation.output_dt=0.005"]))
    r = b.simulate()
    assert r.status == "done" and "zero-order hold" in r.solver and "0.001" in r.solver
    c = build(*load_scenario("paper-linear", ["simulation.t_end=10", "simulation.output_dt=0.005"]))
    continuous = c.simulate()
    e, e_c = np.asarray(r.signals.e), np.asarray(continuous.signals.e)
    assert e.shape == e_c.shape and np.max(np.abs(e - e_c)) < 1e-3 * np.max(np.abs(e_c))
    assert np.max(np.abs(e - e_c)) > 0  # not the continuous run itself
