"""report.html of a sweep: a metric against the swept keys - a scatter for one key, a heatmap for
two on a full grid (a scatter coloured by the metric otherwise), parallel coordinates for more -
with the stopped and invalid cases marked, and the command line that reruns a clicked case."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import numpy as np

from ._page import fill

#: the metrics the report offers, in the order of metrics.parquet (those present)
METRIC_PREFIXES = ("final_e_", "peak_e_", "t_tol_e_", "peak_u", "t_final", "num_steps", "num_rejected_steps")
DEFAULT_METRIC = "final_e_2"


def report_kind(keys: list[str], table: dict) -> str:
    """"scatter" (one key), "heatmap" (two keys whose cases are their full grid, each pair once),
    "scatter2" (two keys otherwise: a scatter coloured by the metric), "parcoords" (three or more)."""
    if len(keys) == 1:
        return "scatter"
    if len(keys) == 2:
        a, b = (np.asarray(table[k], dtype=float) for k in keys)
        pairs = set(zip(a.tolist(), b.tolist()))
        full = len(pairs) == len(a) == len(np.unique(a)) * len(np.unique(b))
        return "heatmap" if full else "scatter2"
    return "parcoords"


def rerun_commands(source: str, overrides: list[str], scenario, keys: list[str], table: dict) -> list[str]:
    """`pathfollow run SOURCE --set ... --out out/case-N` for every case: the sweep's own --set
    items, then the case's swept numbers by their leaves' names (`scenario.number_items`: the whole
    leaf where a key named one entry of it, `scenario.case_items`)."""
    from ..scenario import case_items

    out = []
    for i, case in enumerate(np.asarray(table["case"]).tolist()):
        items = list(overrides) + case_items(scenario, {k: float(table[k][i]) for k in keys}, compact=True)
        sets = " ".join(f"--set {shlex.quote(item)}" for item in items)
        out.append(f"pathfollow run {shlex.quote(source)} {sets} --out out/case-{case}")
    return out


def _column(values) -> list:
    a = np.asarray(values, dtype=float)
    return [float(f"{x:.8g}") if np.isfinite(x) else None for x in a.tolist()]


def report_data(table: dict, keys: list[str], commands: list[str], title: str) -> dict:
    """The JSON blob of report.html."""
    metrics = [c for c in table if c.startswith(METRIC_PREFIXES) and c not in keys]
    return {
        "title": title,
        "kind": report_kind(keys, table),
        "keys": keys,
        "metrics": metrics,
        "metric": DEFAULT_METRIC if DEFAULT_METRIC in metrics else metrics[0],
        "case": np.asarray(table["case"]).tolist(),
        "values": {k: _column(table[k]) for k in keys},
        "columns": {m: _column(table[m]) for m in metrics},
        "status": [str(s) for s in table["status"]],
        "reason": [str(s) for s in table["reason"]],
        "commands": commands,
    }


def report_html(data: dict) -> str:
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return fill("report.html", data["title"], blob)


def write_report(path: Path, table: dict, keys: list[str], source: str, overrides: list[str], scenario,
                 title: str = "") -> Path:
    """Writes report.html of a sweep (its metrics `table`, one row per case) to `path`."""
    commands = rerun_commands(source, overrides, scenario, keys, table)
    data = report_data(table, keys, commands, title or f"sweep of {source}: {len(commands)} cases")
    Path(path).write_text(report_html(data), encoding="utf-8")
    return Path(path)
