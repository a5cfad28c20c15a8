"""Sweeps over the plant (issue 10): sampled control batched on the JAX plant, a Monte-Carlo over
model errors and noise seeds whose rows equal single runs with the same numbers, and the plant
keys (payload, mass scale, seed, Gamma) putting into a case exactly the plant a single run builds."""

import jax
import numpy as np
import pytest

from pathfollow.scenario import build, load_scenario
from pathfollow.sweep import GridError, apply_case, make_template, run_sweep

SAMPLED = ["simulation.t_end=5", "simulation.output_dt=0.5", "control.period=0.01", "control.substeps=2",
           "controller.kp=1", "plant.noise_theta=1e-4", "plant.noise_dtheta=1e-3"]


@pytest.mark.slow
@pytest.mark.long  # a vmapped sampled solve and two single runs
def test_a_sampled_monte_carlo_over_mass_error_and_seed_equals_single_runs():
    """Four cases (m3 error x noise seed) in one vmapped sampled solve: each row's final errors and
    peak torques are those of `pathfollow run` with the same numbers (to 1e-9), and the seeds do
    change the outcome (the noise is drawn per case, not shared)."""
    grid = {"plant.mass_scale[2]": [1.0, 1.2], "plant.seed": [0.0, 7.0]}
    table = run_sweep("paper-linear", grid, overrides=SAMPLED, chunk_size=4)
    assert list(table["status"]) == ["done"] * 4
    for i in (0, 3):
        scale, seed = table["plant.mass_scale[2]"][i], int(table["plant.seed"][i])
        b = build(*load_scenario("paper-linear", SAMPLED + [f"plant.mass_scale=[1, 1, {scale}]", f"plant.seed={seed}"]))
        r = b.simulate()
        for j, name in enumerate(("e_s", "e_2", "e_3")):
            assert table[f"final_{name}"][i] == pytest.approx(float(r.signals.e[-1][j]), rel=1e-9, abs=1e-12)
        assert table["peak_u2"][i] == pytest.approx(float(np.max(np.abs(r.signals.torque[:, 1]))), rel=1e-9)
    assert table["final_e_2"][0] != table["final_e_2"][1]  # another seed, other noise
    assert abs(table["final_e_2"][2]) > 10 * abs(table["final_e_2"][0])  # the 20 % mass error is seen


@pytest.mark.slow
@pytest.mark.long  # the Panda's start (inverse kinematics) twice, ~12 s
def test_plant_keys_build_the_plant_a_single_run_builds():
    """plant.payload.mass / com[i] and plant.mass_scale[i] on the Panda: the case's plant arm is
    the one `build` makes from the same numbers; plant.seed gives the same noise key."""
    base = ["control.period=0.01", "plant.noise_theta=1e-4", "plant.payload={mass = 0.5, com = [0.0, 0.0, 0.05]}"]
    scenario, label = load_scenario("panda-helix", base)
    tpl = make_template(scenario, label)
    numbers = {"plant.payload.mass": 1.5, "plant.payload.com[0]": 0.02, "plant.mass_scale[6]": 0.9, "plant.seed": 11.0}
    case = apply_case(tpl, numbers)
    single = build(*load_scenario("panda-helix", base + [
        "plant.payload={mass = 1.5, com = [0.02, 0.0, 0.05]}", "plant.mass_scale=[1, 1, 1, 1, 1, 1, 0.9]",
        "plant.seed=11"]))
    got, want = case["loop"].plant, single.loop.plant
    for field in ("mass", "com", "inertia"):
        np.testing.assert_allclose(getattr(got.plant.arm, field), getattr(want.plant.arm, field), rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(got.key, want.key)
    np.testing.assert_array_equal(case["loop"].controller.model.mass, single.loop.controller.model.mass)  # model unchanged


@pytest.mark.parametrize(("grid", "overrides", "words"), [
    ({"plant.payload.mass": [1.0]}, [], "carries a payload"),
    ({"plant.seed": [1.0]}, [], "needs measurement noise"),
    ({"controller.gamma": [1.0]}, [], 'controller.law = "adaptive"'),
    ({"plant.mass_scale[1]": [-1.0]}, [], "> 0"),
    ({"reference.c0": [0.1]}, [], "needs reference.s_d = \"quadratic\" \\(the scenario has reference.s_d = 'linear'\\)"),
    ({"initial.offset[0]": [0.1]}, ["initial.theta=[0.5, 0.0, 1.4]"], "needs an offset start"),
    ({"controller.kd[3]": [1.0]}, [], "controller.kd has 3 joints"),
])
def test_bad_plant_grids(grid, overrides, words):
    with pytest.raises(GridError, match=words):
        run_sweep("paper-linear", grid, overrides=overrides)


def test_the_seed_key_is_the_single_runs_key():
    """jax.random.key of a traced seed and of the Python int give the same key data."""
    from pathfollow.scenario._numbers import _seed

    b = build(*load_scenario("paper-linear", ["control.period=0.01", "plant.noise_theta=1e-4", "plant.seed=123"]))

    def key_for(v):
        case = {"loop": b.loop}
        _seed(case, v)
        return case["loop"].plant.key

    np.testing.assert_array_equal(jax.jit(key_for)(123.0), b.loop.plant.key)
