"""`pathfollow sweep`: validate, run chunk by chunk with a progress bar, each finished chunk kept
in OUT/parts/ (so an interrupted sweep resumes), then write Parquet and the report."""

from __future__ import annotations

import json
import shlex
import time
from pathlib import Path

import numpy as np
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from typer import Exit

from ._interrupt import Interrupted, check


def sweep_command(source, out: Path, grid, samples, seed, overrides, save_trajectories, scheduler, chunk_size, tol,
                  resume, out_console, err_console, fail):
    from .._exit import EXIT_ENVIRONMENT
    from ..scenario import ScenarioError, load_scenario
    from ..sweep import GridError, parse_grid
    from ._out import out_problem

    if (problem := out_problem(out)) is not None:
        fail(problem)
    if not grid:
        fail("--grid: give at least one KEY=VALUES, e.g. --grid controller.kp=0.02:0.1:64")
    try:  # the scenario and the grid's syntax first: bad input there needs no JAX (a fraction of a second)
        load_scenario(source, list(overrides))
        for g in grid:
            parse_grid(g)
    except (GridError, ScenarioError) as err:
        fail(str(err))
    from ..sweep import Parts, ResumeError, SchedulerError, check_scheduler, connect, fingerprint, prepare
    from ._cache import exported_solves

    exported_solves()  # the active program cache: the template's build takes its programs from it
    try:
        if scheduler is not None:
            check_scheduler(scheduler)
        specs = [parse_grid(g) for g in grid]
        sweep = prepare(source, specs, overrides, samples, seed, chunk_size, tol)
    except (GridError, ScenarioError) as err:
        fail(str(err))
    mine, parts = fingerprint(sweep, save_trajectories), Parts(out)
    command = lambda: _resume_command(source, out, grid, samples, seed, overrides, save_trajectories, scheduler,  # noqa: E731
                                      chunk_size, tol)
    created = [p for p in (out, *out.parents) if not p.exists()]
    started = False
    try:
        if not _may_start(out, parts, mine, resume, sweep.n_cases, out_console, err_console, fail):
            return
        client = None if scheduler is None else connect(scheduler)  # before parts/ exists: nothing left if none answers
        try:
            parts.start(mine)
            started = True
            parts.check()
            _sweep(sweep, source, out, grid, samples, seed, overrides, save_trajectories, scheduler, client, parts,
                   mine, out_console, err_console)
        except Interrupted as err:
            note = (f"{parts.cases_done()} of {sweep.n_cases} cases done; resume with: {command()}" if parts.exists()
                    else "the sweep was written" if started else "nothing written")
            raise Interrupted(err.signum, note) from None
        finally:
            if client is not None:
                client.close()
    except ResumeError as err:  # the parts here are not this sweep's, or went: left as they are
        fail(str(err))
    except SchedulerError as err:
        note = _left_behind(out, parts, started, created, sweep.n_cases, command) if started else f"; {out} left as it was"
        fail(str(err) + note, EXIT_ENVIRONMENT)
    except Exit:
        raise
    except Exception as err:  # an internal failure (memory, ...): --out as it was, or resumable, and the line says which
        if started:
            err.args = (f"{err}{_left_behind(out, parts, started, created, sweep.n_cases, command)}",)
        raise


def _left_behind(out: Path, parts, started: bool, created: list[Path], n_cases: int, command) -> str:
    """After a failure: with no chunk finished, parts/ goes (and the folders made for --out), and
    the note says --out is as it was; with some, they stay and the note gives the command that
    resumes them."""
    try:
        done = parts.cases_done() if parts.exists() else 0
    except Exception:  # a manifest that cannot be read: leave it for the user
        return f"; {parts.path} left as it is"
    if done:
        return f"; {done} of {n_cases} cases kept in {parts.path}, resume with: {command()}"
    try:
        parts.remove()
        for p in created:
            p.rmdir()
    except OSError:
        pass
    return f"; {out} left as it was"


