"""`pathfollow reproduce`: the paper's six simulations in one batched solve, Figures 5-12 with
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
    from ..io import staged, versions, write_report
    from ..scenario import build, to_toml
    from ..scenario.paper import FIGURES, paper_cases
    from ..simulation import simulate_batch

    start = time.perf_counter()
    with _progress(console) as progress, staged(out) as stage:
        task = progress.add_task("solving the six cases (2 parametrisations x 3 gains) in one batched solve", total=None)
        cases = paper_cases()
        built = [build(s, label) for _, _, s, label in cases]
        sim = built[0].scenario.simulation
        results = simulate_batch(
            [b.loop for b in built], [b.y0 for b in built], sim.t_end, sim.output_dt,
            rtol=sim.rtol, atol=sim.atol, limits=[b.limits for b in built], max_steps=sim.max_steps,
        )
        progress.update(task, description="solved the six cases", completed=1, total=1)
        task = progress.add_task("drawing Figures 5-12", total=len(FIGURES) * 4)
        grouped = {}
        for figs in FIGURES:
            mine = [i for i, (f, *_) in enumerate(cases) if f is figs]
            group = [(cases[i][1], results[i]) for i in mine]
            grouped[figs.parametrisation] = group
            _draw_paper_figures(stage, figs, group, built[mine[0]])
            progress.advance(task, 4)
            (stage / f"scenario-{figs.parametrisation}.toml").write_text(to_toml(built[mine[0]].scenario), encoding="utf-8")
        b0 = built[0]
        theta0 = b0.y0[:3]
        p0 = np.asarray(b0.loop.plant.fk(jnp.asarray(theta0)))
        write_report(
            stage / "report.md",
            cases=grouped,
            initial={"theta": theta0, "p": p0},
            wall_s=time.perf_counter() - start,
            versions=versions(),
        )
        if beyond:
            task = progress.add_task("the two figures past the paper: singularity and erratum", total=None)
            beyond_figures(stage)
            progress.update(task, completed=1, total=1)
    return sorted(Path(out).glob("fig*.png"))


def _draw_paper_figures(stage: Path, figs, group, built) -> None:
    """Trajectory and error figures of one parametrisation, with their CSV data."""
    from ..io import write_csv
    from ..plots import error_figure, save, trajectory_figure

    t, s_d = group[0][1].t, group[0][1]["s_d"]
    path = np.asarray(jax.vmap(built.loop.controller.kinematic.curve.position)(jnp.asarray(s_d)))
    data = {"t": t, "s_d": s_d, "path_x": path[:, 0], "path_y": path[:, 1], "path_z": path[:, 2]}
    for kp, r in group:
        data.update({f"{k}_kp{kp:g}": r[k] for k in ("x", "y", "z")})
    panels = [(kp, r.columns) for kp, r in group]
    write_csv(stage / f"fig{figs.trajectory:02d}.csv", data)
    save(trajectory_figure(panels, path, figs.trajectory, figs.parametrisation), stage, f"fig{figs.trajectory:02d}")
    for key in ("e_2", "e_3", "e_s"):
        number = getattr(figs, key)
        write_csv(stage / f"fig{number:02d}.csv", {"t": t, **{f"{key}_kp{kp:g}": r[key] for kp, r in group}})
        save(error_figure(panels, key, number, figs.parametrisation), stage, f"fig{number:02d}")


def beyond_figures(stage: Path) -> dict:
    """fig_singularity and fig_erratum (PNG, SVG, CSV) from the bundled `overshoot` and `erratum`."""
    from ..io import write_csv
    from ..plots import erratum_figure, save, singularity_figure
    from ..scenario import build, load_scenario
    from ..simulation import simulate

    def run(name, overrides):
        scenario, label = load_scenario(name, overrides)
        b = build(scenario, label)
        return b, simulate(b.loop, b.y0, **b.simulate_kwargs())

    bp, paper = run("overshoot", [])  # the paper's form, near_path = "stop"
    _, consistent = run("overshoot", ["controller.formulation=consistent"])
    q2_switch = float(bp.scenario.controller.q2_switch)
    save(singularity_figure(paper.columns, consistent.columns, q2_switch), stage, "fig_singularity")
    write_csv(stage / "fig_singularity.csv", {
        "t": consistent.t, "q2_consistent": consistent["q2"], "det_P_along": consistent["det_P"],
        "det_Pbar": consistent["det_Pbar"],
        "t_paper": _pad(paper.t, len(consistent.t)), "q2_paper": _pad(paper["q2"], len(consistent.t)),
        "det_P_paper": _pad(paper["det_P"], len(consistent.t)),
    })
    _, mismatched = run("erratum", [])  # physical plant, printed model
    _, matched = run("erratum", ["controller.model_variant=physical"])
    save(erratum_figure(matched.columns, mismatched.columns), stage, "fig_erratum")
    cols = {"t": matched.t}
    for k in ("e_s", "e_2", "e_3", "u1", "u2", "u3"):
        cols[f"{k}_matched"] = matched[k]
        cols[f"{k}_printed"] = mismatched[k]
    write_csv(stage / "fig_erratum.csv", cols)
    return {"paper": paper, "consistent": consistent, "matched": matched, "mismatched": mismatched}


def _pad(x, n):
    """x followed by NaN up to length n (a run that stopped early)."""
    out = np.full(n, np.nan)
    out[: len(x)] = x
    return out
