"""Tuning by the gradient through the simulation (`pathfollow tune`, `pathfollow.tune`): the
gradient of every objective and constraint against central finite differences of the same run,
continuous (diffrax, RecursiveCheckpointAdjoint) and sampled (the scan of RK4 periods); the bounded
coordinates; bad input as one `error:` line with exit 2; the outputs of a short tuning."""

import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.scenario import load_scenario
from pathfollow.sweep import make_template
from pathfollow.tuning import (
    Constraints,
    Parameter,
    TuneError,
    constraint_values,
    parse_objective,
    parse_parameter,
    run_case,
    sample_times,
)

from support import one_error_line

runner = CliRunner()
KEYS = ("controller.kp", "controller.kd")
# three points of (K_p, K_d) per case; a 2 cm tolerance is crossed within the short horizons
POINTS = [(0.3, 30.0), (0.5, 50.0), (0.8, 80.0)]
TOL, WIDTH = 0.02, 0.05


def _functions(overrides, t_end):
    scenario, label = load_scenario("paper-linear", [f"simulation.t_end={t_end}", *overrides])
    tpl = make_template(scenario, label)
    ts = sample_times(t_end, scenario.simulation.output_dt, scenario.control.period)
    # limits the runs exceed (the penalties must have a derivative to check)
    constraints = Constraints(max_torque=(2.0, 393.0, 3.0), max_error=0.05)

    def values(x):
        run = run_case(tpl, dict(zip(KEYS, x)), jnp.asarray(float(t_end)), ts, 100_000, TOL, WIDTH)
        # the three objectives (ise, itae, time-to) and the constraints' penalties
        return jnp.concatenate([run.integrals, constraint_values(run, constraints)[1]])

    return eqx.filter_jit(values), eqx.filter_jit(jax.jacrev(values))


def _check_against_central_differences(f, jac, rel):
    worst = 0.0
    for point in POINTS:
        x = jnp.asarray(point)
        J = np.asarray(jac(x))
        assert np.all(np.isfinite(J))
        for i in range(len(KEYS)):
            h = 1e-4 * float(x[i])
            dx = jnp.zeros(len(KEYS)).at[i].set(h)
            fd = (np.asarray(f(x + dx)) - np.asarray(f(x - dx))) / (2 * h)
            assert np.all(np.abs(fd[:3]) > 1e-6), f"at {point}, d/d{KEYS[i]}: a vanishing derivative checks nothing: {fd}"
            err = np.abs(J[:, i] - fd) / np.abs(fd)
            worst = max(worst, float(err[:3].max()))
            # the objectives to `rel`; the constraints too, or to 1e-9 absolute where their derivative
            # vanishes (the peak error is the start's offset whatever the gains)
            ok = np.concatenate([err[:3] < rel, (err[3:] < rel) | (np.abs(J[3:, i] - fd[3:]) < 1e-9)])
            assert np.all(ok), f"at {point}, d/d{KEYS[i]}: AD {J[:, i]}, central FD {fd}, relative {err}"
    return worst


@pytest.mark.slow
def test_continuous_gradient_agrees_with_central_differences():
    # tight tolerances: finite differences of an adaptive solve see its step sizes move with the
    # parameters (O(tolerance)); the gradient is that of the discretised solve at its steps
    f, jac = _functions(["simulation.rtol=1e-12", "simulation.atol=1e-12", "simulation.output_dt=0.05"], 6.0)
    worst = _check_against_central_differences(f, jac, 1e-5)
    print(f"continuous: the objectives' largest relative difference from central differences {worst:.1e}")


@pytest.mark.slow
def test_sampled_gradient_agrees_with_central_differences():
    # fixed RK4 steps: the discretised run is a smooth function of the gains, exactly differentiated
    f, jac = _functions(["control.period=0.01", "control.substeps=2", "simulation.output_dt=0.01"], 8.0)
    worst = _check_against_central_differences(f, jac, 1e-5)
    print(f"sampled: the objectives' largest relative difference from central differences {worst:.1e}")


def test_the_time_to_surrogate_is_the_crossing_time_of_an_exponential_decay():
    # log|e| linear in t through log(tol) at t* = 3: int sigmoid((log|e| - log tol)/w) dt = t*
    from pathfollow.tuning import integrands

    t = np.linspace(0.0, 6.0, 60001)
    e = 0.1 * np.exp(-np.log(0.1 / TOL) / 3.0 * t)
    chi = np.asarray(jax.vmap(lambda ti, ei: integrands(ti, jnp.asarray([0.0, ei, 0.0]), TOL, WIDTH)[2])(t, e))
    assert np.trapezoid(chi, t) == pytest.approx(3.0, abs=1e-4)
    assert chi[0] == pytest.approx(1.0, abs=1e-12) and chi[-1] == pytest.approx(0.0, abs=1e-5)


