"""Settings of the test session, before any test module imports JAX or equinox.

- EQX_ON_ERROR=nan, as the command line sets it: equinox's runtime checks become NaNs (which
  the solver reports as `solver_failed`) instead of host callbacks inside every compiled solve.
  Without callbacks the solves compile and run faster, and can be cached on disk.
- JAX's persistent compilation cache under .pytest_cache/jax: the two xdist workers share
  compiled solves of the same structure (a cold cache in CI; later local runs reuse it).
XLA's CPU settings are pathfollow's own (pathfollow/_xla.py, applied at `import pathfollow`), and
so are its 64-bit floats (pathfollow/_jax.py, imported here as the layers that compute do, so that
a test's own arrays are 64-bit whatever it imports first).
All are defaults: a variable already set in the environment wins."""

import os
from pathlib import Path

os.environ.setdefault("EQX_ON_ERROR", "nan")
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(Path(__file__).resolve().parent.parent / ".pytest_cache" / "jax"))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "1")


import pathfollow  # noqa: E402, F401, I001  (its XLA settings first, before any test starts JAX's backend)
import pathfollow._jax  # noqa: E402, F401  (JAX with 64-bit floats)

# -- where the suite's time goes: JAX's own monitoring events, summed over the xdist workers and said
#    at the end of the session (issue 21: `make test`'s time is mostly XLA compiling)
import collections  # noqa: E402
import time  # noqa: E402

import jax.monitoring  # noqa: E402
import pytest  # noqa: E402

_EVENTS = {"/jax/core/compile/jaxpr_trace_duration": "trace", "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower",
           "/jax/core/compile/backend_compile_duration": "backend", "/jax/compilation_cache/cache_retrieval_time_sec": "load"}
_spent: dict[str, float] = collections.defaultdict(float)
_started = time.perf_counter()
jax.monitoring.register_event_duration_secs_listener(
    lambda name, secs, **_: _spent.__setitem__(_EVENTS[name], _spent[_EVENTS[name]] + secs) if name in _EVENTS else None)


def pytest_sessionfinish(session):
    if hasattr(session.config, "workeroutput"):  # an xdist worker: its sums go to the controller
        session.config.workeroutput["jax_seconds"] = {**_spent, "wall": time.perf_counter() - _started}


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    for key, secs in getattr(node, "workeroutput", {}).get("jax_seconds", {}).items():
        _spent[key] += secs


def pytest_terminal_summary(terminalreporter):
    wall = _spent.get("wall") or time.perf_counter() - _started  # the workers' walls summed, or this process's
    compile_s = max(_spent["backend"] - _spent["load"], 0.0)  # the backend event includes loading from the cache
    _record(terminalreporter, wall, compile_s)
    terminalreporter.write_line(
        f"JAX in this session: XLA compile {compile_s:.0f} s, tracing {_spent['trace']:.0f} s, lowering "
        f"{_spent['lower']:.0f} s, loading compiled programs {_spent['load']:.0f} s - together "
        f"{(compile_s + _spent['trace'] + _spent['lower'] + _spent['load']) / wall:.0%} of the pytest processes' "
        f"{wall:.0f} s of wall time (commands a test runs as new processes not counted)")


#: pytest's cache key of a whole tier's last record (bench/arm.py reports it in bench/RESULTS-arms.md)
SUITE_KEY = "pathfollow/suite/{tier}"
#: the tiers recorded: `make test`'s and `make test-long`'s marker expressions (other runs are not a tier)
TIERS = {"not long": "test", "long": "test-long"}


def _record(terminalreporter, wall: float, compile_s: float) -> None:
    """A whole tier's run (no file, -k or test named: the Makefile's command), into pytest's cache:
    its date, wall time (from this file's import in the controlling process), outcome counts and JAX's
    seconds, for `make bench`."""
    config = terminalreporter.config
    tier = TIERS.get(config.getoption("markexpr", ""))
    cache = getattr(config, "cache", None)
    if tier is None or cache is None or config.getoption("keyword", "") or config.getoption("collectonly", False) \
            or config.args_source != pytest.Config.ArgsSource.TESTPATHS:
        return
    stats = {k: len(v) for k, v in terminalreporter.stats.items() if k in ("passed", "failed", "error", "skipped")}
    cache.set(SUITE_KEY.format(tier=tier), dict(
        date=time.strftime("%Y-%m-%d %H:%M %Z"), session_s=time.perf_counter() - _started,
        workers=config.getoption("numprocesses", None) or 0, processes_wall_s=wall, compile_s=compile_s,
        trace_s=_spent["trace"], lower_s=_spent["lower"], load_s=_spent["load"], **stats))
