"""Running a sweep: the base scenario built once as a template, cases applied to it as numbers
inside one compiled, vmapped solve per chunk (chunks padded to one shape: one compilation), here
or on a dask.distributed cluster, with a row of metrics per case."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import tomllib
from collections.abc import Callable

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from .._errors import EnvironmentFault
from .._limits import MAX_CHUNK_ROWS, MAX_CHUNK_SIZE, SCHEDULER_TIMEOUT_S
from ..plants import PLANTS
from ..robots import AbstractArm
from ..scenario import Scenario, ScenarioError, build, build_loop, load_scenario, make_arm, path_u0, to_toml
from ..simulation import (
    ClosedLoop,
    ExportedSolveCache,
    LoopState,
    check_start,
    code_of,
    default_root_finder,
    default_solver,
    default_stepsize_controller,
    describe,
    kind_of,
    output_times,
    prepared,
    run_metrics,
    run_metrics_sampled,
    sample_rows,
    step_points,
)
from ._grid import GridError, GridSpec, cases_from_specs
from ._keys import finish_case, override_for, sweepable_keys
from ._store import Parts, ResumeError

#: the signals kept per case with --save-trajectories (fields of `simulation.Signals`)
TRAJECTORY_SIGNALS = ("e", "p", "torque")


class Template(eqx.Module):
    """The base scenario, built once; a case is this plus numbers (see `sweepable_keys`). The
    frame is prepared for the u-range any case can reach (s_d of the base over the horizon, +-10 m).
    `arm` is the robot's own arm, from which a case with other plant numbers (mass scale,
    payload) builds its plant's arm; `period` is the control period of a sampled loop (None:
    continuous)."""

    loop: ClosedLoop
    state0: LoopState
    rtol: Array
    atol: Array
    s0: Array
    offset: Array
    theta: Array
    dtheta: Array
    seed: Array | None
    arm: AbstractArm
    mass_scale: Array | None
    payload_mass: Array | None
    payload_com: Array | None
    period: Array | None
    u0: float = eqx.field(static=True)
    elbow: str = eqx.field(static=True)
    offset_start: bool = eqx.field(static=True)
    step_points: tuple[float, ...] = eqx.field(static=True, default=())  # the base reference's (a profile's)
    substeps: int = eqx.field(static=True, default=1)


def make_template(scenario: Scenario, label: str) -> Template:
    b = build(scenario, label)
    ini, sim, plant = b.scenario.initial, b.scenario.simulation, b.scenario.plant
    ts = jnp.asarray(output_times(sim.t_end, max(sim.output_dt, sim.t_end / 1000)))
    f = lambda x: jnp.asarray(float(x))  # noqa: E731
    loop = prepared(b.loop, b.state0, ts, margin=10.0)
    return Template(
        loop=loop, state0=b.state0, rtol=f(sim.rtol), atol=f(sim.atol),
        s0=f(ini.s0), offset=jnp.asarray(ini.offset if ini.offset is not None else [0.0, 0.0], dtype=float),
        theta=jnp.asarray(b.loop.plant.measure(b.state0.plant)[0]), dtheta=jnp.asarray(ini.dtheta, dtype=float),
        seed=None if ini.seed is None else jnp.asarray(ini.seed, dtype=float),
        arm=make_arm(b.scenario.robot, label=label),
        mass_scale=None if plant.mass_scale is None else jnp.broadcast_to(
            jnp.asarray(plant.mass_scale, dtype=float), (b.loop.n,)),
        payload_mass=None if plant.payload is None else f(plant.payload.mass),
        payload_com=None if plant.payload is None else jnp.asarray(plant.payload.com, dtype=float),
        period=None if b.scenario.control.period is None else f(b.scenario.control.period),
        u0=float(path_u0(b.scenario)), elbow=ini.elbow, offset_start=ini.theta is None,
        step_points=tuple(step_points(loop)), substeps=b.scenario.control.substeps,
    )


def apply_case(tpl: Template, numbers: dict):
    """Apply one case's numbers to the template (traceable)."""
    case = {"loop": tpl.loop, "rtol": tpl.rtol, "atol": tpl.atol, "s0": tpl.s0, "offset": tpl.offset,
            "dtheta": tpl.dtheta, "arm": tpl.arm, "mass_scale": tpl.mass_scale, "payload_mass": tpl.payload_mass,
            "payload_com": tpl.payload_com}
    keys = sweepable_keys(tpl.loop.n)
    for key, value in numbers.items():
        keys[key].apply(case, value)
    finish_case(case)
    return case


