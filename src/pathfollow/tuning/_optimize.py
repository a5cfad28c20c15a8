"""The tuner: the gradient of the merit (`tuning.merit`) with respect to the parameters' unbounded
coordinates, by reverse mode through the whole run (`tuning.run_case`), compiled once inside
optimistix's BFGS step (a backtracking Armijo line search: every iterate lowers the merit; a
trial whose run fails or crosses a stop condition counts as infinite and is stepped back from).
The result is the best iterate that meets the constraints on the samples."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._limits import MAX_ITERATIONS
from ..plants import PLANTS
from ..scenario import Scenario, build_loop, load_scenario, to_toml, with_numbers
from ..simulation import ExportedSolveCache, code_of, name_of
from ..sweep import GridError, GridSpec, make_template, prepare
from ._objectives import Constraints, Objective, merit, parse_objective, true_metrics
from ._parameters import Parameter, TuneError, resolve_parameters, start_point
from ._run import INTEGRALS, Run, run_case, sample_times


@dataclasses.dataclass
class TuneResult:
    """`scenario`: the resolved scenario with the tuned values; `history`: one entry per iterate
    (columns of history.parquet); `best`: the chosen iterate's index; `before`, `after`: the
    runs at the start and at the chosen iterate (host arrays)."""

    scenario: Scenario
    base: Scenario
    label: str
    params: list[Parameter]
    objective: Objective
    constraints: Constraints
    history: dict[str, np.ndarray]
    best: int
    feasible: bool
    before: Run
    after: Run
    wall_s: float
    program_cache: dict | None = None  # how the programs were served (`ExportedSolveCache.counts`), with a cache

    @property
    def values(self) -> dict[str, float]:
        return {p.key: float(self.history[p.key][self.best]) for p in self.params}

    @property
    def start(self) -> dict[str, float]:
        return {p.key: float(self.history[p.key][0]) for p in self.params}


@contextlib.contextmanager
def _source(scenario: str | Scenario):
    """A source `load_scenario` and `sweep.prepare` read: the file or bundled name itself, or a
    Scenario written to a temporary file (its relative paths are already absolute)."""
    if not isinstance(scenario, Scenario):
        yield scenario
        return
    with tempfile.TemporaryDirectory(prefix="pathfollow-tune-") as folder:
        path = Path(folder) / f"{scenario.name or 'scenario'}.toml"
        path.write_text(to_toml(scenario), encoding="utf-8")
        yield str(path)


def _torque_limits(max_torque, loop, n: int):
    if max_torque is None:
        return None
    if isinstance(max_torque, str):
        if max_torque != "model":
            try:
                max_torque = [float(v) for v in max_torque.split(",")]
            except ValueError:
                raise TuneError(f'--max-torque {max_torque}: numbers (one, or one per joint) or "model"') from None
        else:
            model = loop.controller.model
            effort = getattr(model, "effort_limits", None)
            if effort is None or not np.all(np.isfinite(np.asarray(effort))):
                names = getattr(model, "joint_names", None) or [f"joint {i + 1}" for i in range(n)]
                without = names if effort is None else [j for j, e in zip(names, np.asarray(effort)) if not np.isfinite(e)]
                raise TuneError(f"--max-torque model: the arm gives no (finite) effort limits for {', '.join(without)}; "
                                "give the limits, e.g. --max-torque 5,400,10")
            max_torque = np.asarray(effort).tolist()
    limits = np.broadcast_to(np.asarray(max_torque, dtype=float).reshape(-1), (n,)) if np.size(max_torque) in (1, n) else None
    if limits is None or not np.all(np.isfinite(limits) & (limits > 0)):
        raise TuneError(f"--max-torque: one limit > 0, or {n} (one per joint), got {max_torque}")
    return tuple(float(v) for v in limits)


def tune(
    scenario: str | Scenario,
    params: Sequence[str],
    objective: str | Objective = "ise",
    *,
    overrides: Sequence[str] = (),
    max_torque: str | float | Sequence[float] | None = None,
    max_error: float | None = None,
    iterations: int = 50,
    time_limit: float | None = None,
    weight: float = 1e3,
    on_iteration: Callable[[dict], None] | None = None,
    exported: ExportedSolveCache | None = None,
) -> TuneResult:
    """Tune numeric scenario keys by gradient through the simulation.

    `params`: `KEY` or `KEY=LO:HI` (tunable keys: `tunable_keys`); `objective`: `ise`, `itae` or
    `time-to TOL`; `max_torque`: per joint (one number for all) or "model" (the arm's effort
    limits); `max_error`: bound on the peak of max_j |e_j| [m]. Stops after `iterations`
    optimizer steps (each a run with its gradient; a step the line search rejects is no iterate
    of the history), at convergence, or after `time_limit` seconds. `on_iteration(row)` sees each
    history row. `exported`: the exported programs (`simulation.ExportedSolveCache`) to take the
    run, the optimizer's step and its test from, so that a new process neither traces nor compiles
    them. Raises `TuneError` / `ScenarioError` (one line) on bad input."""
    start = time.perf_counter()
    obj = parse_objective(objective) if isinstance(objective, str) else objective
    if not (int(iterations) == iterations and 1 <= iterations <= MAX_ITERATIONS):
        raise TuneError(f"--iterations {iterations}: must be an integer from 1 to {MAX_ITERATIONS} (MAX_ITERATIONS)")
    if not (math.isfinite(weight) and weight >= 0):
        raise TuneError(f"--penalty {weight!r}: the constraints' weight must be a finite number >= 0")
    if time_limit is not None and not time_limit > 0:
        raise TuneError(f"--time {time_limit:g}: must be > 0 s")
    if max_error is not None and not max_error > 0:
        raise TuneError(f"--max-error {max_error:g}: must be > 0 m")
    with _source(scenario) as source:
        base, label = load_scenario(source, list(overrides))
        if not PLANTS[base.plant.engine].option("batched", True):
            raise TuneError(f"plant.engine = {base.plant.engine!r}: the MuJoCo plant is not differentiable; tune on the "
                            "JAX plant (--set plant.engine=jax), then check the tuned gains with `pathfollow run` on MuJoCo")
        resolved, loop = build_loop(base, label)
        parameters = resolve_parameters(list(params), resolved, loop.n)
        try:  # the keys' requirements and the bounds against the schema, as a sweep checks its grid
            prepare(source, [GridSpec(p.key, lo=p.lo, hi=p.hi, n=2) for p in parameters], list(overrides), chunk_size=1)
        except GridError as err:
            raise TuneError(str(err).replace("--grid", "--param")) from None
    constraints = Constraints(_torque_limits(max_torque, loop, loop.n), max_error, weight)
    tpl = make_template(base, label)
    sim = resolved.simulation
    problem = (tpl, tuple(parameters), obj, constraints, sample_times(sim.t_end, sim.output_dt, resolved.control.period),
               jnp.asarray(float(sim.t_end)), sim.max_steps)
    t_end = problem[5]
    programs = _Programs(exported)
    solver = SOLVER
    z = start_point(parameters, resolved)
    (m0, (g0, run0)) = programs.evaluate(problem, z, jnp.asarray(1.0))
    scale = float(run0.integrals[obj.index])  # the objective's value at the start normalises the merit
    if not (np.isfinite(float(m0)) and np.isfinite(scale) and scale > 0):
        raise TuneError(f"the run at the start does not complete or gives {obj.name} = {scale:g} "
                        f"({name_of(int(run0.outcome))}): change the scenario or the parameters' start")
    if obj.name == "time-to" and scale >= float(t_end) * (1 - 1e-6):
        raise TuneError(f"--objective time-to {obj.tol:g}: the start never comes near |e| < {obj.tol:g} m before "
                        f"t_end = {float(t_end):g} s, where the surrogate is flat (no gradient): set a longer "
                        "simulation.t_end or start from gains that converge")
    scale = jnp.asarray(scale)
    f_struct, aux_struct = jax.tree.map(lambda x: jax.ShapeDtypeStruct(jnp.shape(x), jnp.result_type(x)), (m0, (g0, run0)))
    state = solver.init(functools.partial(_evaluate, *problem), z, scale, {}, f_struct, aux_struct, frozenset())
    to_x = eqx.filter_jit(lambda z: jnp.stack([p.value(z[i]) for i, p in enumerate(parameters)]))
    dx_dz = eqx.filter_jit(lambda z: jnp.diagonal(jax.jacfwd(to_x)(z)))
    names = constraints.names(loop.n)
    rows, runs = [], {}
    for evaluation in range(1, int(iterations) + 1):
        z, state, _ = programs.step(problem, z, state, scale)
        if int(state.num_accepted_steps) > len(rows):  # a new iterate: its merit, gradient and run are the state's
            g, run = jax.tree.map(np.asarray, state.aux)
            grad = np.asarray(state.f_info.grad)
            x, dx = np.asarray(to_x(z)), np.asarray(dx_dz(z))
            row = {"iteration": len(rows), "evaluations": evaluation, **{p.key: x[i] for i, p in enumerate(parameters)},
                   "objective": float(run.integrals[obj.index]), "merit": float(state.f_info.f),
                   **{name: float(run.integrals[i]) for i, name in enumerate(INTEGRALS)},
                   **{f"g_{n}": float(g[i]) for i, n in enumerate(names)},
                   **{f"grad_{p.key}": float(grad[i] / dx[i]) for i, p in enumerate(parameters)},
                   "grad_norm": float(np.linalg.norm(grad)), **true_metrics(run, obj.tol),
                   "outcome": name_of(int(run.outcome)), "wall_s": time.perf_counter() - start}
            rows.append(row)
            if not runs:
                runs["before"] = run
            if "best" not in runs or _better(row, rows[runs["best"]], constraints):
                runs["best"], runs["after"] = row["iteration"], run
            if on_iteration is not None:
                on_iteration(row)
        if bool(programs.done(problem, z, state, scale)) or (time_limit is not None and time.perf_counter() - start > time_limit):
            break
    history = {k: np.asarray([r[k] for r in rows], dtype=object if k == "outcome" else None) for k in rows[0]}
    best = runs["best"]
    tuned = with_numbers(resolved, {p.key: float(history[p.key][best]) for p in parameters}, label)
    return TuneResult(scenario=tuned, base=resolved, label=label, params=parameters, objective=obj,
                      constraints=constraints, history=history, best=best,
                      feasible=_feasible(rows[best], constraints), before=runs["before"], after=runs["after"],
                      wall_s=time.perf_counter() - start, program_cache=None if exported is None else exported.counts)


def _evaluate(tpl, parameters, obj, constraints, ts, t_end, max_steps: int, z, scale):
    """The merit of the parameters' unbounded coordinates z (`inf` where the run fails or crosses
    a stop condition: the line search steps back) and (its constraints' values, the run)."""
    numbers = {p.key: p.value(z[i]) for i, p in enumerate(parameters)}
    run = run_case(tpl, numbers, t_end, ts, max_steps, obj.tol, obj.width)
    m, g = merit(run, obj, constraints, scale)
    return jnp.where((run.outcome == code_of("completed")) & jnp.isfinite(m), m, jnp.inf), (g, run)


#: the optimizer: BFGS with optimistix's backtracking Armijo line search
SOLVER = optx.BFGS(rtol=1e-8, atol=1e-8)


def _step(problem, z, state, scale):
    """One step of the optimizer on `_evaluate`: (z, state, aux)."""
    return SOLVER.step(functools.partial(_evaluate, *problem), z, scale, {}, state, frozenset())


def _done(problem, z, state, scale):
    """Whether the optimizer has converged."""
    return SOLVER.terminate(functools.partial(_evaluate, *problem), z, scale, {}, state, frozenset())[0]


class _Programs:
    """The compiled programs of a tune: one run (`_evaluate`), one optimizer step, its test; taken
    from `exported` (found by their structure: every number, the parameters' values included, is
    an input) where it is given."""

    _jitted = {f: eqx.filter_jit(f) for f in (_evaluate, _step, _done)}

    def __init__(self, exported: ExportedSolveCache | None):
        self.exported = exported

    def _call(self, fn, *args):
        if self.exported is None:
            return self._jitted[fn](*args)
        return self.exported.call(fn, self._jitted[fn], *args)

    def evaluate(self, problem, z, scale):
        return self._call(_evaluate, *problem, z, scale)

    def step(self, problem, z, state, scale):
        return self._call(_step, problem, z, state, scale)

    def done(self, problem, z, state, scale):
        return self._call(_done, problem, z, state, scale)


#: relative slack of the constraints on the samples: a peak the gains cannot move (gravity at the
#: path's end) equals its limit to rounding, which differs between solves
SLACK = 1e-9


def _feasible(row: dict, constraints: Constraints) -> bool:
    """The constraints on the samples (true peaks), to `SLACK`."""
    ok = True
    if constraints.max_torque is not None:
        ok &= all(row[f"peak_u{i + 1}"] <= lim * (1 + SLACK) for i, lim in enumerate(constraints.max_torque))
    if constraints.max_error is not None:
        ok &= row["peak_error"] <= constraints.max_error * (1 + SLACK)
    return bool(ok)


def _better(row: dict, best: dict, constraints: Constraints) -> bool:
    """Feasible before infeasible; then the smaller objective (infeasible ones: the smaller merit)."""
    fr, fb = _feasible(row, constraints), _feasible(best, constraints)
    if fr != fb:
        return fr
    key = "objective" if fr else "merit"
    return row[key] < best[key]

