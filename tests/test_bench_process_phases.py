"""bench/process_phases.py (bench/arm.py's breakdown of a new process, issue 21): it runs the
command itself - the same files as `pathfollow run` - and its timed parts do not overlap;
a second process with the cache the first filled traces and compiles nothing of the solve."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # two new processes, one compiling a short paper-linear run

BENCH = Path(__file__).resolve().parent.parent / "bench"
SHORT = ["--set", "simulation.t_end=2", "--set", "simulation.output_dt=0.5"]


def _phases(tmp_path, k):
    env = {key: v for key, v in os.environ.items() if not key.startswith(("JAX_", "PATHFOLLOW_"))}
    env["PATHFOLLOW_CACHE_DIR"] = str(tmp_path / "cache")
    record, out = tmp_path / f"phases{k}.json", tmp_path / f"out{k}"
    done = subprocess.run([sys.executable, str(BENCH / "process_phases.py"), str(record), "run", "paper-linear",
                           *SHORT, "--out", str(out), "--no-view"], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return json.loads(record.read_text()), out


def test_the_parts_add_up_and_a_warm_process_compiles_nothing(tmp_path):
    (empty, out0), (warm, out1) = (_phases(tmp_path, k) for k in range(2))
    for r, out in ((empty, out0), (warm, out1)):
        assert r["code"] == 0 and (out / "trajectory.csv").exists() and (out / "summary.json").exists()
        assert min(r["phases"].values()) >= 0  # "other" too: the timed parts do not overlap (nothing counted twice)
        assert set(r["phases"]) >= {"build", "simulate", "files", "other"}
    assert empty["jax"]["simulate"]["trace"] > 0.1 and empty["jax"]["simulate"]["compile"] > 0.1  # the solve: traced, compiled
    assert warm["jax"]["simulate"]["trace"] < 0.05 * empty["jax"]["simulate"]["trace"]
    assert warm["jax"]["simulate"]["compile"] < 0.05 * empty["jax"]["simulate"]["compile"]
    assert warm["jax"]["simulate"]["load"] > 0  # the compiled solve read from the persistent cache
    assert json.loads((out1 / "summary.json").read_text())["program_cache"]["traced"] == 0
    assert (out0 / "trajectory.csv").read_text() == (out1 / "trajectory.csv").read_text()