def case_start(tpl: Template, case):
    """The state of a case and whether it is a valid start (`simulation.check_start`, the same
    check as a single run's); invalid cases run from the template's start."""
    start = dict(offset=case["offset"]) if tpl.offset_start else dict(theta=tpl.theta)
    check = check_start(case["loop"], s0=case["s0"], u0=tpl.u0, dtheta=case["dtheta"], elbow=tpl.elbow, seed=tpl.seed,
                        **start)
    ok = check.ok
    return jax.tree.map(lambda a, b: jnp.where(ok, a, b), check.state, tpl.state0), ok


def _run_chunk(tpl: Template, numbers: dict, t_end, ts, max_steps: int, tol: float, keep: tuple[str, ...], rows=None):
    """Metrics (and kept signals) of a chunk of cases: numbers[key] has one entry per case; a
    sampled template runs `simulate_sampled`'s scan with output rows at the sample indices `rows`."""
    solver, root_finder = default_solver(), default_root_finder()

    def one(nums):
        case = apply_case(tpl, nums)
        state0, ok = case_start(tpl, case)
        if tpl.period is not None:
            m, kept = run_metrics_sampled(case["loop"], state0, tpl.period, rows, tpl.substeps, tol, keep)
            m["outcome"] = jnp.where(ok, m["outcome"], code_of("invalid_start"))
            return m, kept
        controller = default_stepsize_controller(rtol=case["rtol"], atol=case["atol"])
        if tpl.step_points:
            controller = diffrax.ClipStepSizeController(controller, jump_ts=jnp.asarray(tpl.step_points))
        m, kept = run_metrics(case["loop"], state0, t_end, ts, solver, controller, root_finder, max_steps, tol, keep)
        m["outcome"] = jnp.where(ok, m["outcome"], code_of("invalid_start"))
        return m, kept

    return jax.vmap(one)(numbers)


run_chunk = functools.partial(eqx.filter_jit, donate="none")(_run_chunk)


@dataclasses.dataclass
class Sweep:
    """A validated sweep: base scenario, cases, and how to run them."""

    scenario: Scenario
    label: str
    cases: dict[str, np.ndarray]
    chunk_size: int = 256
    tol: float = 1e-3

    @property
    def n_cases(self) -> int:
        return len(next(iter(self.cases.values()))) if self.cases else 1


