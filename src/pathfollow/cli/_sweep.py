"""`pathfollow sweep`: validate, run chunk by chunk with a progress bar, write Parquet."""

from __future__ import annotations

import time
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn


def sweep_command(source, out: Path, grid, samples, seed, overrides, save_trajectories, scheduler, chunk_size, tol,
                  out_console, err_console, fail):
    from ..io import TrajectoryWriter, staged, versions, write_json, write_parquet
    from ..scenario import ScenarioError, resolve, to_toml
    from ..sweep import GridError, parse_grid, prepare, run_sweep
    from ..view import write_report

    if out.exists() and not out.is_dir():
        fail(f"--out {out}: exists and is not a directory")
    if not grid:
        fail("--grid: give at least one KEY=VALUES, e.g. --grid controller.kp=0.02:0.1:64")
    try:
        specs = [parse_grid(g) for g in grid]
        sweep = prepare(source, specs, overrides, samples, seed, chunk_size, tol)
    except (GridError, ScenarioError) as err:
        fail(str(err))
    start = time.perf_counter()
    columns = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TimeRemainingColumn()]
    with Progress(*columns, console=err_console) as progress, staged(out) as stage:
        task = progress.add_task(f"sweep of {sweep.n_cases} cases", total=sweep.n_cases, rate="compiling...")
        writer = TrajectoryWriter(stage / "trajectories.parquet") if save_trajectories else None

        def on_chunk(done, total, first, numbers, metrics, kept, ts):
            elapsed = time.perf_counter() - start
            progress.update(task, completed=done, rate=f"{done / elapsed:.1f} cases/s")
            if writer is not None:
                import numpy as np

                writer.append(np.arange(first, first + len(next(iter(metrics.values())))), ts, kept)

        table = run_sweep(sweep, keep_trajectories=save_trajectories, scheduler=scheduler, on_chunk=on_chunk)
        if writer is not None:
            writer.close()
        write_parquet(stage / "metrics.parquet", table)
        n_joints = sum(c.startswith("peak_u") for c in table)
        write_report(stage / "report.html", table, list(sweep.cases), source, list(overrides),
                     resolve(sweep.scenario, n_joints, sweep.label))
        (stage / "scenario.toml").write_text(to_toml(sweep.scenario), encoding="utf-8")
        wall = time.perf_counter() - start
        counts = {s: int((table["status"] == s).sum()) for s in ("done", "stopped", "invalid")}
        write_json(stage / "sweep.json", {
            "scenario": sweep.label, "grid": list(grid), "samples": samples, "seed": seed, "set": list(overrides),
            "n_cases": sweep.n_cases, "chunk_size": chunk_size, "tol": tol, "scheduler": scheduler,
            "counts": counts, "wall_s": wall, "cases_per_s": sweep.n_cases / wall, "versions": versions(),
        })
    out_console.print(f"{sweep.n_cases} cases in {wall:.1f} s ({sweep.n_cases / wall:.1f} cases/s): "
                      f"{counts['done']} done, {counts['stopped']} stopped, {counts['invalid']} invalid; "
                      f"wrote {out}/metrics.parquet and {out}/report.html", markup=False)
