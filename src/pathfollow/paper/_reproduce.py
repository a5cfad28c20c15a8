"""The paper's reproduction (`pathfollow reproduce`): the six simulations in one batched solve, Figures 5-12 with
their data, and report.md; `--beyond` adds the two figures that go past the paper."""

from __future__ import annotations

import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn


def _progress(console):
    return Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=console,
                    transient=False)


def reproduce(out: Path, console, beyond: bool = False) -> list[Path]:
    """Solve, draw and report into `out` (staged: nothing half-written), a 3-D view of each case and
    index.html linking them all; returns the PNG figures."""
    from ..io import staged, trajectory_columns, versions
    from ..scenario import build, to_toml
    from ..simulation import describe_solver, simulate_batch
    from ..view import run_scene, write_view
    from ._cases import FIGURES, paper_cases
    from ._claims import Run
    from ._index import view_name, write_index
    from ._report import write_report

    start = time.perf_counter()
    with _progress(console) as progress, staged(out) as stage:
        task = progress.add_task("solving the six cases (2 parametrisations x 3 gains) in one batched solve", total=None)
        cases = paper_cases()
        built = [build(s, label) for _, _, s, label in cases]
        results = simulate_batch([b.loop for b in built], [b.state0 for b in built], **built[0].simulate_kwargs())
        progress.update(task, description="solved the six cases", completed=1, total=1)
        task = progress.add_task("drawing Figures 5-12", total=len(FIGURES) * 4)
        grouped = {}
        for figs in FIGURES:
            mine = [i for i, (f, *_) in enumerate(cases) if f is figs]
            group = [Run(cases[i][1], results[i]) for i in mine]
            grouped[figs.parametrisation] = group
            _draw_paper_figures(stage, figs, group, built[mine[0]])
            progress.advance(task, 4)
            (stage / f"scenario-{figs.parametrisation}.toml").write_text(to_toml(built[mine[0]].scenario), encoding="utf-8")
        b0 = built[0]
        theta0 = np.asarray(b0.state0.plant.theta)
        p0 = np.asarray(b0.loop.controller.model.fk(jnp.asarray(theta0)))
        write_report(
            stage / "report.md",
            cases=grouped,
            initial={"theta": theta0, "p": p0},
            wall_s=time.perf_counter() - start,
            versions=versions(),
            solver=describe_solver(b0.solver, b0.stepsize_controller),
        )
        if beyond:
            task = progress.add_task("the two figures past the paper: singularity and erratum", total=None)
            beyond_figures(stage)
            progress.update(task, completed=1, total=1)
        task = progress.add_task("a 3-D view of each case and index.html", total=len(cases))
        views = []
        for (figs, kp, _, label), b, result in zip(cases, built, results):
            name = view_name(figs.parametrisation, kp)
            write_view(stage / name, run_scene(b.loop.controller.model, b.loop.frame, trajectory_columns(result),
                                               b.scenario.robot, label, result.status, result.reason))
            views.append((name, label))
            progress.advance(task)
        write_index(stage / "index.html", views, beyond)
    return sorted(Path(out).glob("fig*.png"))


def _draw_paper_figures(stage: Path, figs, group, built) -> None:
    """Trajectory and error figures of one parametrisation, with their CSV data."""
    from ..io import write_csv
    from ..plots import save
    from ._figures import error_figure, trajectory_figure

    t, s_d = group[0].t, group[0]["s_d"]
    path = np.asarray(jax.vmap(built.loop.frame.curve.position)(jnp.asarray(s_d)))
    data = {"t": t, "s_d": s_d, "path_x": path[:, 0], "path_y": path[:, 1], "path_z": path[:, 2]}
    for r in group:
        data.update({f"{k}_kp{r.kp:g}": r[k] for k in ("x", "y", "z")})
    panels = [(r.kp, r.columns) for r in group]
    write_csv(stage / f"fig{figs.trajectory:02d}.csv", data)
    save(trajectory_figure(panels, path, figs.trajectory, figs.parametrisation), stage, f"fig{figs.trajectory:02d}")
    for key in ("e_2", "e_3", "e_s"):
        number = getattr(figs, key)
        write_csv(stage / f"fig{number:02d}.csv", {"t": t, **{f"{key}_kp{r.kp:g}": r[key] for r in group}})
        save(error_figure(panels, key, number, figs.parametrisation), stage, f"fig{number:02d}")


def beyond_figures(stage: Path) -> dict:
    """fig_singularity and fig_erratum (PNG, SVG, CSV) from the bundled `overshoot` and `erratum`;
    returns the four Results by name."""
    from ..io import trajectory_columns, write_csv
    from ..plots import save
    from ..scenario import build, load_scenario
    from ..simulation import simulate
    from ._figures import erratum_figure, singularity_figure

    def run(name, overrides):
        scenario, label = load_scenario(name, overrides)
        b = build(scenario, label)
        return b, simulate(b.loop, b.state0, **b.simulate_kwargs())

    bp, paper_run = run("overshoot", [])  # the paper's form, near_path = "stop"
    _, consistent_run = run("overshoot", ["controller.formulation=consistent"])
    paper, consistent = trajectory_columns(paper_run), trajectory_columns(consistent_run)
    q2_switch = float(bp.scenario.controller.q2_switch)
    save(singularity_figure(paper, consistent, q2_switch), stage, "fig_singularity")
    n = len(consistent["t"])
    write_csv(stage / "fig_singularity.csv", {
        "t": consistent["t"], "q2_consistent": consistent["q2"], "det_P_along": consistent["det_P"],
        "det_Pbar": consistent["det_Pbar"],
        "t_paper": _pad(paper["t"], n), "q2_paper": _pad(paper["q2"], n), "det_P_paper": _pad(paper["det_P"], n),
    })
    _, mismatched_run = run("erratum", [])  # physical plant, printed model
    _, matched_run = run("erratum", ["controller.model_variant=physical"])
    mismatched, matched = trajectory_columns(mismatched_run), trajectory_columns(matched_run)
    save(erratum_figure(matched, mismatched), stage, "fig_erratum")
    cols = {"t": matched["t"]}
    for k in ("e_s", "e_2", "e_3", "u1", "u2", "u3"):
        cols[f"{k}_matched"] = matched[k]
        cols[f"{k}_printed"] = mismatched[k]
    write_csv(stage / "fig_erratum.csv", cols)
    return {"paper": paper_run, "consistent": consistent_run, "matched": matched_run, "mismatched": mismatched_run}


def _pad(x, n):
    """x followed by NaN up to length n (a run that stopped early)."""
    out = np.full(n, np.nan)
    out[: len(x)] = x
    return out
