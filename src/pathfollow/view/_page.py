"""view.html: one self-contained page per run - the scene's data as one JSON blob, plotly.js (from the
installed plotly package) inlined gzip-compressed, a little JS that moves the arm on the time
slider. No server, no network."""

from __future__ import annotations

import base64
import functools
import gzip
import html
import json
import math
import os
from importlib import resources
from pathlib import Path

import numpy as np

#: link colours, in the order of the arm's bodies (the base first)
COLOURS = ("#9e9e9e", "#c9cfd6", "#e8a33d", "#6b9bd1", "#e8a33d", "#6b9bd1", "#e8a33d", "#6b9bd1", "#e8a33d", "#6b9bd1")


@functools.lru_cache(maxsize=1)
def plotly_gz() -> str:
    """plotly.js of the installed plotly package, gzip-compressed, base64 (the page inflates it
    with the browser's DecompressionStream: 1.96 MB for the 4.8 MB of plotly.js 3). Kept in the
    user's cache directory by plotly's version (compressing takes ~0.4 s); PATHFOLLOW_NO_CACHE=1
    turns that off."""
    import platformdirs
    import plotly
    from plotly.offline import get_plotlyjs

    cache = Path(platformdirs.user_cache_dir("pathfollow")) / f"plotly-{plotly.__version__}.js.gz.b64"
    use_cache = not os.environ.get("PATHFOLLOW_NO_CACHE")
    if use_cache and cache.is_file():
        return cache.read_text(encoding="ascii")
    text = base64.b64encode(gzip.compress(get_plotlyjs().encode("utf-8"), compresslevel=9, mtime=0)).decode("ascii")
    if use_cache:
        try:
            cache.parent.mkdir(parents=True, exist_ok=True)
            partial = cache.with_suffix(f".{os.getpid()}.tmp")
            partial.write_text(text, encoding="ascii")
            os.replace(partial, cache)
        except OSError:
            pass  # an unwritable cache is no reason to fail
    return text


def template(name: str) -> str:
    return (resources.files("pathfollow.view") / name).read_text(encoding="utf-8")


def fill(name: str, title: str, data: str) -> str:
    """The page template `name` with its title, its data (JSON text) and plotly.js (`plotly_gz`)
    with its loader (page-data.html, shared by the pages)."""
    shared = template("page-data.html").replace("__PLOTLY_GZ__", plotly_gz()).replace("__DATA__", data)
    return template(name).replace("__TITLE__", html.escape(title)).replace("__PAGE_DATA__", shared)


def _rounded(a, decimals: int):
    """Nested lists of `a` rounded to `decimals` places; non-finite numbers as null."""
    a = np.round(np.asarray(a, dtype=float), decimals)
    return np.where(np.isfinite(a), a, None).tolist() if not np.all(np.isfinite(a)) else a.tolist()


def _significant(a, digits: int = 5):
    return [float(f"{x:.{digits}g}") if math.isfinite(x) else None for x in np.asarray(a, dtype=float).ravel()]


def _matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions (w, x, y, z) (..., 4) -> (..., 3, 3)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def _bounds(scene: dict) -> tuple[np.ndarray, np.ndarray]:
    """The box the scene stays in at every sample (fixed axes: the view does not rescale as the arm
    moves): the path, the trace, the fixed meshes and each body's meshes around its positions."""
    p, q = np.asarray(scene["position"]), np.asarray(scene["rotation"])
    points = [np.asarray(scene["path"]), np.asarray(scene["trace"])]
    floor = scene.get("floor")
    if floor is not None:  # a mobile base's floor grid, z = 0
        points.append(np.array([[*floor["lo"], 0.0], [*floor["hi"], 0.0]]))
    for m in scene["meshes"]:
        v = np.asarray(m.vertices)
        if m.body < 0:
            points.append(v)
            continue
        lo, hi = v.min(0), v.max(0)  # the mesh's box, its 8 corners at every sample
        corners = np.array([[(lo, hi)[i >> k & 1][k] for k in range(3)] for i in range(8)])
        points.append((np.einsum("sij,cj->sci", _matrices(q[:, m.body]), corners) + p[:, m.body, None]).reshape(-1, 3))
    every = np.concatenate(points)
    every = every[np.all(np.isfinite(every), axis=1)]
    lo, hi = every.min(0), every.max(0)
    pad = 0.05 * float(np.max(hi - lo) or 1.0)
    return lo - pad, hi + pad


def _window(scene: dict) -> float:
    """Half the side of the box that follows the end effector (the arm's size: the median over the
    samples of the farthest body but the first from the tool point, times 1.2)."""
    p, tool = np.asarray(scene["position"]), np.asarray(scene["trace"])
    bodies = p[:, 1:] if p.shape[1] > 1 else p
    far = np.nanmax(np.linalg.norm(bodies - tool[:, None], axis=-1), axis=1)
    return float(1.2 * max(np.nanmedian(far), 1e-3))


def page_data(scene: dict) -> dict:
    """The JSON blob of the page: positions to 1 µm, quaternions to 1e-6, mesh vertices to 10 µm,
    errors to 6 significant digits; the scene's fixed box (`bounds`) and the box that follows the
    end effector (half side `window`), followed from the start where the scene is over 6 windows."""
    path, trace = np.asarray(scene["path"]), np.asarray(scene["trace"])
    extent = np.sort(np.ptp(np.concatenate([path, trace]), axis=0))
    lo, hi = _bounds(scene)
    window = _window(scene)
    f = scene["frame"]
    reason = scene.get("reason")
    status_line = scene["status"] if not reason else f"{scene['status']}: {reason}"
    return {
        "title": scene["title"],
        "status_line": f"{status_line}; {len(scene['t'])} of {scene['rows']} rows shown",
        "frame_name": scene["frame_name"],
        "t": _rounded(scene["t"], 6),
        "position": _rounded(scene["position"], 6),
        "rotation": _rounded(scene["rotation"], 6),
        "meshes": [{"name": m.name, "body": m.body, "colour": COLOURS[(m.body + 1) % len(COLOURS)],
                    "vertices": _rounded(m.vertices, 5), "faces": np.asarray(m.faces, dtype=int).tolist()}
                   for m in scene["meshes"]],
        "path": _rounded(path, 5),
        "frame": _rounded(np.stack([f["r"], f["T"], f["N1"], f["N2"]], 1), 5),
        "axis_length": float(max(0.12 * extent[1], 0.03 * extent[2], 0.1 * window, 1e-3)),
        "bounds": _rounded(np.stack([lo, hi]), 4),
        "window": round(window, 4),
        "follow": bool(float(np.max(hi - lo)) > 6 * window),
        "trace": _rounded(trace, 6),
        "distance": _significant(scene["distance"], 4),
        "errors": {k: _significant(v, 6) for k, v in scene["errors"].items()},
        "floor": None if scene.get("floor") is None else {
            "step": scene["floor"]["step"], "x": _rounded(scene["floor"]["x"], 6), "y": _rounded(scene["floor"]["y"], 6),
            "lo": _rounded(scene["floor"]["lo"], 6), "hi": _rounded(scene["floor"]["hi"], 6)},
        "base_trace": None if scene.get("base_trace") is None else _rounded(scene["base_trace"], 6),
    }


def view_html(scene: dict) -> str:
    """The page of a scene (`scene`)."""
    data = json.dumps(page_data(scene), separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return fill("view.html", scene["title"] or "pathfollow", data)


def write_view(path: Path, scene: dict) -> Path:
    """Writes the page of `scene` to `path` (a staging folder's file: see `io.staged`)."""
    Path(path).write_text(view_html(scene), encoding="utf-8")
    return Path(path)
