"""simulation.ExportedSolveCache: a solve taken from its jax.export file runs the same numbers as
a traced one, in this process and in a new one; the file's name (a digest of the structure)
changes with anything that decides the computation and with nothing else (numbers are inputs);
a broken file is a miss, not a failure."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from pathfollow import _programs as P
from pathfollow.scenario import build, load_scenario
from pathfollow.simulation import ExportedSolveCache, simulate

pytestmark = pytest.mark.slow  # whole closed-loop runs (left out by `make test-fast`)

SHORT = ["simulation.t_end=20", "simulation.output_dt=0.5"]


def _run(built, cache=None):
    return simulate(built.loop, built.state0, exported=cache, **built.simulate_kwargs())


def _same(a, b):
    assert a.outcome == b.outcome and a.stats == b.stats
    np.testing.assert_array_equal(a.t, b.t)
    for x, y in ((a.states.plant.theta, b.states.plant.theta), (a.signals.e, b.signals.e),
                 (a.signals.torque, b.signals.torque), (a.signals.V, b.signals.V)):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-14)


def test_an_exported_solve_runs_as_the_traced_one_and_a_broken_file_is_a_miss(tmp_path):
    built = build(*load_scenario("paper-linear", SHORT))
    plain = _run(built)
    cache = ExportedSolveCache(tmp_path)
    first = _run(built, cache)  # a miss: exported, written, run from the export
    files = sorted(tmp_path.glob("solve-*.jaxexport"))
    assert len(files) == 1 and not list(tmp_path.glob(".solve-*"))  # written whole, nothing half-written
    second = _run(built, cache)  # a hit
    assert cache.counts == {"hit": 1, "exported": 1, "traced": 0}
    _same(plain, first)
    _same(plain, second)
    assert sorted(tmp_path.glob("solve-*.jaxexport")) == files
    files[0].write_bytes(b"not an export")  # a broken file is a miss: exported again, the run is right
    _same(plain, _run(built, cache))
    assert files[0].read_bytes() != b"not an export"


def test_a_hit_traces_nothing_and_rebuilds_the_outputs_from_the_file(tmp_path, monkeypatch):
    """A new process's cache (a fresh `ExportedSolveCache` on the folder) serves the solve without
    tracing anything of the loop - its vector field and its signals raise if called - and rebuilds
    the outputs (LoopState, Signals: equinox modules) from the structure stored in the file; a file
    whose stored structure is cut short is a miss."""
    import jax

    from pathfollow.simulation import ClosedLoop
    from pathfollow.simulation import _solve as S

    built = build(*load_scenario("paper-linear", SHORT))
    args = S.first_solve_arguments(built.loop, built.state0, **built.simulate_kwargs())
    first = ExportedSolveCache(tmp_path).solve(*args)

    def untraceable(*_, **__):
        raise AssertionError("traced on a hit")

    with monkeypatch.context() as m:
        m.setattr(ClosedLoop, "signals", untraceable)
        m.setattr(ClosedLoop, "__call__", untraceable)
        cache = ExportedSolveCache(tmp_path)
        hit = cache.solve(*args)
    assert cache.counts == {"hit": 1, "exported": 0, "traced": 0}
    assert jax.tree.structure(hit) == jax.tree.structure(first)
    for a, b in zip(jax.tree.leaves(first), jax.tree.leaves(hit), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    (path,) = tmp_path.glob("solve-*.jaxexport")
    path.write_bytes(path.read_bytes()[:60])  # the magic line, the length, part of the structure
    again = ExportedSolveCache(tmp_path)
    again.solve(*args)
    assert again.counts == {"hit": 0, "exported": 1, "traced": 0}


def test_a_sampled_run_from_its_exported_program_is_the_traced_one(tmp_path):
    """The sampled loop ([control] period) through the same cache: a miss exports, a hit reads
    the program; both give the traced run's numbers exactly."""
    from pathfollow.simulation import simulate_sampled

    built = build(*load_scenario("paper-linear", ["simulation.t_end=2", "simulation.output_dt=0.5",
                                                  "control.period=0.01"]))
    args = (built.loop, built.state0, 2.0, 0.5)
    plain = simulate_sampled(*args, period=0.01, substeps=built.scenario.control.substeps)
    cache = ExportedSolveCache(tmp_path)
    first, second = (simulate_sampled(*args, period=0.01, substeps=built.scenario.control.substeps, exported=cache)
                     for _ in range(2))
    assert cache.counts == {"hit": 1, "exported": 1, "traced": 0}
    assert len(list(tmp_path.glob("run_impl-*.jaxexport"))) == 1
    for r in (first, second):
        _same(plain, r)


def _solve_arguments(*overrides):
    """What `simulate` hands `_solve` for paper-linear (nothing solved)."""
    from pathfollow.simulation import _solve as S

    built = build(*load_scenario("paper-linear", [*SHORT, *overrides]))
    return S.first_solve_arguments(built.loop, built.state0, **built.simulate_kwargs())


