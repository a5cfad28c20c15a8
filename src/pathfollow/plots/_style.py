"""One look for every figure, and saving as PNG and SVG. The matplotlib backend is the caller's
choice (the command line picks Agg; a notebook keeps its own)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

RC = {
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "legend.fontsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "savefig.bbox": "tight",
    "svg.fonttype": "none",
}
#: one colour per panel a, b, c (K_p = 0.02, 0.05, 0.1)
PANEL_COLOURS = ("#1b6ca8", "#c0392b", "#1e8449")
PATH_COLOUR = "0.45"


def figure(*args, **kwargs):
    with plt.rc_context(RC):
        return plt.figure(*args, **kwargs)


def save(fig, out_dir: Path, stem: str) -> list[Path]:
    """`stem`.png and `stem`.svg in out_dir; closes the figure."""
    paths = []
    with plt.rc_context(RC):
        for ext in ("png", "svg"):
            path = Path(out_dir) / f"{stem}.{ext}"
            fig.savefig(path, metadata={"Date": None} if ext == "svg" else None)
            paths.append(path)
    plt.close(fig)
    return paths