def prepare(source: str, specs: list[GridSpec], overrides=(), samples=None, seed=0, chunk_size=256,
            tol=1e-3) -> Sweep:
    """Validate the base scenario, the grid keys against it, and the grid values against the
    schema (ScenarioError / GridError with one line)."""
    if not 1 <= chunk_size <= MAX_CHUNK_SIZE:
        raise GridError(f"--chunk-size {chunk_size}: must be between 1 and {MAX_CHUNK_SIZE} (MAX_CHUNK_SIZE)")
    if not (math.isfinite(tol) and tol > 0):
        raise GridError(f"--tol {tol!r}: must be a finite number > 0 m")
    scenario, label = load_scenario(source, list(overrides))
    rows = int(scenario.simulation.t_end / scenario.simulation.output_dt) + 1
    if chunk_size * rows > MAX_CHUNK_ROWS:
        raise GridError(f"--chunk-size {chunk_size}: {chunk_size} cases x {rows} output rows = {chunk_size * rows} "
                        f"stored samples a chunk, more than the limit of {MAX_CHUNK_ROWS} (MAX_CHUNK_ROWS); choose a "
                        "smaller --chunk-size or a larger simulation.output_dt")
    if scenario.controller.formulation != "consistent":
        raise GridError("a sweep runs formulation 'consistent'; set controller.formulation=consistent")
    if not PLANTS[scenario.plant.engine].option("batched", True):
        raise GridError(f"a sweep runs batched on the JAX plant; plant.engine = {scenario.plant.engine!r} runs one case "
                        "at a time (`pathfollow run`, or many of them through Dask): set plant.engine=jax")
    resolved, loop = build_loop(scenario, label)
    keys = sweepable_keys(loop.n)
    kind = {"linear": "linear", "quadratic": "quadratic"}.get(scenario.reference.s_d, "expression")
    for spec in specs:
        if spec.key not in keys:
            raise GridError(f"--grid {spec.key}: the arm has {loop.n} joints (indices 0 to {loop.n - 1})")
        needs = keys[spec.key].needs
        if needs in ("linear", "quadratic") and needs != kind:
            raise GridError(f"--grid {spec.key}: needs reference.s_d = \"{needs}\" (the scenario has {scenario.reference.s_d!r})")
        if needs == "helix" and scenario.path.type != "helix":
            raise GridError(f"--grid {spec.key}: needs path.type = \"helix\"")
        if needs == "frenet" and scenario.path.frame != "frenet":
            raise GridError(f"--grid {spec.key}: needs path.frame = \"frenet\" (the scenario has {scenario.path.frame!r})")
        if needs == "payload" and not hasattr(loop.controller.model, "with_payload"):
            raise GridError(f"--grid {spec.key}: needs an arm that carries a payload (from a file, a DH table or a "
                            "bundled arm); the RTR's model error is plant.mass_scale[i]")
        if needs == "noise" and not hasattr(loop.plant, "key"):
            raise GridError(f"--grid {spec.key}: needs measurement noise (plant.noise_theta or plant.noise_dtheta)")
        if needs == "adaptive" and scenario.controller.law != "adaptive":
            raise GridError(f"--grid {spec.key}: needs controller.law = \"adaptive\"")
        if needs == "base" and getattr(scenario.robot, "base", None) is None:
            raise GridError(f"--grid {spec.key}: needs robot.base = \"differential-drive\"")
        if needs == "rtr" and scenario.robot.model != "rtr":
            raise GridError(f"--grid {spec.key}: needs robot.model = \"rtr\" (the scenario has {scenario.robot.model!r})")
        if spec.key.startswith("initial.offset") and scenario.initial.theta is not None:
            raise GridError(f"--grid {spec.key}: needs an offset start (initial.offset), not initial.theta")
        for value in spec.to_check():
            try:
                load_scenario(source, list(overrides) + [override_for(spec.key, value, resolved)])
            except ScenarioError as err:
                raise GridError(f"--grid {spec.key}: value {value:g} is invalid: {err.key}: {err.message}") from None
    return Sweep(scenario, label, cases_from_specs(specs, samples, seed) if specs else {}, chunk_size, tol)


@functools.lru_cache(maxsize=4)
def _template_from_toml(text: str) -> tuple[Template, Scenario]:
    """Built once per process (a dask worker builds and compiles once for all its chunks)."""
    scenario = Scenario.model_validate(tomllib.loads(text))
    return make_template(scenario, "sweep"), scenario


def _solve_chunk(scenario_toml: str, numbers: dict[str, np.ndarray], n: int, chunk_size: int, tol: float,
                 keep: tuple[str, ...], exported: str | None = None):
    """One chunk, padded to chunk_size with its last case: numpy in, numpy out (also on a worker).
    `exported`: a directory of exported programs (`simulation.ExportedSolveCache`) to take the
    compiled chunk from, so that a new process does not trace it again."""
    tpl, scenario = _template_from_toml(scenario_toml)
    sim = scenario.simulation
    padded = {k: jnp.asarray(np.concatenate([v, np.repeat(v[-1:], chunk_size - n)])) for k, v in numbers.items()}
    period = scenario.control.period
    if period is None:
        rows, ts = None, jnp.asarray(output_times(sim.t_end, sim.output_dt))
    else:
        rows = jnp.asarray(sample_rows(sim.t_end, sim.output_dt, period))
        ts = rows * period
    args = (tpl, padded, jnp.asarray(float(sim.t_end)), ts, sim.max_steps, tol, keep, rows)
    m, kept = run_chunk(*args) if exported is None else _exported_programs(exported).call(_run_chunk, run_chunk, *args)
    m = {k: np.asarray(v)[:n] for k, v in m.items()}
    kept = {k: np.asarray(v)[:n] for k, v in kept.items()}
    return m, kept, np.asarray(ts)