def test_the_digest_tells_apart_what_decides_the_computation(monkeypatch):
    """The file of a solve is named by the digest: another key (namespace), another static
    value (a numerical choice), other shapes (another output grid's length) or another source of
    pathfollow is another file; the same arguments again, or other numbers, are the same file."""
    import equinox as eqx

    def digest(args, key="k"):
        return P.digest(key, *eqx.partition(args, eqx.is_array))

    args = _solve_arguments()
    base = digest(args)
    assert digest(_solve_arguments()) == base  # deterministic: numbers are inputs, not part of the name
    assert digest(args, key="k2") != base
    assert digest(_solve_arguments("simulation.max_steps=5000")) != base  # a static value
    assert digest(_solve_arguments("simulation.t_end=200")) != base  # 401 output rows: another padded grid
    assert digest(_solve_arguments("controller.kp=0.07")) == base  # a number: an input of the same solve
    assert digest(_solve_arguments("robot.m2=17", "initial.offset=[0.05, 0.02]", "path.radius=1.2")) == base
    monkeypatch.setattr(P, "_source_digest", "another source")
    assert digest(args) != base


def test_what_the_digest_cannot_name_is_not_cached():
    """Static leaves are described by value or by importable name; a lambda is neither."""
    assert P.describe(1e-10) == "float:1e-10" and P.describe(None) == "NoneType:None"
    assert P.describe(os.path.join) == "posixpath.join" or "join" in P.describe(os.path.join)
    with pytest.raises(P.Uncacheable):
        P.describe(lambda x: x)
    with pytest.raises(P.Uncacheable):
        P.describe(object())


@pytest.mark.long  # two new processes, each importing JAX and compiling: `make test-long`
def test_a_new_process_takes_the_solve_from_the_cache(tmp_path):
    """`pathfollow run` twice with one cache directory: the second process finds the exported
    solve (one file, not two) and writes the same trajectory."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PATHFOLLOW_")}
    env["PATHFOLLOW_CACHE_DIR"] = str(tmp_path / "cache")
    outs = []
    for i in range(2):
        out = tmp_path / f"out{i}"
        proc = subprocess.run([sys.executable, "-m", "pathfollow.cli", "run", "paper-linear", *sum((["--set", s] for s in SHORT), []),
                               "--out", str(out), "--no-view"], capture_output=True, text=True, timeout=300, env=env)
        assert proc.returncode == 0, proc.stderr
        outs.append(out)
    assert len(list((tmp_path / "cache" / "exported").glob("solve-*.jaxexport"))) == 1
    assert (outs[0] / "trajectory.csv").read_text() == (outs[1] / "trajectory.csv").read_text()
    a, b = (json.loads((o / "summary.json").read_text()) for o in outs)
    assert a["solver"] == b["solver"] and a["final"] == b["final"]


def test_a_cached_program_is_served_by_the_active_cache_only_outside_a_trace(tmp_path):
    """`_programs.cached_program`: with no active cache it is `eqx.filter_jit` (nothing written);
    with one, the first call exports and a new cache (a new process) hits; other numbers are the
    same program, another static value another; inside a trace it is traced as usual."""
    import jax
    import jax.numpy as jnp

    from pathfollow import _programs as P
    from pathfollow.simulation._start import _check_start, check_start

    built = build(*load_scenario("paper-linear"))
    kw = {"s0": jnp.asarray(0.0), "u0": jnp.asarray(0.0), "offset": jnp.asarray([0.01, 0.0]), "elbow": "up",
          "search_window": jnp.asarray(5.0)}
    plain = jax.tree.leaves(check_start(built.loop, **kw))
    try:
        P.use(None)
        _check_start(built.loop, **kw)
        assert not list(tmp_path.glob("*.jaxexport"))
        counts = []
        for _ in range(2):  # two caches of one directory: two processes
            P.use(P.ProgramCache(tmp_path))
            out = _check_start(built.loop, **kw)
            counts.append(P.active().counts)
            for a, b in zip(jax.tree.leaves(out), plain):
                np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-15)
        assert counts == [{"hit": 0, "exported": 1, "traced": 0}, {"hit": 1, "exported": 0, "traced": 0}]
        other = _check_start(built.loop, **{**kw, "offset": jnp.asarray([0.02, 0.01])})  # a number: the same program
        assert P.active().counts["hit"] == 2
        assert float(other.state.plant.theta[0]) != float(out.state.plant.theta[0])
        _check_start(built.loop, **{**kw, "elbow": "down"})  # a static choice: another program
        assert P.active().counts["exported"] == 1 and len(list(tmp_path.glob("check_start-*.jaxexport"))) == 2
        traced = jax.jit(lambda o: _check_start(built.loop, **{**kw, "offset": o}).state.u)(kw["offset"])
        assert P.active().counts == {"hit": 2, "exported": 1, "traced": 0} and np.isfinite(float(traced))
    finally:
        P.use(None)
