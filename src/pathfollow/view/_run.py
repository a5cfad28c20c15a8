"""The view of a run: from the built scenario and its columns (`pathfollow run`), or from the files
a run wrote (`pathfollow view OUT_DIR`: scenario.toml, trajectory.csv, summary.json)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from .._limits import MAX_RUN_FILE_BYTES, MAX_VIEW_VALUE, read_limited
from ._folder import ViewError, check_folder
from ._page import write_view
from ._scene import scene


def read_csv(path: Path, limit: int = MAX_RUN_FILE_BYTES) -> dict[str, np.ndarray]:
    """trajectory.csv as one array per column (a regular file of at most `limit` bytes). A file that
    is not, a line that is not numbers or rows that do not match the header are a ValueError naming
    the file and the line, never the line's text."""
    try:
        text = read_limited(path, limit, "MAX_RUN_FILE_BYTES").decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{Path(path).name}: not UTF-8 text (byte {err.start})") from None
    header, _, body = text.partition("\n")
    names = header.strip().split(",")
    if not body.strip():
        return {name: np.empty(0) for name in names}
    try:
        data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
    except ValueError:  # numpy's message quotes the text it could not convert
        data = None
    if data is None or data.shape[1] != len(names):
        raise ValueError(f"{Path(path).name}: line {_bad_line(text, len(names))}: not {len(names)} comma-separated "
                         "numbers, as its header names") from None
    return {name: data[:, i] for i, name in enumerate(names)}


def _bad_line(text: str, width: int) -> int:
    """The number of the first line after the header that is not `width` numbers (blank lines pass)."""
    number = 0
    for number, line in enumerate(text.splitlines(), start=1):
        if number == 1 or not line.strip():
            continue
        try:
            if len([float(x) for x in line.split(",")]) != width:
                return number
        except ValueError:
            return number
    return number


def _shown_rows(columns: dict, needed: list[str]) -> dict:
    """The rows whose needed values are finite and within +-MAX_VIEW_VALUE (a failed solve's or a
    damaged file's others left out)."""
    ok = np.all([np.isfinite(columns[c]) & (np.abs(columns[c]) <= MAX_VIEW_VALUE) for c in needed], axis=0)
    return {k: v[ok] for k, v in columns.items()}


def _summary_fields(path: Path) -> tuple[str | None, str, str | None]:
    """(scenario, status, reason) of a run's summary.json: a JSON object whose fields, where given,
    are strings (ValueError otherwise)."""
    summary = json.loads(read_limited(path, MAX_RUN_FILE_BYTES, "MAX_RUN_FILE_BYTES").decode("utf-8"))
    if not isinstance(summary, dict):
        raise ValueError(f"not a JSON object (a {type(summary).__name__})")
    for key in ("scenario", "status", "reason"):
        if summary.get(key) is not None and not isinstance(summary[key], str):
            raise ValueError(f"{key} must be a string, got {summary[key]!r}")
    return summary.get("scenario"), summary.get("status") or "done", summary.get("reason")


def run_scene(arm, frame, columns: dict, robot, name: str, status: str, reason: str | None) -> dict:
    """The scene of one run (`scene`), titled by the scenario's name and the arm."""
    return scene(arm, frame, columns, robot=robot, title=f"{name}: {robot.model}, {arm.n_joints} joints", status=status,
                 reason=reason)


def scene_of_folder(out: Path) -> dict:
    """The scene of the run whose files are in `out` (the arm and the path rebuilt from its
    scenario.toml); a ViewError where a file is missing or unreadable."""
    from ..scenario import ScenarioError, load_scenario, make_arm, make_frame

    out = check_folder(out)
    try:
        scenario, label = load_scenario(str(out / "scenario.toml"), [])
        arm = make_arm(scenario.robot, label=label)
        frame = make_frame(scenario.path, scenario.simulation, label)
    except ScenarioError as err:
        raise ViewError(str(err)) from None
    def read(name, how):
        try:
            return how(out / name)
        except (OSError, ValueError) as err:  # UnicodeDecodeError and read_limited's refusals are ValueErrors
            raise ViewError(f"{out / name}: cannot read the run's file ({' '.join(str(err).split())})") from None

    columns = read("trajectory.csv", read_csv)
    title, status, reason = read("summary.json", _summary_fields)
    needed = ["t", "u_path", "q2", "q3", "x", "y", "z", "e_s", "e_2", "e_3",
              *(f"theta{i}" for i in range(1, arm.n_joints + 1)),
              *(("x_base", "y_base", "phi_base") if arm.n_coordinates > arm.n_joints else ())]
    absent = [c for c in needed if c not in columns]
    if absent or len(columns.get("t", ())) == 0:
        raise ViewError(f"{out / 'trajectory.csv'}: no rows or no columns {', '.join(absent)}")
    columns = _shown_rows(columns, needed)
    if len(columns["t"]) == 0:
        raise ViewError(f"{out / 'trajectory.csv'}: no row whose values ({', '.join(needed)}) are finite and within "
                        f"+-{MAX_VIEW_VALUE:g} (MAX_VIEW_VALUE)")
    return run_scene(arm, frame, columns, scenario.robot, title or scenario.name or out.name, status, reason)


def write_folder_view(out: Path) -> Path:
    """(Re)writes out/view.html from the run's files in `out`."""
    from ..io import staged

    target = Path(out) / "view.html"
    if target.exists() and not target.is_file():
        raise ViewError(f"{target}: exists and is not a file; move it away")
    page = scene_of_folder(out)
    with staged(out) as stage:
        write_view(stage / "view.html", page)
    return Path(out) / "view.html"
