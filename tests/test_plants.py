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
