"""The program cache (issue 20, item 3): a solve's exported program is found by its structure's
digest, so that a second process of every bundled scenario - and a `--set` of a number -
neither traces nor compiles it. The digest of a structure must be the same in every process: a
parsed formula is its program, never an address."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from pathfollow.scenario import build, bundled_names, load_scenario

_DIGESTS = """
import json, sys
import equinox as eqx
from pathfollow.scenario import build, load_scenario
from pathfollow import _programs as E
from pathfollow.simulation._solve import first_solve_arguments
out = {}
for name in sys.argv[1:]:
    built = build(*load_scenario(name))
    args = first_solve_arguments(built.loop, built.state0, **built.simulate_kwargs())
    out[name] = E.digest("", *eqx.partition(args, eqx.is_array))
print(json.dumps(out))
"""


def _env(cache=None):
    env = {k: v for k, v in os.environ.items() if not k.startswith("PATHFOLLOW_")}
    if cache is not None:
        env["PATHFOLLOW_CACHE_DIR"] = str(cache)
    return env


def _digests(names):
    proc = subprocess.run([sys.executable, "-c", _DIGESTS, *names], capture_output=True, text=True, timeout=600,
                          env=_env())
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_formula_path_has_one_digest_in_every_process():
    """inflection and erratum: paths given by formulas (they were uncacheable: a closure known by
    its address); a new process names their solves as this one does, and two structures are two
    names."""
    import equinox as eqx

    from pathfollow import _programs as E
    from pathfollow.simulation._solve import first_solve_arguments

    names = ["inflection", "erratum"]
    here = {}
    for name in names:
        built = build(*load_scenario(name))
        args = first_solve_arguments(built.loop, built.state0, **built.simulate_kwargs())
        here[name] = E.digest("", *eqx.partition(args, eqx.is_array))
    assert _digests(names) == here and len(set(here.values())) == 2


@pytest.mark.long  # every bundled scenario run twice in new processes (~5 minutes): `make test-long`
@pytest.mark.parametrize("name", bundled_names())
def test_the_second_process_of_every_bundled_scenario_neither_traces_nor_compiles(tmp_path, name):
    """`pathfollow run NAME` twice with one cache: the second takes every solve from the cache
    (summary.json's program_cache: hits only) and writes the same trajectory.csv."""
    outs = []
    for i in range(2):
        out = tmp_path / f"out{i}"
        proc = subprocess.run([sys.executable, "-m", "pathfollow.cli", "run", name, "--out", str(out), "--no-view"],
                              capture_output=True, text=True, timeout=600, env=_env(tmp_path / "cache"))
        assert proc.returncode in (0, 3), proc.stderr
        outs.append(json.loads((out / "summary.json").read_text())["program_cache"])
    assert outs[0]["traced"] == 0 and outs[0]["exported"] >= 1, outs[0]
    # a program met twice in one process (the frame's arc length at both ends of its range) is
    # exported once and then a hit: the second process hits every call the first made
    assert outs[1] == {"hit": outs[0]["exported"] + outs[0]["hit"], "exported": 0, "traced": 0}
    assert (tmp_path / "out0" / "trajectory.csv").read_text() == (tmp_path / "out1" / "trajectory.csv").read_text()


@pytest.mark.long  # three new processes: `make test-long`
def test_a_set_of_a_number_hits_the_program_of_the_scenario(tmp_path):
    """inflection (a formula path), then with another K_p, K_d and formula-free numbers: the
    second and third processes hit the first's program and compute their own numbers."""
    runs = [[], ["controller.kp=0.07", "controller.kd=40"], ["initial.offset=[0.05, 0.02]"]]
    summaries = []
    for i, sets in enumerate(runs):
        out = tmp_path / f"out{i}"
        proc = subprocess.run([sys.executable, "-m", "pathfollow.cli", "run", "inflection", "--out", str(out),
                               "--no-view", *sum((["--set", s] for s in sets), [])],
                              capture_output=True, text=True, timeout=600, env=_env(tmp_path / "cache"))
        assert proc.returncode in (0, 3), proc.stderr
        summaries.append(json.loads((out / "summary.json").read_text()))
    first = summaries[0]["program_cache"]  # the solve and the build's programs (the start check, ...)
    assert first["exported"] >= 2 and first["traced"] == 0
    calls = first["exported"] + first["hit"]  # a program met twice in one process: exported, then a hit
    assert [s["program_cache"] for s in summaries[1:]] == [{"hit": calls, "exported": 0, "traced": 0}] * 2
    assert len({json.dumps(s["final"]) for s in summaries}) == 3  # other numbers, other results


def test_the_built_loop_of_a_formula_scenario_is_equal_when_built_again():
    """Two builds of one formula scenario are equal structures in one process too (equinox's jit
    cache then reuses the traced solve instead of tracing it again)."""
    import equinox as eqx
    import jax

    a, b = (build(*load_scenario("inflection")) for _ in range(2))
    sa, sb = (jax.tree.structure(eqx.partition(x.loop, eqx.is_array)[1]) for x in (a, b))
    assert sa == sb


@pytest.mark.long  # three tunes of the paper's arm in new processes (~3 minutes): `make test-long`
def test_a_second_tune_neither_traces_nor_compiles_and_tunes_alike(tmp_path):
    """`pathfollow tune` twice with one cache: the first exports its run, its optimizer step and
    its convergence test, the second takes all three from the cache (tune.json's program_cache:
    hits only), and another number of the scenario (K_d) is the same program; both tune as a tune
    without a cache. (The parameters' bounds are part of the structure: other bounds, other programs.)"""
    args = ["tune", "paper-linear", "--param", "controller.kp=0.01:0.5", "--iterations", "2", "--set",
            "simulation.t_end=2", "--no-figures"]
    outs = []
    for i, (cache, sets) in enumerate([(True, []), (True, []), (True, ["--set", "controller.kd=40"]), (False, [])]):
        out = tmp_path / f"out{i}"
        call = args + sets
        env = _env(tmp_path / "cache") if cache else {**_env(), "PATHFOLLOW_NO_CACHE": "1"}
        proc = subprocess.run([sys.executable, "-m", "pathfollow.cli", *call, "--out", str(out)], capture_output=True,
                              text=True, timeout=900, env=env)
        assert proc.returncode == 0, proc.stderr
        outs.append(json.loads((out / "tune.json").read_text()))
    first, second, other, plain = outs
    assert first["program_cache"]["traced"] == 0 and first["program_cache"]["exported"] >= 3, first["program_cache"]
    assert second["program_cache"] == {"hit": sum(first["program_cache"].values()), "exported": 0, "traced": 0}
    assert other["program_cache"]["exported"] == 0 and other["program_cache"]["traced"] == 0
    assert "program_cache" not in plain
    assert first["parameters"] == second["parameters"] == plain["parameters"]
    assert other["parameters"][0]["tuned"] != first["parameters"][0]["tuned"]  # its own numbers