def test_bounded_coordinates():
    for p in (Parameter("controller.kp", 0.01, 1.0), Parameter("reference.q2d", -0.1, 0.2)):
        assert p.log == (p.lo > 0)
        for x in (p.lo + 0.01 * (p.hi - p.lo), 0.5 * (p.lo + p.hi), p.hi - 0.01 * (p.hi - p.lo)):
            assert float(p.value(p.unbounded(x))) == pytest.approx(x, rel=1e-12, abs=1e-15)
        assert p.lo <= float(p.value(-40.0)) < float(p.value(40.0)) <= p.hi
    # on a log scale the middle of [0.01, 1] is 0.1
    assert float(Parameter("controller.kp", 0.01, 1.0).value(0.0)) == pytest.approx(0.1, rel=1e-14)


def test_parsing_parameters_and_objectives():
    assert parse_parameter("controller.kp") == ("controller.kp", None, None)
    assert parse_parameter("controller.kd[1]=5:500") == ("controller.kd[1]", 5.0, 500.0)
    for bad in ("controller.kp=1:0.5", "controller.kp=0.1:", "controller.kp=:", "controller.kp=a:b", "controller.kp=1"):
        with pytest.raises(TuneError):
            parse_parameter(bad)
    assert parse_objective("time-to 1e-3").tol == 1e-3 and parse_objective("time-to=0.02").tol == 0.02
    assert parse_objective("itae").name == "itae"
    for bad in ("mse", "ise 1", "time-to -1", "time-to x"):
        with pytest.raises(TuneError):
            parse_objective(bad)


def test_tuned_values_land_on_their_keys():
    from pathfollow.scenario import build_loop, with_numbers

    scenario, _ = load_scenario("paper-linear")
    resolved, _ = build_loop(scenario, "paper-linear")
    tuned = with_numbers(resolved, {"controller.kp[1]": 0.3, "controller.kd": 20.0, "reference.rate": 0.2})
    assert tuned.controller.kp == [0.05, 0.3, 0.05] and tuned.controller.kd == [20.0] * 3
    assert tuned.reference.rate == 0.2
    # plant numbers the scenario leaves unset start from a unit scale and no payload
    resolved, _ = build_loop(load_scenario("ur5-circle")[0], "ur5-circle")
    tuned = with_numbers(resolved, {"plant.mass_scale[2]": 1.2, "plant.payload.mass": 0.5})
    assert tuned.plant.mass_scale == [1.0, 1.0, 1.2, 1.0, 1.0, 1.0]
    assert tuned.plant.payload.mass == 0.5 and tuned.plant.payload.com == [0.0, 0.0, 0.0]


def test_top_level_tune_is_the_tuner():
    import pathfollow
    import pathfollow.tuning

    assert pathfollow.tune is pathfollow.tuning.tune