def _may_start(out: Path, parts, mine: dict, resume: bool, n_cases: int, out_console, err_console, fail) -> bool:
    """Whether to run: without --resume, not over an unfinished sweep; with it, the same sweep,
    and not again when it is finished (ResumeError or `fail` otherwise)."""
    from ..sweep import differences

    if parts.exists():
        if not resume:
            fail(f"--out {out}: holds an unfinished sweep ({parts.cases_done()} of {parts.manifest()['n_cases']} cases "
                 "done); add --resume to finish it, or choose another --out")
        return True
    if resume:
        finished = _finished(out)
        if finished is not None and not differences(finished, mine):
            out_console.print(f"nothing to resume: {out} holds this sweep, finished ({n_cases} cases)", markup=False)
            return False
        if finished is not None:
            fail(f"--resume: {out} holds another, finished sweep (different: {differences(finished, mine)})")
        err_console.print(f"--resume: no unfinished sweep in {out}; running all {n_cases} cases", markup=False)
    return True


def _sweep(sweep, source, out, grid, samples, seed, overrides, save_trajectories, scheduler, client, parts, mine,
           out_console, err_console):
    from ..io import TrajectoryWriter, staged, versions, write_json, write_parquet
    from ..scenario import resolve, to_toml
    from ..sweep import run_sweep
    from ..view import write_report

    start, before = time.perf_counter(), parts.cases_done()
    if before:
        err_console.print(f"resuming: {before} of {sweep.n_cases} cases done, {sweep.n_cases - before} left",
                          markup=False)
    columns = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[left]}"),
               TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TimeRemainingColumn()]
    with Progress(*columns, console=err_console) as progress:
        task = progress.add_task(f"sweep of {sweep.n_cases} cases", total=sweep.n_cases, completed=before,
                                 left=f"{sweep.n_cases - before} left", rate="compiling...")

        def on_chunk(done, total, first, numbers, metrics, kept, ts):
            check()
            rate = (done - before) / (time.perf_counter() - start)
            progress.update(task, completed=done, left=f"{total - done} left", rate=f"{rate:.1f} cases/s")

        from ._cache import exported_dir

        table = run_sweep(sweep, keep_trajectories=save_trajectories, scheduler=client, on_chunk=on_chunk,
                          parts=parts, exported=exported_dir())
    check()
    with staged(out) as stage:
        if save_trajectories:
            writer = TrajectoryWriter(stage / "trajectories.parquet")
            for i in parts.done():  # in case order, one chunk in memory at a time
                _, kept, ts = parts.read(i)
                first = i * sweep.chunk_size
                writer.append(np.arange(first, first + len(kept["e"])), ts, kept)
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
            "n_cases": sweep.n_cases, "chunk_size": sweep.chunk_size, "tol": sweep.tol,
            "scheduler": scheduler,
            "counts": counts, "resumed": before, "wall_s": wall, "cases_per_s": (sweep.n_cases - before) / wall,
            "fingerprint": mine, "versions": versions(),
        })
    parts.remove()
    out_console.print(f"{sweep.n_cases - before} cases in {wall:.1f} s ({(sweep.n_cases - before) / wall:.1f} cases/s"
                      + (f", {before} done before" if before else "")
                      + f"): {counts['done']} done, {counts['stopped']} stopped, {counts['invalid']} invalid; "
                      f"wrote {out}/metrics.parquet and {out}/report.html", markup=False)


def _finished(out: Path) -> dict | None:
    """The fingerprint of the finished sweep in `out` (sweep.json), if any; ResumeError for a
    sweep.json that is not a finished sweep's (not a JSON object with a fingerprint)."""
    from ..sweep import ResumeError

    path = out / "sweep.json"
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        data = None
    if not (isinstance(data, dict) and isinstance(data.get("fingerprint"), dict)):
        raise ResumeError(f"{path}: not a finished sweep's (a JSON object with its fingerprint); move it away or "
                          "choose another --out")
    return data["fingerprint"]


def _resume_command(source, out, grid, samples, seed, overrides, save_trajectories, scheduler, chunk_size, tol) -> str:
    """The command line that resumes this sweep."""
    words = ["pathfollow", "sweep", source, *(w for g in grid for w in ("--grid", g))]
    if samples is not None:
        words += ["--samples", str(samples), "--seed", str(seed)]
    words += [w for s in overrides for w in ("--set", s)]
    words += ["--save-trajectories"] if save_trajectories else []
    words += ["--scheduler", scheduler] if scheduler else []
    words += ["--chunk-size", str(chunk_size), "--tol", repr(tol), "--out", str(out), "--resume"]
    return shlex.join(words)
