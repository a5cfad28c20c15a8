"""Running a sweep: the base scenario built once as a template, cases applied to it as numbers
inside one compiled, vmapped solve per chunk (chunks padded to one shape: one compilation), here
or on a dask.distributed cluster, with a row of metrics per case."""

from __future__ import annotations

import dataclasses
import functools
import tomllib
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from ..geometry import project
from ..geometry.arclength import _du_ds, _integrate
from ..scenario import ScenarioError, build, load_scenario, to_toml
from ..scenario.schema import Scenario
from ..simulation import ClosedLoop, Limits
from ..simulation.events import curvature_zeros_between
from ..simulation.metrics import INVALID, run_metrics, status_of
from ..simulation.solve import output_times
from .grid import GridError, GridSpec, cases_from_specs
from .keys import SWEEPABLE, override_for

#: the signals kept per case with --save-trajectories
TRAJECTORY_SIGNALS = ("e", "p", "torque")
_PAD = 32  # curvature zeros carried per template


class Template(eqx.Module):
    """The base scenario, built once; a case is this plus numbers (see `keys.SWEEPABLE`)."""

    loop: ClosedLoop
    y0: Array
    limits: Limits
    rtol: Array
    atol: Array
    s0: Array
    offset: Array
    dtheta: Array
    zeros: Array  # zeros of the curvature on the reachable range, NaN-padded
    u0: float = eqx.field(static=True)
    elbow: str = eqx.field(static=True)
    offset_start: bool = eqx.field(static=True)
    arc_length: bool = eqx.field(static=True)


def make_template(scenario: Scenario, label: str) -> Template:
    b = build(scenario, label)
    ini, sim = scenario.initial, scenario.simulation
    kin = b.loop.controller.kinematic
    u0 = scenario.path.u0 if scenario.path.type == "parametric" else 0.0
    # zeros of the curvature within reach of any case: s_d of the base over the horizon, +-10 m
    ts = jnp.asarray(output_times(sim.t_end, max(sim.output_dt, sim.t_end / 1000)))
    span = 10.0 + float(np.max(np.abs(np.asarray(jax.vmap(lambda t: kin.reference.xi_d(t)[0])(ts)))))
    zeros = np.full(_PAD, np.nan)
    z = curvature_zeros_between(kin.curve, u0, -span, span, float(b.limits.kappa_min))[:_PAD]
    zeros[: len(z)] = z
    f = lambda x: jnp.asarray(float(x))  # noqa: E731
    return Template(
        loop=b.loop, y0=jnp.asarray(b.y0), limits=b.limits, rtol=f(sim.rtol), atol=f(sim.atol), s0=f(ini.s0),
        offset=jnp.asarray(ini.offset if ini.offset is not None else [0.0, 0.0], dtype=float),
        dtheta=jnp.asarray(ini.dtheta, dtype=float), zeros=jnp.asarray(zeros), u0=float(u0), elbow=ini.elbow,
        offset_start=ini.theta is None, arc_length=kin.curve.arc_length_parametrised,
    )


def _case(tpl: Template, numbers: dict):
    """Apply one case's numbers to the template (traceable)."""
    case = {"loop": tpl.loop, "limits": tpl.limits, "rtol": tpl.rtol, "atol": tpl.atol, "s0": tpl.s0,
            "offset": tpl.offset, "dtheta": tpl.dtheta}
    for key, value in numbers.items():
        SWEEPABLE[key][0](case, value)
    return case


