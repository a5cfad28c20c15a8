"""Two figures past the paper: the singularity of the paper's form on the path, and the erratum
in (41) as a model mismatch."""

from __future__ import annotations

import numpy as np

from .style import RC, figure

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