@functools.lru_cache(maxsize=4)
def _exported_programs(directory: str) -> ExportedSolveCache:
    """One cache per directory and process (its counts are the process's)."""
    return ExportedSolveCache(directory)


def chunk_bounds(n_cases: int, chunk_size: int) -> list[tuple[int, int]]:
    """The cases first..last+1 of each chunk, in order."""
    return [(i, min(i + chunk_size, n_cases)) for i in range(0, n_cases, chunk_size)]


def solve_chunks(sweep: Sweep, indices, keep: tuple[str, ...] = (), scheduler=None, exported: str | None = None):
    """Yields (index, metrics, kept signals, ts) of the chunks `indices` (of `chunk_bounds`) as
    they finish: in order here, in order of completion on a Dask cluster (`scheduler`: its address,
    or a Client of it; closed, the chunks still queued are dropped and a client made here closes).
    SchedulerError where the cluster cannot be reached or is lost. `exported`: see `_solve_chunk`."""
    text, keys = to_toml(sweep.scenario), list(sweep.cases)
    bounds = chunk_bounds(sweep.n_cases, sweep.chunk_size)
    args = lambda i: (text, {k: sweep.cases[k][slice(*bounds[i])] for k in keys},  # noqa: E731
                      bounds[i][1] - bounds[i][0], sweep.chunk_size, sweep.tol, keep, exported)
    if not indices:
        return
    if scheduler is None:
        for i in indices:
            yield (i, *_solve_chunk(*args(i)))
        return
    from dask.distributed import as_completed

    client = connect(scheduler)
    own = client is not scheduler  # an address: this function's client, closed here
    try:
        futures = {client.submit(_solve_chunk, *args(i), pure=False): i for i in indices}
        for fut in as_completed(futures):
            try:
                result = fut.result()
            except _lost_scheduler() as err:
                raise SchedulerError(f"--scheduler {scheduler}: lost while the sweep ran ({type(err).__name__}: "
                                     f"{err})") from None
            yield (futures[fut], *result)
    finally:
        if own:
            client.close()


class SchedulerError(EnvironmentFault, RuntimeError):
    """The dask.distributed scheduler of --scheduler cannot be reached, or was lost while a sweep
    ran: a fault of the environment, not of the input (the command line's EXIT_ENVIRONMENT)."""


def _lost_scheduler() -> tuple[type, ...]:
    """The exceptions by which dask says that the cluster, not the chunk's computation, failed."""
    import asyncio
    import concurrent.futures

    from distributed import KilledWorker

    return OSError, TimeoutError, asyncio.TimeoutError, concurrent.futures.CancelledError, KilledWorker