def _start(tpl: Template, case):
    """y0 of a case and whether it is a valid start (reachable, regular, in the tube, unique
    projection, away from singularities); invalid cases run from the template's y0."""
    loop, limits = case["loop"], case["limits"]
    if not tpl.offset_start:
        return tpl.y0.at[3:6].set(case["dtheta"]), jnp.asarray(True)
    kin = loop.controller.kinematic
    s0 = case["s0"]
    u = tpl.u0 + s0 if tpl.arc_length else _integrate(_du_ds, kin.curve, jnp.asarray(0.0), s0, jnp.asarray(tpl.u0), 1e-12)
    f = kin.curve.frame(u)
    q2, q3 = case["offset"]
    p = f.r + q2 * f.N + q3 * f.B
    theta, reachable = kin.arm.inverse_kinematics(p, tpl.elbow)
    proj = project(kin.curve, p, u - 5.0, u + 5.0, tube=limits.tube)
    ok = (
        reachable & (f.speed > 1e-12) & (f.kappa > limits.kappa_min) & proj.inside_tube
        & (jnp.abs(proj.u - u) < 1e-6) & (loop.plant.singularity_margin(theta) > limits.singular_margin)
    )
    y0 = jnp.concatenate([theta, case["dtheta"], jnp.stack([s0, u])])
    return jnp.where(ok, y0, tpl.y0), ok


@functools.partial(eqx.filter_jit, donate="none")
def run_chunk(tpl: Template, numbers: dict, t_end, ts, max_steps: int, tol: float, keep: tuple[str, ...]):
    """Metrics (and kept signals) of a chunk of cases: numbers[key] has one entry per case."""

    def one(nums):
        case = _case(tpl, nums)
        y0, ok = _start(tpl, case)
        u = y0[-1]
        below = jnp.max(jnp.where(tpl.zeros < u, tpl.zeros, -1e300))
        above = jnp.min(jnp.where(tpl.zeros > u, tpl.zeros, 1e300))
        m, kept = run_metrics(case["loop"], y0, t_end, ts, case["rtol"], case["atol"], case["limits"],
                              (below, above), max_steps, tol, keep)
        m["status_code"] = jnp.where(ok, m["status_code"], INVALID)
        return m, kept

    return jax.vmap(one)(numbers)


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
    scenario, label = load_scenario(source, list(overrides))
    if scenario.controller.formulation != "consistent":
        raise GridError("a sweep runs formulation 'consistent'; set controller.formulation=consistent")
    kind = {"linear": "linear", "quadratic": "quadratic"}.get(scenario.reference.s_d, "expression")
    for spec in specs:
        _, needs, moves_start = SWEEPABLE[spec.key]
        if needs in ("linear", "quadratic") and needs != kind:
            raise GridError(f"--grid {spec.key}: needs reference.s_d = \"{needs}\" (the scenario has {scenario.reference.s_d!r})")
        if needs == "helix" and scenario.path.type != "helix":
            raise GridError(f"--grid {spec.key}: needs path.type = \"helix\"")
        if moves_start and scenario.initial.theta is not None:
            raise GridError(f"--grid {spec.key}: moves the start, which needs an offset start (initial.offset), not initial.theta")
        for value in spec.to_check():
            try:
                load_scenario(source, list(overrides) + [override_for(spec.key, value, scenario)])
            except ScenarioError as err:
                raise GridError(f"--grid {spec.key}: value {value:g} is invalid: {err.key}: {err.message}") from None
    if chunk_size < 1:
        raise GridError(f"--chunk-size {chunk_size}: must be at least 1")
    return Sweep(scenario, label, cases_from_specs(specs, samples, seed) if specs else {}, chunk_size, tol)


@functools.lru_cache(maxsize=4)
def _template_from_toml(text: str) -> tuple[Template, Scenario]:
    """Built once per process (a dask worker builds and compiles once for all its chunks)."""
    scenario = Scenario.model_validate(tomllib.loads(text))
    return make_template(scenario, "sweep"), scenario


def _solve_chunk(scenario_toml: str, numbers: dict[str, np.ndarray], n: int, chunk_size: int, tol: float,
                 keep: tuple[str, ...]):
    """One chunk, padded to chunk_size with its last case: numpy in, numpy out (also on a worker)."""
    tpl, scenario = _template_from_toml(scenario_toml)
    sim = scenario.simulation
    padded = {k: jnp.asarray(np.concatenate([v, np.repeat(v[-1:], chunk_size - n)])) for k, v in numbers.items()}
    ts = jnp.asarray(output_times(sim.t_end, sim.output_dt))
    m, kept = run_chunk(tpl, padded, jnp.asarray(float(sim.t_end)), ts, sim.max_steps, tol, keep)
    m = {k: np.asarray(v)[:n] for k, v in m.items()}
    kept = {k: np.asarray(v)[:n] for k, v in kept.items()}
    return m, kept, np.asarray(ts)


