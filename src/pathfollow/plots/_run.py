"""The figure of one run: path errors (log scale), joint positions against their limits, joint
torques (against their limits where known) and the null-space objective - from trajectory columns."""

from __future__ import annotations

import numpy as np

from ._style import PANEL_COLOURS, RC, figure

_ERRORS = (("e_s", "$|e_s|$"), ("e_2", "$|e_2|$"), ("e_3", "$|e_3|$"))


def run_figure(columns: dict, *, title: str = "", lower=None, upper=None, effort=None):
    """Four panels: a |e_s|, |e_2|, |e_3| [m] (log); b each joint's position as a fraction of its
    range (0 and 1 are the limits; the raw value where a joint has none); c torques [N m, N];
    d the null-space objective w_nullspace. `lower`, `upper`, `effort`: the model's limits."""
    import matplotlib.pyplot as plt

    t = columns["t"]
    n = sum(1 for k in columns if k.startswith("theta") and k[5:].isdigit())
    colours = [plt.get_cmap("tab10")(i % 10) for i in range(n)]
    with plt.rc_context(RC):
        fig = figure(figsize=(13, 7.5))
        ax = fig.add_subplot(2, 2, 1)
        for (key, label), colour in zip(_ERRORS, PANEL_COLOURS):
            e = np.abs(np.asarray(columns[key], dtype=float))
            ax.semilogy(t, np.where(e > 0, e, np.nan), color=colour, lw=1.3, label=label)
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("path error [m]")
        ax.set_title("a – path errors")
        ax.legend()
        ax = fig.add_subplot(2, 2, 2)
        limited = lower is not None and upper is not None and bool(np.any(np.isfinite(lower) & np.isfinite(upper)))
        for i in range(n):
            q = np.asarray(columns[f"theta{i + 1}"])
            lo, hi = (float(lower[i]), float(upper[i])) if limited else (-np.inf, np.inf)
            y = (q - lo) / (hi - lo) if np.isfinite(lo) and np.isfinite(hi) else q
            ax.plot(t, y, color=colours[i], lw=1.2, label=f"$\\theta_{{{i + 1}}}$")
        if limited:
            for edge in (0.0, 1.0):
                ax.axhline(edge, color="k", lw=0.9, ls="--")
            ax.set_ylabel("joint position, fraction of its range")
        else:
            ax.set_ylabel("joint position [rad, m]")
        ax.set_xlabel("$t$ [s]")
        ax.set_title("b – joints against their limits (dashed)" if limited else "b – joints")
        ax.legend(ncol=4, fontsize=8, loc="best")
        ax = fig.add_subplot(2, 2, 3)
        for i in range(n):
            ax.plot(t, columns[f"u{i + 1}"], color=colours[i], lw=1.1, label=f"$u_{{{i + 1}}}$")
            if effort is not None and np.isfinite(effort[i]):
                ax.axhline(float(effort[i]), color=colours[i], lw=0.6, ls=":")
                ax.axhline(-float(effort[i]), color=colours[i], lw=0.6, ls=":")
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("torque [N·m] (force [N] for prismatic joints)")
        ax.set_title("c – joint torques (dotted: effort limits)" if effort is not None else "c – joint torques")
        ax.legend(ncol=4, fontsize=8, loc="best")
        ax = fig.add_subplot(2, 2, 4)
        ax.plot(t, columns["w_nullspace"], color="#7d3c98", lw=1.3)
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("$w(\\theta)$")
        ax.set_title("d – null-space objective (0 without redundancy)")
        if title:
            fig.suptitle(title)
        fig.tight_layout()
    return fig
