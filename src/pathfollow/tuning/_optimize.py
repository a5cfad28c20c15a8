"""The tuner: the gradient of the merit (`tuning.merit`) with respect to the parameters' unbounded
coordinates, by reverse mode through the whole run (`tuning.run_case`), one `jax.value_and_grad`
compiled once; Adam (optax; its step, invariant to the gradient's scale, crosses the plateaus
of a time-to objective) in those coordinates, the learning rate decaying along a cosine. An
iterate whose run fails or crosses a stop condition is rejected: the tuner returns to the last
accepted iterate with half the step. The result is the best accepted iterate that meets the constraints on the samples."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from ..scenario import Scenario, build_loop, load_scenario
from ..simulation import code_of, name_of
from ..sweep import GridError, GridSpec, make_template, prepare
from ._objectives import Constraints, Objective, merit, parse_objective, true_metrics
from ._parameters import Parameter, TuneError, resolve_parameters, start_point, with_values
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

    @property
    def values(self) -> dict[str, float]:
        return {p.key: float(self.history[p.key][self.best]) for p in self.params}

    @property
    def start(self) -> dict[str, float]:
        return {p.key: float(self.history[p.key][0]) for p in self.params}


def _scenario(scenario, overrides) -> tuple[Scenario, str, str]:
    """(scenario, label, a source that `sweep.prepare` can read)."""
    if isinstance(scenario, Scenario):
        import tempfile
        from pathlib import Path

        from ..scenario import to_toml

        path = Path(tempfile.mkdtemp(prefix="pathfollow-tune-")) / f"{scenario.name or 'scenario'}.toml"
        path.write_text(to_toml(scenario), encoding="utf-8")
        scenario = str(path)
    loaded, label = load_scenario(scenario, list(overrides))
    return loaded, label, scenario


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
            effort = getattr(loop.controller.model, "effort_limits", None)
            if effort is None or not np.all(np.isfinite(np.asarray(effort))):
                raise TuneError('--max-torque model: the arm gives no (finite) effort limits; give the limits, e.g. '
                                '--max-torque 5,400,10')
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
    learning_rate: float = 0.1,
    weight: float = 1e3,
    on_iteration: Callable[[dict], None] | None = None,
) -> TuneResult:
    """Tune numeric scenario keys by gradient through the simulation.

    `params`: `KEY` or `KEY=LO:HI` (tunable keys: `tunable_keys`); `objective`: `ise`, `itae` or
    `time-to TOL`; `max_torque`: per joint (one number for all) or "model" (the arm's effort
    limits); `max_error`: bound on the peak of max_j |e_j| [m]. Stops after `iterations`
    evaluations or `time_limit` seconds. `on_iteration(row)` sees each history row. Raises
    `TuneError` / `ScenarioError` (one line) on bad input."""
    start = time.perf_counter()
    obj = parse_objective(objective) if isinstance(objective, str) else objective
    if not (int(iterations) == iterations and iterations >= 1):
        raise TuneError(f"--iterations {iterations}: must be an integer >= 1")
    if time_limit is not None and not time_limit > 0:
        raise TuneError(f"--time {time_limit:g}: must be > 0 s")
    if max_error is not None and not max_error > 0:
        raise TuneError(f"--max-error {max_error:g}: must be > 0 m")
    base, label, source = _scenario(scenario, overrides)
    if base.plant.engine != "jax":
        raise TuneError(f"plant.engine = {base.plant.engine!r}: the MuJoCo plant is not differentiable; tune on the JAX "
                        "plant (--set plant.engine=jax), then check the tuned gains with `pathfollow run` on MuJoCo")
    resolved, loop = build_loop(base, label)
    parameters = resolve_parameters(list(params), resolved, loop.n)
    try:  # the keys' requirements and the bounds against the schema, as a sweep checks its grid
        prepare(source, [GridSpec(p.key, lo=p.lo, hi=p.hi, n=2) for p in parameters], list(overrides))
    except GridError as err:
        raise TuneError(str(err).replace("--grid", "--param")) from None
    constraints = Constraints(_torque_limits(max_torque, loop, loop.n), max_error, weight)
    tpl = make_template(base, label)
    sim = resolved.simulation
    ts = sample_times(sim.t_end, sim.output_dt, resolved.control.period)
    t_end = jnp.asarray(float(sim.t_end))

    def evaluate(z, scale):
        numbers = {p.key: p.value(z[i]) for i, p in enumerate(parameters)}
        run = run_case(tpl, numbers, t_end, ts, sim.max_steps, obj.tol, obj.width)
        m, g = merit(run, obj, constraints, scale)
        return m, (g, run)

    value_and_grad = eqx.filter_jit(jax.value_and_grad(evaluate, has_aux=True))
    to_x = eqx.filter_jit(lambda z: jnp.stack([p.value(z[i]) for i, p in enumerate(parameters)]))
    dx_dz = eqx.filter_jit(jax.vmap(jax.grad(lambda zi, i: jnp.stack([p.value(zi) for p in parameters])[i]),
                                    in_axes=(0, 0)))
    z = start_point(parameters, resolved)
    # the step shrinks along a cosine to 1/100 over the budget: large moves first, then settling
    optimizer = optax.adam(optax.cosine_decay_schedule(learning_rate, int(iterations), alpha=0.01))
    state = optimizer.init(z)
    names = constraints.names(loop.n)
    rows, runs, scale = [], {}, None
    accepted = None  # (z, optimizer state, last update) of the last accepted iterate
    step = 1.0
    for it in range(int(iterations)):
        if scale is None:  # the objective's value at the start normalises the merit
            (_, (_, run0)), _ = value_and_grad(z, jnp.asarray(1.0))
            scale = float(run0.integrals[obj.index])
            if not (np.isfinite(scale) and scale > 0):
                raise TuneError(f"the run at the start gives {obj.name} = {scale:g}: nothing to minimise "
                                f"({name_of(int(run0.outcome))})")
        (m, (g, run)), grad = value_and_grad(z, jnp.asarray(scale))
        m, g, grad = float(m), np.asarray(g), np.asarray(grad)
        outcome = int(run.outcome)
        ok = bool(np.isfinite(m) and np.all(np.isfinite(grad)) and outcome == code_of("completed"))
        x = np.asarray(to_x(z))
        true = true_metrics(run, obj.tol)
        row = {"iteration": it, **{p.key: x[i] for i, p in enumerate(parameters)},
               "objective": float(run.integrals[obj.index]), "merit": m,
               **{name: float(run.integrals[i]) for i, name in enumerate(INTEGRALS)},
               **{f"g_{n}": float(g[i]) for i, n in enumerate(names)},
               **{f"grad_{p.key}": float(grad[i] / dz) for i, (p, dz) in
                  enumerate(zip(parameters, np.asarray(dx_dz(z, jnp.arange(len(parameters))))))},
               "grad_norm": float(np.linalg.norm(grad)), **true,
               "outcome": name_of(outcome), "accepted": ok, "wall_s": time.perf_counter() - start}
        rows.append(row)
        if ok and (not runs or it == 0 or _better(row, rows[runs["best"]], constraints, obj)):
            runs["best"], runs["after"] = it, jax.tree.map(np.asarray, run)
        if it == 0:
            runs["before"] = jax.tree.map(np.asarray, run)
        if on_iteration is not None:
            on_iteration(row)
        if time_limit is not None and time.perf_counter() - start > time_limit:
            break
        if ok:
            updates, state = optimizer.update(jnp.asarray(grad), state, z)
            accepted = (z, state, updates)
            z = z + step * updates
        elif accepted is not None:  # back to the last accepted iterate, half the step
            step /= 2
            z = accepted[0] + step * accepted[2]
        else:
            break  # the start itself fails: nothing to improve on
    if "best" not in runs:
        raise TuneError(f"the run at the start does not complete ({rows[0]['outcome']}): change the scenario or "
                        "the parameters' start")
    history = {k: np.asarray([r[k] for r in rows], dtype=object if k == "outcome" else None) for k in rows[0]}
    best = runs["best"]
    tuned = with_values(resolved, {p.key: float(history[p.key][best]) for p in parameters})
    return TuneResult(scenario=tuned, base=resolved, label=label, params=parameters, objective=obj,
                      constraints=constraints, history=history, best=best,
                      feasible=_feasible(rows[best], constraints), before=runs["before"], after=runs["after"],
                      wall_s=time.perf_counter() - start)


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


def _better(row: dict, best: dict, constraints: Constraints, obj: Objective) -> bool:
    """Feasible before infeasible; then the smaller objective (infeasible ones: the smaller merit)."""
    fr, fb = _feasible(row, constraints), _feasible(best, constraints)
    if fr != fb:
        return fr
    key = "objective" if fr else "merit"
    return row[key] < best[key]

