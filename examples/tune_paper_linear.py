"""Tune K_p (per path axis) and K_d (per joint) of `paper-linear` for the shortest time to
|e_j| < 1 mm on every axis, under the torque peaks of the paper's K_p = 0.1 case (rounded up at
the sixth digit), by the gradient through the simulation, against the best of two 1000-case
sweeps over the same bounds (6-D random draws, and a 40 x 25 grid of one K_p and one K_d, the
paper's way). The tuner runs twice: from the paper's gains (K_p = 0.05, K_d = 50), and from the
grid's best case. Every tuned result is re-run by the ordinary solver (`pathfollow run`'s). Writes
out/tune-example/ (from-paper/ and from-grid/ with the tuner's files, sweep-random.parquet,
sweep-grid.parquet, comparison.md) and prints the comparison.

    python examples/tune_paper_linear.py [--iterations 100]
"""

import argparse
import time
from pathlib import Path

import matplotlib
import numpy as np

from pathfollow import tune
from pathfollow.io import time_to_tolerance, write_parquet
from pathfollow.scenario import build, load_scenario
from pathfollow.sweep import GridSpec, run_sweep
from pathfollow.tuning import write_tune

matplotlib.use("Agg")
KP, KD = (0.02, 1.0), (5.0, 500.0)
PARAMS = [f"controller.kp[{i}]={KP[0]}:{KP[1]}" for i in range(3)] + [f"controller.kd[{i}]={KD[0]}:{KD[1]}" for i in range(3)]
TOL = 1e-3


def run_of(overrides):
    """The ordinary run (`pathfollow run`): time to |e_j| < TOL on every axis, peak |u_i|."""
    built = build(*load_scenario("paper-linear", overrides))
    r = built.simulate()
    t_tol = [time_to_tolerance(r.t, r.signals.e[:, j], TOL) for j in range(3)]
    return (np.inf if None in t_tol else max(t_tol)), np.max(np.abs(r.signals.torque), axis=0)


def round_up(x, digits=6):
    """x rounded up at its `digits`-th significant digit."""
    step = 10.0 ** (np.floor(np.log10(x)) - digits + 1)
    return float(f"{np.ceil(x / step) * step:.{digits}g}")


def best_of(table, limits):
    """The sweep's best case: done, peak |u_i| <= limit_i, the smallest max_j t_tol_e_j."""
    t = np.nanmax(np.stack([table[f"t_tol_{e}"] for e in ("e_s", "e_2", "e_3")]), axis=0)
    t = np.where(np.any(np.isnan(np.stack([table[f"t_tol_{e}"] for e in ("e_s", "e_2", "e_3")])), axis=0), np.inf, t)
    ok = (table["status"] == "done") & np.all(np.stack([table[f"peak_u{i + 1}"] <= limits[i] for i in range(3)]), axis=0)
    i = int(np.argmin(np.where(ok, t, np.inf)))
    return i, float(t[i]), int(ok.sum())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--out", type=Path, default=Path("out/tune-example"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    t_paper, peaks = run_of(["controller.kp=0.1"])  # the paper's K_p = 0.1, K_d = 50: its torque peaks are the limits
    limits = [round_up(p) for p in peaks]
    sweeps = {}
    random_specs = [GridSpec(p.split("=")[0], lo=float(p.split("=")[1].split(":")[0]),
                             hi=float(p.split("=")[1].split(":")[1]), n=2) for p in PARAMS]
    grid_specs = [GridSpec("controller.kp", values=tuple(np.geomspace(*KP, 40))),
                  GridSpec("controller.kd", values=tuple(np.geomspace(*KD, 25)))]
    for name, specs, samples in (("random", random_specs, 1000), ("grid", grid_specs, None)):
        start = time.perf_counter()
        table = run_sweep("paper-linear", specs, samples=samples, tol=TOL)
        wall = time.perf_counter() - start
        write_parquet(args.out / f"sweep-{name}.parquet", table)
        i, t_best, n_ok = best_of(table, limits)
        print(f"sweep {name}: best {t_best:.1f} s ({n_ok} cases within the limits), {wall:.0f} s")
        sweeps[name] = (table, i, t_best, n_ok, wall)
    table, i = sweeps["grid"][:2]
    tuned = {}
    for name, start_sets in (("from-paper", []), ("from-grid", [f"controller.kp={float(table['controller.kp'][i])!r}",
                                                                f"controller.kd={float(table['controller.kd'][i])!r}"])):
        start = time.perf_counter()
        result = tune("paper-linear", PARAMS, f"time-to {TOL}", overrides=start_sets, max_torque=limits,
                      iterations=args.iterations,
                      on_iteration=lambda row: print(f"{row['iteration']:4d} time-to {row['objective']:.4f} s "
                                                     f"t_tol {row['t_tol']:.1f} s |grad| {row['grad_norm']:.3g}"))
        wall = time.perf_counter() - start
        write_tune(args.out / name, result)
        t_run, peaks_run = run_of([f"{k}={v!r}" for k, v in _as_sets(result.values).items()])
        tuned[name] = (result, wall, t_run, peaks_run)

    lines = ["| method | cases / iterates | wall [s] | time to all \\|e_j\\| < 1 mm [s] | gains |", "|---|---|---|---|---|",
             f"| paper, K_p = 0.1, K_d = 50 | 1 | - | {t_paper:.1f} | the limits' source |"]
    for name, (result, wall, t_run, _) in tuned.items():
        what = "from the paper's K_p = 0.05, K_d = 50" if name == "from-paper" else "from the grid's best case"
        lines.append(f"| `pathfollow tune` {what} | {len(result.history['iteration'])} | {wall:.0f} | {t_run:.1f} | "
                     + ", ".join(f"{k[11:]} = {v:.4g}" for k, v in result.values.items()) + " |")
    for name, (table, i, t_best, n_ok, wall) in sweeps.items():
        keys = [k for k in table if k.startswith("controller.")]
        what = "1000 random draws in the 6-D box" if name == "random" else "40 x 25 grid of one K_p, one K_d (log)"
        lines.append(f"| sweep: {what} ({n_ok} within the limits) | {len(table['case'])} | {wall:.0f} | {t_best:.1f} | "
                     + ", ".join(f"{k[11:]} = {table[k][i]:.4g}" for k in keys) + " |")
    lim = ", ".join(f"{p:.6g}" for p in limits)
    text = "\n".join(lines) + f"\n\nTorque limits (the K_p = 0.1 case's peaks, rounded up): {lim}.\n" + "".join(
        f"Peaks of the tuned gains ({name}): {', '.join(f'{p:.6g}' for p in t[3])}.\n" for name, t in tuned.items())
    (args.out / "comparison.md").write_text(text, encoding="utf-8")
    print(text)


def _as_sets(values):
    """--set items for per-axis keys: controller.kp = [..], controller.kd = [..]."""
    out = {}
    for name in ("kp", "kd"):
        out[f"controller.{name}"] = [values[f"controller.{name}[{i}]"] for i in range(3)]
    return out


if __name__ == "__main__":
    main()
