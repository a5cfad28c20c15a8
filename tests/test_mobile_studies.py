"""Issue 22, Checks: sweeps and tuning work on a mobile scenario like on any other (the base's
numbers sweepable; the gradient through the constrained dynamics). Long tier: each compiles the
loop of an 8-coordinate tree (minutes on 2 busy cores)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from pathfollow.cli import app

runner = CliRunner()
pytestmark = [pytest.mark.slow, pytest.mark.long]


def test_a_sweep_of_the_wheel_radius(tmp_path):
    """`pathfollow sweep mobile-helix --grid robot.wheel_radius=0.1,0.12` (0.5 s): both cases run
    and differ (the wheels' torques for the same motion scale with r), and the second is its rerun
    command's single run (`scenario.case_items`: the radius, and the base scenario's K_d, which a
    scenario built anew would derive from the new inertia - the number placed in the compiled
    program = the scenario built with it)."""
    import pyarrow.parquet as pq

    from support import Columns, run_scenario

    res = runner.invoke(app, ["sweep", "mobile-helix", "--out", str(tmp_path / "sweep"), "--grid",
                              "robot.wheel_radius=0.1,0.12", "--set", "simulation.t_end=0.5"])
    assert res.exit_code == 0, res.output
    rows = pq.read_table(tmp_path / "sweep" / "metrics.parquet").to_pydict()
    assert rows["robot.wheel_radius"] == [0.1, 0.12] and rows["status"] == ["done", "done"]
    assert abs(rows["peak_u1"][1] / rows["peak_u1"][0] - 1.0) > 0.05  # measured: 0.2215 / 0.1866
    assert rows["final_e_s"][0] != rows["final_e_s"][1]
    from pathfollow.scenario import build_loop, case_items, load_scenario

    resolved, _ = build_loop(*load_scenario("mobile-helix", ["simulation.t_end=0.5"]))
    items = case_items(resolved, {"robot.wheel_radius": 0.12}, compact=True)
    assert items[0] == "robot.wheel_radius=0.12" and items[1].startswith("controller.kd=")
    _, result = run_scenario("mobile-helix", ["simulation.t_end=0.5", *items])
    single = Columns(result)
    for key in ("e_s", "e_2", "e_3"):
        assert rows[f"final_{key}"][1] == pytest.approx(single.final(key), rel=1e-4, abs=1e-9)
    assert rows["peak_u1"][1] == pytest.approx(single.peak("u1"), rel=1e-4)


def test_one_tune_iteration_on_a_mobile_scenario(tmp_path):
    """`pathfollow tune mobile-helix --param controller.kp=0.5:2 --iterations 1` (0.5 s) runs: the
    gradient through the reduced dynamics is finite, and its sign and size are those of
    d ln ISE / d K_p for errors decaying at K_p from e0 over T: -1/K_p + 2T e^(-2 K_p T) / (1 -
    e^(-2 K_p T)) = -0.42 at K_p = 1, T = 0.5 s (measured -0.34: e_s starts at 0, the velocity
    errors' transient)."""
    res = runner.invoke(app, ["tune", "mobile-helix", "--out", str(tmp_path / "tune"), "--param", "controller.kp=0.5:2",
                              "--iterations", "1", "--set", "simulation.t_end=0.5"])
    assert res.exit_code == 0, res.output
    import pyarrow.parquet as pq

    history = pq.read_table(tmp_path / "tune" / "history.parquet").to_pydict()
    grad = history["grad_controller.kp"][0]
    assert np.isfinite(grad) and -0.6 < grad < -0.2
    assert history["outcome"][0] == "completed" and history["objective"][0] > 0
    tuned = json.loads((tmp_path / "tune" / "tune.json").read_text())
    assert tuned["parameters"][0]["key"] == "controller.kp" and 0.5 <= tuned["parameters"][0]["tuned"] <= 2.0
