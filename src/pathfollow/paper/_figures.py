"""The paper's Figures 5-12 - three panels (a, b, c) for K_p = 0.02, 0.05, 0.1 side by side - and the
two figures past it: the singularity of the paper's form on the path, the erratum in (41)."""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator

from ..plots import PANEL_COLOURS, PATH_COLOUR, RC, figure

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

PAPER, CONSISTENT = "#c0392b", "#1b6ca8"


def singularity_figure(paper, consistent, q2_switch: float):
    """q2(t) and |det P|, det Pbar for a motion that crosses the path: the paper's form stops
    (or must switch) at q2 = 0, the consistent form passes through and converges."""
    import matplotlib.pyplot as plt

    with plt.rc_context(RC):
        fig = figure(figsize=(12, 4.2))
        ax = fig.add_subplot(1, 2, 1)
        ax.plot(consistent["t"], consistent["q2"], color=CONSISTENT, lw=1.6, label="consistent form ($\\bar P$)")
        ax.plot(paper["t"], paper["q2"], "--", color=PAPER, lw=1.6, label="paper's form (29)-(32)")
        ax.plot([paper["t"][-1]], [paper["q2"][-1]], "x", color=PAPER, ms=9, mew=2,
                label=f"paper's form stops: $|q_2| < {q2_switch:g}$ m")
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("$q_2$ [m]")
        ax.set_title("a – $q_2(t)$: the end-effector crosses the path")
        ax.legend()
        ax = fig.add_subplot(1, 2, 2)
        ax.semilogy(consistent["t"], np.abs(consistent["det_P"]), ":", color=PAPER, lw=1.4,
                    label="$|\\det P| = 1/(\\kappa |q_2|)$ along that motion")
        ax.semilogy(paper["t"], np.abs(paper["det_P"]), color=PAPER, lw=1.6, label="$|\\det P|$, paper's form")
        ax.semilogy(consistent["t"], np.abs(consistent["det_Pbar"]), color=CONSISTENT, lw=1.6,
                    label="$\\det \\bar P = 1/(1 - \\kappa q_2)$")
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("determinant [1/m for P, 1 for $\\bar P$]")
        ax.set_title("b – the paper's P is singular on the path, $\\bar P$ is not")
        ax.legend()
        fig.suptitle("Crossing the path: the paper's form must stop at $q_2 = 0$, the consistent form converges")
        fig.tight_layout()
    return fig


def erratum_figure(matched, mismatched):
    """Tracking errors and torques of the physical RTR when the controller's model is the physical
    one (matched) or the printed (41) (mismatched)."""
    import matplotlib.pyplot as plt

    with plt.rc_context(RC):
        fig = figure(figsize=(13, 7))
        for j, (k, label) in enumerate((("e_s", "$e_s$ [m]"), ("e_2", "$e_2$ [m]"), ("e_3", "$e_3$ [m]"))):
            ax = fig.add_subplot(2, 3, j + 1)
            ax.semilogy(matched["t"], np.maximum(np.abs(matched[k]), 1e-16), color=CONSISTENT, lw=1.3,
                        label="model = plant (physical)")
            ax.semilogy(mismatched["t"], np.maximum(np.abs(mismatched[k]), 1e-16), color=PAPER, lw=1.3,
                        label="model = printed (41)")
            symbol = label.split(" ")[0]
            ax.set_xlabel("$t$ [s]")
            ax.set_ylabel(f"|{symbol}| [m]")
            ax.set_title(f"{'abc'[j]} – tracking error {symbol}")
            if j == 0:
                ax.legend()
        for j in range(3):
            ax = fig.add_subplot(2, 3, 4 + j)
            ax.plot(mismatched["t"], mismatched[f"u{j + 1}"] - matched[f"u{j + 1}"], color=PAPER, lw=1.2)
            ax.set_xlabel("$t$ [s]")
            unit = "N" if j == 1 else "N·m"
            ax.set_ylabel(f"$\\Delta u_{j + 1}$ [{unit}]")
            ax.set_title(f"{'def'[j]} – torque difference $u_{j + 1}$(printed) − $u_{j + 1}$(physical)")
        fig.suptitle("The erratum in (41): the physical RTR under (37) with the printed model vs the physical model")
        fig.tight_layout()
    return fig