@pytest.mark.parametrize(
    "args, words",
    [
        (["--param", "controller.nothing"], ["controller.nothing", "not a scenario key", "controller.kd[2]"]),
        (["--param", "controller.law"], ["controller.law", "not a number", "tunable keys"]),
        (["--param", "simulation.rtol=1e-12:1e-8"], ["simulation.rtol", "not a number that can be tuned"]),
        (["--param", "controller.kd[3]"], ["controller.kd[3]", "tunable keys"]),
        (["--param", "controller.kp=1:0.1"], ["controller.kp", "empty bounds"]),
        (["--param", "controller.kp=0.1:"], ["controller.kp", "LO:HI"]),
        (["--param", "controller.kp=0:1"], ["--param controller.kp", "invalid"]),
        (["--param", "controller.kp", "--objective", "fastest"], ["--objective fastest", "no such objective"]),
        (["--param", "controller.kp", "--max-torque", "1,2"], ["--max-torque", "one per joint"]),
        (["--param", "controller.kp", "--max-torque", "model"], ["--max-torque model", "no (finite) effort limits",
                                                                  "joint 1, joint 2, joint 3"]),
        (["--param", "controller.kp", "--set", "plant.engine=\"mujoco\"", "--set", "control.period=0.001"],
         ["mujoco", "not differentiable"]),
        ([], ["--param", "at least one"]),
        pytest.param(["--param", "controller.kp", "--objective", "time-to 1e-3", "--set", "simulation.t_end=5"],
                     ["time-to", "never comes near", "simulation.t_end"], marks=pytest.mark.slow),  # runs the start
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, words):
    out = tmp_path / "never"
    res = runner.invoke(app, ["tune", "paper-linear", "--out", str(out), *args])
    one_error_line(res, *words)
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.long  # the whole command end to end (~30 s of compiling): `make test-long`
def test_tune_writes_a_runnable_scenario_history_and_figures(tmp_path):
    out = tmp_path / "tune"
    res = runner.invoke(app, ["tune", "paper-linear", "--out", str(out), "--param", "controller.kp=0.05:2",
                              "--param", "controller.kd=10:200", "--objective", "time-to 0.02", "--iterations", "4",
                              "--max-torque", "6,420,12", "--set", "simulation.t_end=8", "--set",
                              "simulation.output_dt=0.05", "--set", "controller.kp=0.3"])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == ["before-after.png", "before-after.svg", "history.parquet",
                                                     "objective.png", "objective.svg", "tune.json", "tuned.toml"]
    history = pq.read_table(out / "history.parquet").to_pydict()
    n = len(history["iteration"])
    assert n >= 2 and history["iteration"] == list(range(n)) and history["evaluations"][-1] <= 4
    assert res.stderr.count("objective ") == n  # a progress line per iterate
    assert all(np.diff(history["merit"]) < 0)  # the line search accepts descent only
    for column in ("controller.kp", "controller.kd", "objective", "merit", "ise", "itae", "time-to", "g_torque_u1",
                   "grad_controller.kp", "grad_controller.kd", "grad_norm", "t_tol", "peak_u2", "evaluations", "wall_s"):
        assert column in history, column
    summary = json.loads((out / "tune.json").read_text())
    best = summary["best_iteration"]
    assert summary["after"]["objective"] < summary["before"]["objective"]  # the start is not the best
    assert summary["feasible"] and all(history[f"peak_u{i}"][best] <= lim for i, lim in zip((1, 2, 3), (6, 420, 12)))
    tuned, _ = load_scenario(str(out / "tuned.toml"))
    assert tuned.controller.kp == [pytest.approx(history["controller.kp"][best], rel=1e-15)] * 3
    assert tuned.controller.kd == [pytest.approx(history["controller.kd"][best], rel=1e-15)] * 3
    # the gradient points downhill: BFGS's first step is along -grad (in the bounded coordinates,
    # which increase with the values)
    assert np.sign(history["controller.kd"][1] - history["controller.kd"][0]) == -np.sign(history["grad_controller.kd"][0])


def test_python_api_takes_a_scenario_and_raises_one_line_errors():
    from pathfollow import tune

    scenario, _ = load_scenario("paper-linear", ["controller.kp=0.1"])
    with pytest.raises(TuneError, match=r"controller\.nothing: is not a scenario key; tunable keys: .*controller\.kd\[0\]"):
        tune(scenario, ["controller.nothing"])
    with pytest.raises(TuneError, match="empty bounds"):
        tune(scenario, ["controller.kp=0.2:0.1"])
    with pytest.raises(TuneError, match="no such objective"):
        tune(scenario, ["controller.kp"], "fastest")


def test_the_sampled_objective_runs_the_robots_step_as_simulate_sampled_does():
    # tune's sampled run and simulate_sampled both run simulation.controller_step at each sample:
    # the errors and torques at the samples agree to rounding (not only to the discretisation)
    from pathfollow.scenario import build

    # a long period (one RK4 step): an integration of the foot point other than the step's differs
    # by ~1e-11 m here (the tuner's own loop before issue 20 did)
    sets = ["simulation.t_end=1", "control.period=0.05", "control.substeps=1", "simulation.output_dt=0.05",
            "initial.offset=[0.02, 0.0]"]
    scenario, label = load_scenario("paper-linear", sets)
    result = build(scenario, label).simulate()
    tpl = make_template(scenario, label)
    ts = sample_times(1.0, 0.05, 0.05)
    run = jax.jit(lambda: run_case(tpl, {}, jnp.asarray(1.0), ts, 100_000, TOL, WIDTH))()
    n = min(len(result.t), ts.shape[0])
    assert n >= 20
    np.testing.assert_allclose(np.asarray(run.t)[:n], result.t[:n], rtol=0, atol=1e-15)
    assert np.max(np.abs(np.asarray(run.e)[:n] - result.signals.e[:n])) < 1e-14
    assert np.max(np.abs(np.asarray(run.torque)[:n] - result.signals.torque[:n])) < 1e-9 * np.max(
        np.abs(result.signals.torque[:n]))
    assert np.max(np.abs(result.signals.e[:n])) > 1e-3  # the start's offset: the errors compared are not zero
