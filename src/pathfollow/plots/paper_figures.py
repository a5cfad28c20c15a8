"""The paper's Figures 5-12: three panels (a, b, c) for K_p = 0.02, 0.05, 0.1 side by side."""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator

from .style import PANEL_COLOURS, PATH_COLOUR, RC, figure

PANELS = "abc"
ERROR_LABELS = {
    "e_2": (r"$e_2 = q_2 - q_{2d}$ [m]", "Distance error $e_2 = q_2 - q_{{2d}}$"),
    "e_3": (r"$e_3 = q_3 - q_{3d}$ [m]", "Distance error $e_3 = q_3 - q_{{3d}}$"),
    "e_s": (r"$e_s = s - s_d$ [m]", "Curvilinear error $e_s = s - s_d$"),
}


def _panel_title(i: int, what: str, kp: float) -> str:
    return f"{PANELS[i]} – {what} for $K_p = {kp:g}$"


def trajectory_figure(cases, path_xyz, number: int, parametrisation: str):
    """Figure 5 / 9: end-effector trajectories (x, y, z) with the helix, one 3D panel per K_p.

    `cases`: list of (kp, columns dict); `path_xyz`: (n, 3) points of the desired path."""
    import matplotlib.pyplot as plt

    with plt.rc_context(RC):
        fig = figure(figsize=(13, 4.6))
        for i, (kp, c) in enumerate(cases):
            ax = fig.add_subplot(1, 3, i + 1, projection="3d")
            ax.plot(*np.asarray(path_xyz).T, color=PATH_COLOUR, lw=3.0, alpha=0.45, label="path $r(s_d(t))$, helix (42)")
            ax.plot(c["x"], c["y"], c["z"], color=PANEL_COLOURS[i], lw=1.1, label="end-effector $p(t)$")
            ax.scatter([c["x"][0]], [c["y"][0]], [c["z"][0]], color="k", s=14, label="start")
            ax.set_xlabel("$x$ [m]")
            ax.set_ylabel("$y$ [m]")
            ax.set_zlabel("$z$ [m]", labelpad=4)
            ax.set_box_aspect((1, 1, 1.2), zoom=0.86)
            for axis in (ax.xaxis, ax.yaxis):
                axis.set_major_locator(MaxNLocator(5))
            ax.tick_params(labelsize=8)
            ax.set_title(_panel_title(i, "trajectory", kp))
            if i == 0:
                ax.legend(loc="upper left", fontsize=8)
        fig.suptitle(f"Figure {number}: Trajectory of manipulator for {parametrisation} time parametrization")
        fig.subplots_adjust(left=0.0, right=0.96, bottom=0.02, top=0.88, wspace=0.12)
    return fig


def error_figure(cases, key: str, number: int, parametrisation: str):
    """Figures 6-8 / 10-12: one error against time, one panel per K_p, with a log-scale inset
    of |e| so the exponential decay exp(-K_p t) is visible to the end."""
    import matplotlib.pyplot as plt

    ylabel, caption = ERROR_LABELS[key]
    symbol = {"e_2": "$e_2$", "e_3": "$e_3$", "e_s": "$e_s$"}[key]
    with plt.rc_context(RC):
        fig = figure(figsize=(13, 3.8))
        for i, (kp, c) in enumerate(cases):
            ax = fig.add_subplot(1, 3, i + 1)
            ax.plot(c["t"], c[key], color=PANEL_COLOURS[i], lw=1.4)
            ax.axhline(0, color="k", lw=0.6)
            ax.set_xlabel("$t$ [s]")
            ax.set_ylabel(ylabel)
            ax.set_xlim(c["t"][0], c["t"][-1])
            ax.set_title(_panel_title(i, f"error {symbol}", kp))
            inset = ax.inset_axes([0.52, 0.45, 0.44, 0.4])
            inset.semilogy(c["t"], np.maximum(np.abs(c[key]), 1e-16), color=PANEL_COLOURS[i], lw=1.0)
            inset.set_title(f"|{symbol}| [m], log", fontsize=8)
            inset.tick_params(labelsize=7)
            inset.set_xlim(c["t"][0], c["t"][-1])
        fig.suptitle(f"Figure {number}: {caption} for {parametrisation} time parametrization")
        fig.tight_layout()
    return fig
