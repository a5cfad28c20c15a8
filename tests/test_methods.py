"""`simulate(..., method=...)` (issue 20, item 2): one entry point for every way to run a loop -
`Continuous` is the diffrax solve with its numerical choices, `Sampled` the held-torque loop,
`MuJoCo` MuJoCo as the plant; a scenario's `Built.method()` says which it runs."""

from __future__ import annotations

import numpy as np
import pytest

from pathfollow.scenario import build, load_scenario
from pathfollow.simulation import Continuous, MuJoCo, Sampled, default_solver, simulate, simulate_sampled

pytestmark = pytest.mark.slow  # closed-loop runs (left out by `make test-fast`)

SHORT = ["simulation.t_end=4", "simulation.output_dt=0.5"]


def _same(a, b):
    assert a.outcome == b.outcome and a.stats == b.stats and a.solver == b.solver
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.states.plant.theta, b.states.plant.theta)
    np.testing.assert_array_equal(a.signals.torque, b.signals.torque)


def test_continuous_is_the_default_solve_with_its_choices():
    b = build(*load_scenario("paper-linear", SHORT))
    plain = simulate(b.loop, b.state0, 4.0, 0.5)
    _same(simulate(b.loop, b.state0, 4.0, 0.5, method=Continuous()), plain)
    _same(simulate(b.loop, b.state0, 4.0, 0.5, method=Continuous(solver=default_solver(), max_steps=100_000)), plain)
    assert isinstance(b.method(), Continuous) and b.method().max_steps == b.scenario.simulation.max_steps
    _same(b.simulate(), simulate(b.loop, b.state0, 4.0, 0.5, **{k: v for k, v in b.simulate_kwargs().items()
                                                              if k not in ("t_end", "output_dt")}))
    short = simulate(b.loop, b.state0, 4.0, 0.5, method=Continuous(max_steps=20))
    assert short.event == "solver" and "max_steps = 20" in short.reason  # the method's choice is the one used


def test_sampled_is_the_held_torque_loop():
    b = build(*load_scenario("paper-linear", [*SHORT, "control.period=0.01", "control.substeps=2"]))
    assert b.method() == Sampled(period=0.01, substeps=2)
    _same(b.simulate(), simulate_sampled(b.loop, b.state0, 4.0, 0.5, period=0.01, substeps=2))


def test_a_plant_that_integrates_itself_is_run_by_its_own_loop():
    b = build(*load_scenario("paper-linear", [*SHORT, "control.period=0.01", "plant.engine=mujoco"]))
    assert b.method() == MuJoCo(period=0.01)


def test_choices_beside_a_method_are_refused():
    b = build(*load_scenario("paper-linear", SHORT))
    with pytest.raises(TypeError, match="in the method"):
        simulate(b.loop, b.state0, 4.0, 0.5, method=Continuous(), max_steps=10)
