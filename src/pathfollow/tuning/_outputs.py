"""What `pathfollow tune` writes, atomically (`io.staged`): tuned.toml (the resolved scenario with
the tuned values: `pathfollow run tuned.toml` runs it), history.parquet (one row per iterate),
tune.json (the parameters, bounds, start and tuned values, objective and true metrics before and
after), and the figures objective.png/.svg (the objective and the constraints over the iterates)
and before-after.png/.svg (|e_s|, |e_2|, |e_3| and the torques at the start and tuned)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io import staged, versions, write_json, write_parquet
from ..plots import PANEL_COLOURS, RC, figure, save
from ..scenario import to_toml
from ._optimize import TuneResult


def summary(result: TuneResult) -> dict:
    """tune.json's content."""
    h, best = result.history, result.best
    metrics = [k for k in h if k == "t_tol" or k.startswith("peak_")]
    pick = lambda i: {k: _num(h[k][i]) for k in ("objective", *metrics)}  # noqa: E731
    c = result.constraints
    return {
        "scenario": result.label,
        "objective": {"name": result.objective.name, "tol": result.objective.tol, "width": result.objective.width,
                      "label": result.objective.label},
        "constraints": {"max_torque": None if c.max_torque is None else list(c.max_torque), "max_error": c.max_error,
                        "weight": c.weight},
        "parameters": [{"key": p.key, "lo": p.lo, "hi": p.hi, "scale": "log" if p.log else "linear",
                        "start": result.start[p.key], "tuned": result.values[p.key]} for p in result.params],
        "iterations": len(h["iteration"]),
        "best_iteration": int(best),
        "feasible": result.feasible,
        "before": pick(0),
        "after": pick(best),
        "wall_s": result.wall_s,
        **({} if result.program_cache is None else {"program_cache": dict(result.program_cache)}),
        "versions": versions(),
    }


def _num(v):
    v = float(v)
    return v if np.isfinite(v) else None


def write_tune(out: Path, result: TuneResult, figures: bool = True) -> list[Path]:
    """tuned.toml, history.parquet, tune.json and (with `figures`) the two figures into `out`."""
    with staged(out) as stage:
        (stage / "tuned.toml").write_text(to_toml(result.scenario), encoding="utf-8")
        write_parquet(stage / "history.parquet", result.history)
        write_json(stage / "tune.json", summary(result))
        if figures:
            save(objective_figure(result), stage, "objective")
            save(before_after_figure(result), stage, "before-after")
        names = sorted(f.name for f in stage.iterdir())
    return [Path(out) / n for n in names]


def objective_figure(result: TuneResult):
    """a: the objective over the iterates, the chosen one marked; b: each constraint g (<= 0
    holds) over the iterates."""
    import matplotlib.pyplot as plt

    h = result.history
    it = np.asarray(h["iteration"])
    g_keys = [k for k in h if k.startswith("g_")]
    with plt.rc_context(RC):
        fig = figure(figsize=(11, 4))
        ax = fig.add_subplot(1, 2 if g_keys else 1, 1)
        obj = np.asarray(h["objective"], dtype=float)
        ax.plot(it, obj, "o-", color=PANEL_COLOURS[0], ms=3, lw=1, label="iterates")
        ax.plot([result.best], [obj[result.best]], "*", color=PANEL_COLOURS[2], ms=12, label="tuned")
        if result.objective.name == "time-to":
            ax.plot(it, np.asarray(h["t_tol"], dtype=float), ".", color="0.4", ms=3, label="true time to tol (samples)")
        ax.set_xlabel("iteration")
        ax.set_ylabel(result.objective.label)
        ax.set_title("a – objective")
        ax.legend()
        if g_keys:
            ax = fig.add_subplot(1, 2, 2)
            for k in g_keys:
                ax.plot(it, np.asarray(h[k], dtype=float), lw=1, label=k[2:])
            ax.axhline(0.0, color="k", lw=0.8)
            ax.set_xlabel("iteration")
            ax.set_ylabel("g = peak / limit - 1")
            ax.set_title("b – constraints (g <= 0 holds)")
            ax.legend()
        fig.suptitle(f"{result.label}: tuning {', '.join(p.key for p in result.params)}")
    return fig


def before_after_figure(result: TuneResult):
    """a: |e_s|, |e_2|, |e_3| at the start (dashed) and tuned (solid), log scale, the tolerance
    dotted; b: the torques relative to their limits (or in their units without limits)."""
    import matplotlib.pyplot as plt

    limits = result.constraints.max_torque
    with plt.rc_context(RC):
        fig = figure(figsize=(11, 4))
        ax = fig.add_subplot(1, 2, 1)
        for run, ls, when in ((result.before, "--", "start"), (result.after, "-", "tuned")):
            t, e = np.asarray(run.t)[run.valid], np.abs(np.asarray(run.e))[run.valid]
            for j, (name, colour) in enumerate(zip(("e_s", "e_2", "e_3"), PANEL_COLOURS)):
                ax.semilogy(t, np.where(e[:, j] > 0, e[:, j], np.nan), ls=ls, color=colour, lw=1.1,
                            label=f"$|{name}|$ {when}")
        ax.axhline(result.objective.tol, color="k", lw=0.8, ls=":")
        ax.set_ylim(bottom=max(ax.get_ylim()[0], 1e-14))  # below: the solver's rounding
        t_tol = np.asarray(result.history["t_tol"], dtype=float)[[0, result.best]]
        if np.all(np.isfinite(t_tol)):  # up to a while after the slower of the two reaches the tolerance
            ax.set_xlim(0.0, min(float(np.asarray(result.after.t)[-1]), 1.5 * float(t_tol.max()) + 1e-9))
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("path error [m]")
        ax.set_title("a – path errors")
        ax.legend(fontsize=7, ncol=2)
        ax = fig.add_subplot(1, 2, 2)
        n = np.asarray(result.after.torque).shape[1]
        colours = [plt.get_cmap("tab10")(i % 10) for i in range(n)]
        for run, ls, when in ((result.before, "--", "start"), (result.after, "-", "tuned")):
            t, u = np.asarray(run.t)[run.valid], np.asarray(run.torque)[run.valid]
            for i in range(n):
                scale = limits[i] if limits is not None else 1.0
                ax.plot(t, u[:, i] / scale, ls=ls, color=colours[i], lw=1.1, label=f"$u_{i + 1}$ {when}")
        if limits is not None:
            for y in (-1.0, 1.0):
                ax.axhline(y, color="k", lw=0.8, ls=":")
        ax.set_xscale("symlog", linthresh=max(float(np.asarray(result.after.t)[1]), 1e-3) * 10)
        ax.set_xlim(left=0.0)
        ax.set_xlabel("$t$ [s] (linear below 10 samples, log above)")
        ax.set_ylabel("torque / limit" if limits is not None else "torque [N m, N]")
        ax.set_title("b – torques")
        ax.legend(fontsize=7, ncol=2)
        fig.suptitle(f"{result.label}: start and tuned")
    return fig