def run_sweep(source, grid=None, overrides=(), chunk_size: int = 256, *, tol: float = 1e-3, samples=None, seed=0,
              keep_trajectories: bool = False, scheduler: str | None = None,
              on_chunk: Callable | None = None) -> dict[str, np.ndarray]:
    """Run a sweep and return one column per metric, one row per case.

    `source` is a scenario file or bundled name, or a prepared `Sweep`; `grid` maps keys to
    value arrays (their product is swept) or is a list of `GridSpec`. `on_chunk(done, total,
    first, numbers, metrics, trajectories, ts)` is called after each chunk (progress, streaming
    output): cases first..first+len-1 are done, `numbers` are their swept values."""
    if isinstance(source, Sweep):
        sweep = source
    else:
        specs = grid if isinstance(grid, list) else [GridSpec(k, values=tuple(map(float, v))) for k, v in (grid or {}).items()]
        sweep = prepare(source, specs, overrides, samples, seed, chunk_size, tol)
    text = to_toml(sweep.scenario)
    keys = list(sweep.cases)
    n = sweep.n_cases
    bounds = [(i, min(i + sweep.chunk_size, n)) for i in range(0, n, sweep.chunk_size)]
    keep = TRAJECTORY_SIGNALS if keep_trajectories else ()
    chunk = lambda a, b: {k: sweep.cases[k][a:b] for k in keys}  # noqa: E731
    results = []
    if scheduler is None:
        outputs = (_solve_chunk(text, chunk(a, b), b - a, sweep.chunk_size, sweep.tol, keep) for a, b in bounds)
    else:
        from dask.distributed import Client, as_completed

        client = Client(scheduler)
        futures = {client.submit(_solve_chunk, text, chunk(a, b), b - a, sweep.chunk_size, sweep.tol, keep,
                                 pure=False): i for i, (a, b) in enumerate(bounds)}
        ordered = {futures[fut]: fut.result() for fut in as_completed(futures)}
        client.close()
        outputs = (ordered[i] for i in range(len(bounds)))
    done = 0
    for (a, b), (m, kept, ts) in zip(bounds, outputs):
        done += b - a
        results.append(m)
        if on_chunk is not None:
            on_chunk(done, n, a, {k: sweep.cases[k][a:b] for k in keys}, m, kept, ts)
    metrics = {k: np.concatenate([r[k] for r in results]) for k in results[0]}
    table = {"case": np.arange(n)}
    table.update({k: sweep.cases[k] for k in keys})
    codes = metrics.pop("status_code")
    limits = sweep.scenario.simulation
    reasons = {}
    for c in np.unique(codes):
        status, event = status_of(int(c))
        reasons[int(c)] = (status, event or "", _reason(event, limits))
    table["status"] = np.array([reasons[int(c)][0] for c in codes], dtype=object)
    table["event"] = np.array([reasons[int(c)][1] for c in codes], dtype=object)
    table["reason"] = np.array([reasons[int(c)][2] for c in codes], dtype=object)
    invalid = codes == INVALID
    for k, v in metrics.items():
        if v.dtype.kind == "f":
            v[invalid] = np.nan
    order = [f"{w}_{e}" for w in ("final", "peak", "t_tol") for e in ("e_s", "e_2", "e_3")]
    order += sorted(k for k in metrics if k.startswith("peak_u")) + ["t_final", "num_steps", "num_rejected_steps"]
    table.update({k: metrics[k] for k in order})
    return table


def _reason(event: str | None, sim) -> str:
    if event is None:
        return ""
    if event == "initial":
        return ("the start is not valid: out of reach, outside the tube, not a unique projection, zero curvature "
                "or a singular arm (run the case alone for the exact reason)")
    if event == "solver":
        return "the ODE solver stopped (max_steps or non-finite values)"
    limits = Limits(singular_margin=sim.singular_margin, tube=sim.tube, kappa_min=sim.kappa_min)
    return limits.describe(event, u_zero=float("nan"))
