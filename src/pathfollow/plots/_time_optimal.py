"""The figure of a time-optimal run: the planned s'(s) under each limit's curve (which constraint is
active where), the closed loop's joint velocities, accelerations and torques as fractions of their
limits, and s_d(t) against other references' (a trapezoidal profile's)."""

from __future__ import annotations

import numpy as np

from ._style import PANEL_COLOURS, RC, figure

#: the limit curves of `control.TimeOptimal.limit_curves`, in its order
_CURVES = (("joint velocities", "#1f77b4"), ("joint accelerations", "#2ca02c"), ("joint torques", "#d62728"),
           ("path speed $v_{max}$", "#7f7f7f"))


def time_optimal_figure(columns: dict, s_d, *, accelerations=None, others=(), title: str = ""):
    """Four panels from a run's trajectory columns and its `TimeOptimal` s_d: a s'(s) planned
    (black) and followed (the closed loop's ds, dashed) under the largest s' each kind of (scaled)
    limit allows alone, the stretches shaded by their active constraint; b |theta'_i| / velocity
    limit; c |theta''_i| / acceleration limit (`accelerations`, rows x joints, where given) and
    |u_i| / torque limit; d s_d(t) against `others`: (label, t, s) curves, e.g. a trapezoidal
    profile's. The dashed line at 1 is the limit, the dotted one the safety factor."""
    import matplotlib.pyplot as plt

    t = np.asarray(columns["t"], dtype=float)
    n = sum(1 for k in columns if k.startswith("theta") and k[5:].isdigit())
    colours = [plt.get_cmap("tab10")(i % 10) for i in range(n)]
    s_grid, v_grid = np.asarray(s_d.s), np.asarray(s_d.v)
    curves = np.asarray(s_d.limit_curves)
    safety = float(np.asarray(s_d.safety))
    duration = float(np.asarray(s_d.t_final))
    with plt.rc_context(RC):
        fig = figure(figsize=(15, 9))
        ax = fig.add_subplot(2, 2, 1)
        top = 1.3 * float(np.max(v_grid)) if np.max(v_grid) > 0 else 1.0
        for curve, (label, colour) in zip(curves, _CURVES):
            if np.any(np.isfinite(curve)):
                ax.plot(s_grid, np.minimum(curve, 10 * top), color=colour, lw=1.1, label=f"limit: {label}")
        kinds = np.asarray(s_d.active_kind)
        shade = {1: _CURVES[0][1], 2: _CURVES[1][1], 3: _CURVES[2][1], 4: _CURVES[3][1]}
        for i, k in enumerate(kinds):
            if int(k) in shade:
                ax.axvspan(s_grid[i], s_grid[i + 1], color=shade[int(k)], alpha=0.12, lw=0)
        ax.plot(s_grid, v_grid, color="k", lw=1.8, label=f"planned $\\dot s(s)$, T = {duration:.4g} s")
        if "ds" in columns:
            ax.plot(columns["s"], columns["ds"], color=PANEL_COLOURS[1], lw=1.2, ls="--", label="closed loop $\\dot s$")
        ax.set_ylim(0, top)
        ax.set_xlabel("$s$ [m]")
        ax.set_ylabel("$\\dot s$ [m/s]")
        ax.set_title("a – $\\dot s(s)$ and each limit's curve (shaded: the active one)")
        ax.legend(fontsize=8, loc="upper right")
        panels = [(2, "velocity_limit", "dtheta", "b – joint velocities / their limits", None)]
        panels.append((3, "acceleration_limit", None, "c – joint accelerations (solid) and torques (dotted) / limits", "u"))
        for index, key, prefix, label, second in panels:
            ax = fig.add_subplot(2, 2, index)
            limits = np.asarray(getattr(s_d, key), dtype=float)
            if prefix is not None and np.all(np.isfinite(limits)):
                for i in range(n):
                    ax.plot(t, np.abs(columns[f"{prefix}{i + 1}"]) / limits[i], color=colours[i], lw=1.1,
                            label=f"$\\theta_{{{i + 1}}}$")
            if prefix is None and accelerations is not None and np.all(np.isfinite(limits)):
                acc = np.asarray(accelerations)
                for i in range(n):
                    ax.plot(t, np.abs(acc[:, i]) / limits[i], color=colours[i], lw=1.1, label=f"$\\ddot\\theta_{{{i + 1}}}$")
            torque = np.asarray(s_d.torque_limit, dtype=float)
            if second is not None and np.all(np.isfinite(torque)):
                for i in range(n):
                    ax.plot(t, np.abs(columns[f"u{i + 1}"]) / torque[i], color=colours[i], lw=1.0, ls=":",
                            label=f"$u_{{{i + 1}}}$")
            ax.axhline(1.0, color="k", lw=0.9, ls="--")
            ax.axhline(safety, color="k", lw=0.7, ls=":")
            ax.set_ylim(0, 1.15)
            ax.set_xlabel("$t$ [s]")
            ax.set_ylabel("fraction of the limit")
            ax.set_title(label)
            ax.legend(ncol=4, fontsize=7, loc="best")
        ax = fig.add_subplot(2, 2, 4)
        tt = np.linspace(0.0, duration, 400)
        ax.plot(tt, np.interp(tt, np.asarray(s_d.t), s_grid), color="k", lw=1.8,
                label=f"time-optimal: {duration:.4g} s")
        for (label, t_other, s_other), colour in zip(others, PANEL_COLOURS[1:] + PANEL_COLOURS):
            ax.plot(t_other, s_other, color=colour, lw=1.3, label=label)
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("$s_d$ [m]")
        ax.set_title("d – $s_d(t)$ against other references")
        ax.legend(fontsize=8, loc="lower right")
        if title:
            fig.suptitle(title)
        fig.tight_layout()
    return fig
