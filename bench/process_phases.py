"""`pathfollow run ...` in this process, as the console script runs it, with where its time goes:
the imports, the build (`scenario.build`: the arm, the frame, the start's IK and check), the
simulation (`Built.simulate`) and within it JAX's tracing, lowering to MLIR, XLA compiling and
loading compiled programs from the persistent cache (JAX's own monitoring events), and the files
(`io.write_run`: the CSV, summary.json, view.html). The modules the command imports lazily
(pathfollow.scenario, .simulation, .io: JAX, diffrax, equinox) are imported before it starts, so
"imports" holds them all; "other" is the rest of the command (the summary, the report).

    python bench/process_phases.py OUT.json run panda-helix --out DIR

Used by bench/arm.py in a new process; writes OUT.json. Nothing is changed in what the command
computes: the three functions are wrapped by timers, the events summed."""

from __future__ import annotations

import time

START = time.perf_counter()

import collections  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402

import pathfollow  # noqa: E402, F401  (XLA's CPU flags first, as the command)
from pathfollow.cli import _main  # noqa: E402

IMPORTED = time.perf_counter()
EVENTS = {"trace": "/jax/core/compile/jaxpr_trace_duration", "lower": "/jax/core/compile/jaxpr_to_mlir_module_duration",
          "backend": "/jax/core/compile/backend_compile_duration",
          "load": "/jax/compilation_cache/cache_retrieval_time_sec"}


def main(out: str, argv: list[str]) -> None:
    import jax.monitoring

    import pathfollow.io
    import pathfollow.scenario
    from pathfollow.scenario import _build

    summed: dict[str, float] = collections.defaultdict(float)
    phase = {"now": "command"}
    jax.monitoring.register_event_duration_secs_listener(
        lambda name, secs, **_: summed.__setitem__((phase["now"], name), summed[(phase["now"], name)] + secs))
    spent: dict[str, float] = collections.defaultdict(float)

    def timed(name, fn):
        def wrapper(*a, **k):
            before, phase["now"] = phase["now"], name
            start = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent[name] += time.perf_counter() - start
                phase["now"] = before
        return wrapper

    pathfollow.scenario.build = timed("build", pathfollow.scenario.build)
    _build.Built.simulate = timed("simulate", _build.Built.simulate)
    pathfollow.io.write_run = timed("files", pathfollow.io.write_run)
    imported = time.perf_counter()  # the modules the command imports lazily, imported here before it starts
    code = 0
    try:
        _main.app(argv, prog_name="pathfollow", standalone_mode=False)
    except SystemExit as err:
        code = err.code or 0
    total = time.perf_counter() - START
    jax_s = {p: {k: summed.get((p, e), 0.0) for k, e in EVENTS.items()} for p in ("command", "build", "simulate", "files")}
    spent["other"] = total - (imported - START) - sum(spent.values())  # the summary, the report, the rest
    for p in jax_s.values():
        p["compile"] = max(p.pop("backend") - p["load"], 0.0)  # XLA's compile proper (the backend event includes the load)
    with open(out, "w", encoding="utf-8") as f:
        json.dump(dict(code=code, imports_s=imported - START, command_imports_s=IMPORTED - START, total_s=total,
                       phases=dict(spent), jax=jax_s), f)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
    sys.stdout.flush()
    import os

    os._exit(0)