def check_scheduler(address: str) -> None:
    """A GridError unless `address` reads as a scheduler's address (tcp://HOST:PORT; tls, ws and
    wss as well), checked before anything runs."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    try:
        scheme, location = parse_address(address)
        _, port = parse_host_port(location)
        ok = scheme in ("tcp", "tls", "ws", "wss") and 0 < int(port) < 65536
    except (ValueError, TypeError):
        ok = False
    if not ok:
        raise GridError(f"--scheduler {address}: not a scheduler's address; expected tcp://HOST:PORT, e.g. "
                        "tcp://10.0.0.5:8786 (tls://, ws://, wss:// too)")


def connect(scheduler):
    """A dask.distributed Client of the scheduler at `scheduler` (an address, checked by
    `check_scheduler`, or a Client already); SchedulerError where none answers within
    SCHEDULER_TIMEOUT_S seconds."""
    from dask.distributed import Client

    if not isinstance(scheduler, str):
        return scheduler
    check_scheduler(scheduler)
    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
    except _lost_scheduler() as err:
        raise SchedulerError(f"--scheduler {scheduler}: no scheduler answers ({type(err).__name__}: {err}); start one "
                             "there (dask scheduler) or run without --scheduler") from None


def run_sweep(source, grid=None, overrides=(), chunk_size: int = 256, *, tol: float = 1e-3, samples=None, seed=0,
              keep_trajectories: bool = False, scheduler: str | None = None,
              on_chunk: Callable | None = None, parts: Parts | None = None,
              exported: str | None = None) -> dict[str, np.ndarray]:
    """Run a sweep and return one column per metric, one row per case.

    `source` is a scenario file or bundled name, or a prepared `Sweep`; `grid` maps keys to
    value arrays (their product is swept) or is a list of `GridSpec`. `on_chunk(done, total,
    first, numbers, metrics, trajectories, ts)` is called as each chunk finishes (progress,
    streaming output; on a Dask cluster in order of completion): cases first..first+len-1 are
    done, `numbers` are their swept values, `done` counts every finished case. With `parts`
    (a `Parts` started for this sweep), the chunks already there are read, not run, and each
    chunk is written there as it finishes. `exported`: a directory of exported programs, where a
    chunk's compiled program is taken from (and kept for the next process)."""
    if isinstance(source, Sweep):
        sweep = source
    else:
        specs = grid if isinstance(grid, list) else [GridSpec(k, values=tuple(map(float, v))) for k, v in (grid or {}).items()]
        sweep = prepare(source, specs, overrides, samples, seed, chunk_size, tol)
    n, keys = sweep.n_cases, list(sweep.cases)
    bounds = chunk_bounds(n, sweep.chunk_size)
    results = {} if parts is None else {i: parts.read(i, signals=False)[0] for i in parts.done()}
    names = {frozenset(m) for m in results.values()}
    if len(names) > 1:
        raise ResumeError(f"{parts.path}: its chunks hold different metrics (not all of one sweep); move it away or "
                          "choose another --out")
    done = sum(b - a for i, (a, b) in enumerate(bounds) if i in results)
    todo = [i for i in range(len(bounds)) if i not in results]
    keep = TRAJECTORY_SIGNALS if keep_trajectories else ()
    with contextlib.closing(solve_chunks(sweep, todo, keep, scheduler, None if exported is None else str(exported))) as chunks:
        for i, m, kept, ts in chunks:
            if parts is not None:
                parts.write(i, m, kept, ts)
            results[i] = m
            a, b = bounds[i]
            done += b - a
            if on_chunk is not None:
                on_chunk(done, n, a, {k: sweep.cases[k][a:b] for k in keys}, m, kept, ts)
    return _table(sweep, [results[i] for i in range(len(bounds))])


def _table(sweep: Sweep, results: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The metrics table from each chunk's metrics, in case order."""
    n, keys = sweep.n_cases, list(sweep.cases)
    metrics = {k: np.concatenate([r[k] for r in results]) for k in results[0]}
    table = {"case": np.arange(n)}
    table.update({k: sweep.cases[k] for k in keys})
    codes = metrics.pop("outcome")
    values = _limit_values(sweep.scenario)
    words = {int(c): (kind_of(int(c)).status, kind_of(int(c)).event or "", describe(int(c), values) or "")
             for c in np.unique(codes)}
    for j, column in enumerate(("status", "event", "reason")):
        table[column] = np.array([words[int(c)][j] for c in codes], dtype=object)
    invalid = codes == code_of("invalid_start")
    for v in metrics.values():
        if v.dtype.kind == "f":
            v[invalid] = np.nan
    order = [f"{w}_{e}" for w in ("final", "peak", "t_tol") for e in ("e_s", "e_2", "e_3")]
    order += sorted((k for k in metrics if k.startswith("peak_u")), key=lambda k: int(k[6:]))
    order += ["t_final", "num_steps", "num_rejected_steps"]
    table.update({k: metrics[k] for k in order})
    return table


def _limit_values(scenario: Scenario) -> dict:
    """The base scenario's limits, quoted by the outcome messages of the rows."""
    sim, ctl = scenario.simulation, scenario.controller
    return {"singular_margin": sim.singular_margin, "tube": sim.tube, "kappa_min": sim.kappa_min,
            "q2_switch": ctl.q2_switch, "max_steps": sim.max_steps, "limit_margin": sim.limit_margin}
