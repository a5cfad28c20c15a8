"""`pathfollow tune`: validate, tune with one Rich line per iterate, write tuned.toml,
history.parquet, tune.json and the figures."""

from __future__ import annotations

import math
from pathlib import Path


def _line(row: dict, keys: list[str]) -> str:
    g = [v for k, v in row.items() if k.startswith("g_")]
    t_tol = row["t_tol"]
    parts = [f"{row['iteration']:>4}", f"objective {row['objective']:.6g}", f"merit {row['merit']:.6g}"]
    if g:
        parts.append(f"constraint {max(g):+.3g}")
    parts += [f"|grad| {row['grad_norm']:.3g}", "t_tol " + ("never" if math.isnan(t_tol) else f"{t_tol:.4g} s"),
              " ".join(f"{k}={row[k]:.5g}" for k in keys)]
    n = row["evaluations"]
    parts.append(f"({n} run{'s' if n != 1 else ''})")
    return "  ".join(parts)


def tune_command(source, out: Path, params, objective, max_torque, max_error, iterations, time_limit, penalty, width,
                 overrides, figures, out_console, err_console, fail):
    from ..scenario import ScenarioError, load_scenario
    from ._out import out_problem

    if (problem := out_problem(out)) is not None:
        fail(problem)
    try:  # the scenario first: bad input there needs no JAX (a fraction of a second)
        load_scenario(source, list(overrides))
    except ScenarioError as err:
        fail(str(err))
    from ..tuning import TuneError, parse_objective, tune, write_tune
    from ._cache import exported_solves

    keys = [p.partition("=")[0].strip() for p in params]
    try:
        result = tune(source, params, parse_objective(objective, width), overrides=overrides, max_torque=max_torque,
                      max_error=max_error, iterations=iterations, time_limit=time_limit, weight=penalty,
                      on_iteration=lambda row: err_console.print(_line(row, keys), markup=False, emoji=False,
                                                                       highlight=False),
                      exported=exported_solves())
    except (TuneError, ScenarioError) as err:
        fail(str(err))
    if figures:
        import matplotlib

        matplotlib.use("Agg")  # files only, no window
    paths = write_tune(out, result, figures=figures)
    h, best = result.history, result.best
    values = ", ".join(f"{k} = {v:.6g}" for k, v in result.values.items())
    out_console.print(f"tuned (iteration {best} of {len(h['iteration'])}, {result.wall_s:.1f} s): {values}", markup=False)
    t0, t1 = h["t_tol"][0], h["t_tol"][best]
    out_console.print(f"{result.objective.label}: {h['objective'][0]:.6g} -> {h['objective'][best]:.6g}; "
                      f"time to |e| < {result.objective.tol:g} m: {t0:.4g} s -> {t1:.4g} s", markup=False)
    if not result.feasible:
        err_console.print("warning: no iterate met the constraints on the samples; tuned.toml holds the least "
                          "infeasible one", markup=False)
    out_console.print(f"wrote {out}/{{{', '.join(p.name for p in paths)}}}", markup=False)
