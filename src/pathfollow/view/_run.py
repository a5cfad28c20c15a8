"""The view of a run: from the built scenario and its columns (`pathfollow run`), or from the files
a run wrote (`pathfollow view OUT_DIR`: scenario.toml, trajectory.csv, summary.json)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._page import write_view
from ._scene import scene

#: what `pathfollow view` reads from a run's folder
RUN_FILES = ("trajectory.csv", "scenario.toml", "summary.json")


class ViewError(ValueError):
    """A folder that holds no run to view: one line naming it and the missing file."""


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """trajectory.csv as one array per column. A line that is not numbers is a ValueError naming
    the file and the line, never the line's text."""
    with open(path, encoding="utf-8") as f:
        names = f.readline().strip().split(",")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except UnicodeDecodeError as err:
        raise ValueError(f"{Path(path).name}: not UTF-8 text (byte {err.start})") from None
    except ValueError:  # numpy's message quotes the text it could not convert
        raise ValueError(f"{Path(path).name}: line {_bad_line(path, len(names))}: not {len(names)} comma-separated "
                         "numbers") from None
    return {name: data[:, i] for i, name in enumerate(names)}


def _bad_line(path: Path, width: int) -> int:
    """The number of the first line after the header that is not `width` numbers (blank lines pass)."""
    number = 0
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, start=1):
            if number == 1 or not line.strip():
                continue
            try:
                if len([float(x) for x in line.split(",")]) != width:
                    return number
            except ValueError:
                return number
    return number


def run_scene(arm, frame, columns: dict, robot, name: str, status: str, reason: str | None) -> dict:
    """The scene of one run (`scene`), titled by the scenario's name and the arm."""
    return scene(arm, frame, columns, robot=robot, title=f"{name}: {robot.model}, {arm.n_joints} joints", status=status,
                 reason=reason)


def scene_of_folder(out: Path) -> dict:
    """The scene of the run whose files are in `out` (the arm and the path rebuilt from its
    scenario.toml); a ViewError where a file is missing or unreadable."""
    from ..scenario import ScenarioError, load_scenario, make_arm, make_frame

    out = Path(out)
    if not out.is_dir():
        raise ViewError(f"{out}: no such directory")
    missing = [f for f in RUN_FILES if not (out / f).is_file()]
    if missing:
        raise ViewError(f"{out}: no run here (missing {', '.join(missing)}; `pathfollow run SCENARIO --out {out}` writes them)")
    try:
        scenario, label = load_scenario(str(out / "scenario.toml"), [])
        arm = make_arm(scenario.robot, label=label)
        frame = make_frame(scenario.path, scenario.simulation, label)
    except ScenarioError as err:
        raise ViewError(str(err)) from None
    try:
        columns = read_csv(out / "trajectory.csv")
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise ViewError(f"{out}: cannot read the run's files ({err})") from None
    needed = ["t", "u_path", "q2", "q3", "x", "y", "z", *(f"theta{i}" for i in range(1, arm.n_joints + 1))]
    absent = [c for c in needed if c not in columns]
    if absent or len(columns.get("t", ())) == 0:
        raise ViewError(f"{out / 'trajectory.csv'}: no rows or no columns {', '.join(absent)}")
    return run_scene(arm, frame, columns, scenario.robot, summary.get("scenario") or scenario.name or out.name,
                     summary.get("status", "done"), summary.get("reason"))


def write_folder_view(out: Path) -> Path:
    """(Re)writes out/view.html from the run's files in `out`."""
    from ..io import staged

    page = scene_of_folder(out)
    with staged(out) as stage:
        write_view(stage / "view.html", page)
    return Path(out) / "view.html"
