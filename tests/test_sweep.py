"""Sweeps: grids, batched metrics equal to single runs, invalid starts, the CLI and Parquet,
and a real dask.distributed cluster giving results identical to a local run."""

import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.scenario import build, load_scenario
from pathfollow.simulation import simulate
from pathfollow.sweep import GridError, cases_from_specs, parse_grid, run_sweep

from support import Columns

pytestmark = pytest.mark.slow  # whole closed-loop runs (left out by `make test-fast`)

runner = CliRunner()
SHORT = ["simulation.t_end=30", "simulation.output_dt=0.5"]


def test_grid_lists_ranges_products_and_samples():
    a, b = parse_grid("controller.kp=0.02,0.05,0.1"), parse_grid("robot.m3=10:40:4")
    np.testing.assert_allclose(b.points(), [10, 20, 30, 40])
    cases = cases_from_specs([a, b])
    assert len(cases["controller.kp"]) == 12
    assert set(zip(cases["controller.kp"], cases["robot.m3"])) == {(k, m) for k in (0.02, 0.05, 0.1) for m in (10, 20, 30, 40)}
    s1 = cases_from_specs([a, b], samples=500, seed=3)
    s2 = cases_from_specs([a, b], samples=500, seed=3)
    np.testing.assert_array_equal(s1["robot.m3"], s2["robot.m3"])
    assert set(np.unique(s1["controller.kp"])) <= {0.02, 0.05, 0.1}
    assert 10 <= s1["robot.m3"].min() and s1["robot.m3"].max() <= 40 and s1["robot.m3"].std() > 5


@pytest.mark.parametrize("item, words", [
    ("controller.kp", "KEY=VALUES"),
    ("controller.kpp=1", "cannot be swept"),
    ("controller.kp=a,b", "not a number"),
    ("controller.kp=0.1:0.01:5", "lo < hi"),
    ("controller.kp=0.1:0.2:x", "not an integer"),
    ("controller.kp=0.1:0.2", "lo:hi:n"),
    ("controller.kp=nan", "finite"),
])
def test_bad_grids(item, words):
    with pytest.raises(GridError, match=words):
        parse_grid(item)


@pytest.fixture(scope="module")
def small():
    grid = {"controller.kp": np.array([0.05, 0.2]), "initial.offset[0]": np.array([0.05, 0.12]),
            "robot.m3": np.array([15.0, 25.0])}
    return grid, run_sweep("paper-quadratic", grid, SHORT, chunk_size=4)


def test_batched_metrics_equal_single_runs(small):
    grid, table = small
    assert len(table["case"]) == 8 and np.all(table["status"] == "done")
    for i in (0, 5, 7):
        kp, q2, m3 = (table[k][i] for k in grid)
        s, label = load_scenario("paper-quadratic", SHORT + [f"controller.kp={kp}", f"initial.offset=[{q2}, 0.1]",
                                                             f"robot.m3={m3}"])
        b = build(s, label)
        r = Columns(simulate(b.loop, b.state0, **b.simulate_kwargs()))
        for k in ("e_s", "e_2", "e_3"):
            assert abs(table[f"final_{k}"][i] - r.final(k)) < 1e-9, (i, k)
            assert table[f"peak_{k}"][i] == pytest.approx(r.peak(k), rel=1e-8, abs=1e-12)
        for u in ("u1", "u2", "u3"):
            assert table[f"peak_{u}"][i] == pytest.approx(r.peak(u), rel=1e-8)
        assert abs(int(table["num_steps"][i]) - r.stats["num_steps"]) <= 10


def test_an_impossible_start_is_an_invalid_row_not_a_failure(small):
    # the keys and chunk size of `small`: the same compiled chunk
    grid = {"controller.kp": np.array([0.05]), "initial.offset[0]": np.array([0.05, 3.0]), "robot.m3": np.array([15.0])}
    table = run_sweep("paper-quadratic", grid, SHORT, chunk_size=4)
    assert list(table["status"]) == ["done", "invalid"]
    np.testing.assert_array_equal(table["final_e_2"][0], small[1]["final_e_2"][0])  # the same case as small's first
    assert np.isnan(table["final_e_2"][1]) and "not valid" in table["reason"][1]


def test_cli_sweep_writes_parquet_and_trajectories(tmp_path):
    out = tmp_path / "sw"
    res = runner.invoke(app, ["sweep", "paper-linear", "--grid", "controller.kp=0.05:0.2:3", "--grid",
                              "controller.kd=30,50", "--out", str(out), "--chunk-size", "4", "--save-trajectories",
                              *sum((["--set", s] for s in SHORT), [])])
    assert res.exit_code == 0, res.output
    metrics = pq.read_table(out / "metrics.parquet").to_pydict()
    assert len(metrics["case"]) == 6 and metrics["controller.kd"][:2] == [30.0, 50.0]
    assert all(s == "done" for s in metrics["status"])
    traj = pq.read_table(out / "trajectories.parquet").to_pydict()
    assert len(traj["t"]) == 6 * 61 and set(traj["case"]) == set(range(6))
    last = [i for i, c in enumerate(traj["case"]) if c == 4][-1]
    assert traj["e_2"][last] == pytest.approx(metrics["final_e_2"][4], abs=1e-12)
    info = json.loads((out / "sweep.json").read_text())
    assert info["n_cases"] == 6 and info["counts"]["done"] == 6
    report = (out / "report.html").read_text(encoding="utf-8")
    assert '"kind":"heatmap"' in report and "pathfollow run paper-linear --set simulation.t_end=" in report


def test_cli_sweep_bad_grid_is_bad_input(tmp_path):
    out = tmp_path / "never"
    res = runner.invoke(app, ["sweep", "paper-linear", "--grid", "controller.kd=-1,5", "--out", str(out)])
    assert res.exit_code == 2 and res.stderr.startswith("error: --grid controller.kd") and not out.exists()
    res = runner.invoke(app, ["sweep", "paper-quadratic", "--grid", "reference.rate=1,2", "--out", str(out)])
    assert res.exit_code == 2 and "linear" in res.stderr


@pytest.mark.long  # starts a local dask.distributed cluster
def test_a_dask_cluster_gives_identical_results(small):
    from dask.distributed import LocalCluster

    grid, local = small
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run_sweep("paper-quadratic", grid, SHORT, chunk_size=4, scheduler=cluster.scheduler_address)
    for k, v in local.items():
        if v.dtype == object:
            assert list(v) == list(remote[k]), k
        else:
            np.testing.assert_array_equal(v, remote[k], err_msg=k)
