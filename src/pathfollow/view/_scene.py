"""The data of a run's 3-D view, computed once when the page is written: the arm's meshes in its
body frames, every body's pose at up to `MAX_SAMPLES` samples of the run (vmapped JAX), the path,
its frame at the foot point, the end-effector's trace and the errors."""

from __future__ import annotations

import warnings
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from .._programs import mapped
from ..geometry import TRANSPORT_POINTS, RotationMinimizingFrame
from ..robots import RTR, DifferentialDrive, LinkMesh, TreeArm, file_meshes, rtr_meshes, stick_meshes, tool_meshes

#: a page shows at most this many samples of a run (first and last kept; 300 s at 0.1 s is 3001 rows)
MAX_SAMPLES = 1000
#: the path is drawn through this many points
PATH_POINTS = 600
#: a mobile base's floor grid has about this many lines along its longer side
FLOOR_LINES = 12


def sample_indices(rows: int, max_samples: int = MAX_SAMPLES) -> np.ndarray:
    """At most `max_samples` row indices, evenly spread, the first and the last row among them."""
    if rows <= max_samples:
        return np.arange(rows)
    return np.unique(np.round(np.linspace(0, rows - 1, max_samples)).astype(int))


def quaternions(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation matrices (..., 3, 3) (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    flat = R.reshape(-1, 3, 3)
    out = np.empty((len(flat), 4))
    for k, m in enumerate(flat):
        tr = np.trace(m)
        i = int(np.argmax([tr, m[0, 0], m[1, 1], m[2, 2]]))
        if i == 0:
            s = 2 * np.sqrt(1 + tr)
            q = [s / 4, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        elif i == 1:
            s = 2 * np.sqrt(1 + m[0, 0] - m[1, 1] - m[2, 2])
            q = [(m[2, 1] - m[1, 2]) / s, s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
        elif i == 2:
            s = 2 * np.sqrt(1 - m[0, 0] + m[1, 1] - m[2, 2])
            q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s]
        else:
            s = 2 * np.sqrt(1 - m[0, 0] - m[1, 1] + m[2, 2])
            q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4]
        out[k] = q if q[0] >= 0 else np.negative(q)
    return out.reshape(*R.shape[:-2], 4)


def arm_meshes(arm, robot=None, theta=None) -> list[LinkMesh]:
    """How `arm` looks: the geometry of its file where it has one (`arm.source`, resolved where
    the arm was read; `robot`, the scenario's [robot] section, is not needed for it), the RTR's
    capsules (its column spanning the heights `theta`'s θ2 visits), capsules between the bodies
    of a tree arm without geometry, and a ball at the tool point of any other arm (its one body,
    `AbstractArm.body_poses`)."""
    if isinstance(arm, RTR):
        heights = np.asarray(theta)[:, 1] if theta is not None else np.zeros(1)
        reach = float(arm.l2 + arm.l3)
        return rtr_meshes(arm, (min(0.0, float(heights.min())) - 0.3 * reach, float(heights.max()) + 0.3 * reach))
    if isinstance(arm, DifferentialDrive):  # a mobile base: sticks between the bodies of its tree, base and wheels too
        return stick_meshes(arm.tree)
    if arm.source is not None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a missing mesh was reported when the arm was read
            meshes = file_meshes(Path(arm.source.file), arm, locked=dict(arm.source.locked))
        if meshes:
            return meshes
    return stick_meshes(arm) if isinstance(arm, TreeArm) else tool_meshes()


def _padded(a: np.ndarray, size: int) -> np.ndarray:
    """`a` with its last row repeated up to `size` rows: one compiled shape whatever the run's
    length, so that the persistent compilation cache serves the next run."""
    a = np.asarray(a)
    return np.concatenate([a, np.repeat(a[-1:], max(size - len(a), 0), axis=0)])


def _poses(arm, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    R, p = mapped(arm, "body_poses", jnp.asarray(_padded(theta, MAX_SAMPLES)))
    return np.asarray(R)[: len(theta)], np.asarray(p)[: len(theta)]


def transported_normals(frame: RotationMinimizingFrame, u: np.ndarray, points: int = TRANSPORT_POINTS) -> np.ndarray:
    """N1 of a rotation-minimizing frame at the curve parameters `u`: the frame's own transport
    (`RotationMinimizingFrame.states_along`, the double reflection method)."""
    return frame.states_along(u, points)


def _frames(frame, u: np.ndarray) -> dict[str, np.ndarray]:
    """r, T, N1, N2 at the curve parameters `u` (`AbstractPathFrame.along`: a transported frame's
    N1 carried by the frame itself)."""
    point = frame.along(_padded(u, MAX_SAMPLES))
    return {k: np.asarray(getattr(point, k))[: len(u)] for k in ("r", "T", "N1", "N2")}


def _path_points(curve, u_visited: np.ndarray) -> np.ndarray:
    """The path through `PATH_POINTS` points: a bounded path whole, an unbounded one over the
    curve parameters the run visited."""
    domain = curve.domain()
    lo, hi = (float(domain[0]), float(domain[1])) if domain is not None else (float(np.min(u_visited)), float(np.max(u_visited)))
    if hi <= lo:
        hi = lo + 1e-9
    return np.asarray(mapped(curve, "position", jnp.linspace(lo, hi, PATH_POINTS)))


def nice_step(span: float, lines: int = FLOOR_LINES) -> float:
    """The grid spacing 1, 2 or 5 x 10^k [m] that puts about `lines` lines across `span` [m]."""
    raw = max(float(span), 1e-9) / lines
    power = 10.0 ** np.floor(np.log10(raw))
    return float(next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= raw))


def floor_grid(xy: np.ndarray, margin: float) -> dict:
    """The floor a mobile base drives on (z = 0): grid lines at multiples of `nice_step` over the
    box of the points `xy` (k, 2) widened by `margin` [m]; its `step`, `x` and `y` (the lines'
    positions along each axis), `lo`, `hi` (the box's corners, on the grid)."""
    xy = np.asarray(xy, dtype=float)
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    lo, hi = xy.min(0) - margin, xy.max(0) + margin
    step = nice_step(float(np.max(hi - lo)))
    lo, hi = np.floor(lo / step) * step, np.ceil(hi / step) * step
    lines = [lo[a] + step * np.arange(int(round((hi[a] - lo[a]) / step)) + 1) for a in range(2)]
    return {"step": step, "x": lines[0], "y": lines[1], "lo": lo, "hi": hi}


def scene(arm, frame, columns: dict[str, np.ndarray], *, robot=None, title: str = "", status: str = "done",
          reason: str | None = None, max_samples: int = MAX_SAMPLES) -> dict:
    """The view's data (plain arrays; `page` rounds and writes them): `t` at the samples, each
    mesh with the body it moves with, `position` (k, bodies, 3) and `rotation` (k, bodies, 4, w
    first) of every body, the path, the frame (r, T, N1, N2) at the foot point, the
    end-effector's trace with its distance to the path |(q2, q3)|, and the errors; for a mobile
    base (`x_base` ...) also `floor` (`floor_grid` under the base's and the tool's traces and the
    path, z = 0) and `base_trace` (x, y, 0 of the base frame at the samples); None for a fixed arm."""
    rows = len(columns["t"])
    n = arm.n_joints
    base = ["x_base", "y_base", "phi_base"] if arm.n_coordinates > n else []  # a mobile base's pose, ahead of q's joints
    shown = ["t", "x", "y", "z", "u_path", *base, *(f"theta{i}" for i in range(1, n + 1))]
    finite = np.flatnonzero(np.all([np.isfinite(np.asarray(columns[k], dtype=float)) for k in shown], axis=0))
    if len(finite) == 0:
        raise ValueError("the run has no row with finite joint positions to show")
    idx = finite[sample_indices(len(finite), max_samples)]  # a failed solve's non-finite rows left out
    theta = np.stack([np.asarray(columns[k], dtype=float)[idx] for k in (*base, *(f"theta{i}" for i in range(1, n + 1)))], 1)
    R, p = _poses(arm, theta)
    meshes = arm_meshes(arm, robot, theta)
    col = {k: np.asarray(v, dtype=float)[idx] for k, v in columns.items()}
    frames = _frames(frame, col["u_path"])
    return {
        "title": title,
        "status": status,
        "reason": reason,
        "frame_name": frame.name,
        "t": col["t"],
        "rows": rows,
        "meshes": meshes,
        "position": p,
        "rotation": quaternions(R),
        "path": _path_points(frame.curve, np.asarray(columns["u_path"], dtype=float)),
        "frame": frames,
        "trace": np.stack([col["x"], col["y"], col["z"]], 1),
        "distance": np.hypot(col["q2"], col["q3"]),
        "errors": {k: col[k] for k in ("e_s", "e_2", "e_3")},
        **_floor(arm, col, base),
    }


def _floor(arm, col: dict, base: list[str]) -> dict:
    """`floor` and `base_trace` of a mobile base's scene (the module's `scene`); None otherwise."""
    if not base:
        return {"floor": None, "base_trace": None}
    trace = np.stack([col["x_base"], col["y_base"], np.zeros_like(col["x_base"])], 1)
    xy = np.concatenate([trace[:, :2], np.stack([col["x"], col["y"]], 1)])
    return {"floor": floor_grid(xy, margin=max(2.0 * float(arm.track), 0.5)), "base_trace": trace}
