"""The figure of one run: path errors (log scale), the path and the end-effector's trace in 3-D,
joint positions against their limits, joint torques (against their limits where known) and the
null-space objective - from trajectory columns; and the two frames along a path (`frames_figure`)."""

from __future__ import annotations

import numpy as np

from ._style import PANEL_COLOURS, RC, figure

_ERRORS = (("e_s", "$|e_s|$"), ("e_2", "$|e_2|$"), ("e_3", "$|e_3|$"))


def _space_axes(ax, points):
    """A 3-D panel in metres with equal scales on its axes (a flat axis keeps a fifth of the largest)."""
    ranges = np.ptp(np.asarray(points, dtype=float), axis=0)
    ax.set_box_aspect(np.maximum(ranges, 0.2 * max(float(ranges.max()), 1e-12)))
    ax.locator_params(nbins=4)
    ax.set_xlabel("$x$ [m]")
    ax.set_ylabel("$y$ [m]")
    ax.set_zlabel("$z$ [m]")


def run_figure(columns: dict, *, title: str = "", lower=None, upper=None, effort=None):
    """Five panels: a |e_s|, |e_2|, |e_3| [m] (log; with an orientation task also e_rot [rad]);
    b the path (the foot point's trace r) and the end-effector's trace p in 3-D; c each joint's
    position as a fraction of its range (0 and 1 are the limits; the raw value where a joint has
    none); d torques [N m, N]; e the null-space objective w_nullspace. `lower`, `upper`, `effort`:
    the model's limits."""
    import matplotlib.pyplot as plt

    t = columns["t"]
    n = sum(1 for k in columns if k.startswith("theta") and k[5:].isdigit())
    colours = [plt.get_cmap("tab10")(i % 10) for i in range(n)]
    if lower is not None and upper is not None and len(lower) > n:  # a mobile base: q's limits, the joints' last
        lower, upper = lower[-n:], upper[-n:]
    with plt.rc_context(RC):
        fig = figure(figsize=(17, 8))
        ax = fig.add_subplot(2, 3, 1)
        for (key, label), colour in zip(_ERRORS, PANEL_COLOURS):
            e = np.abs(np.asarray(columns[key], dtype=float))
            ax.semilogy(t, np.where(e > 0, e, np.nan), color=colour, lw=1.3, label=label)
        if "e_rot" in columns:
            e = np.abs(np.asarray(columns["e_rot"], dtype=float))
            ax.semilogy(t, np.where(e > 0, e, np.nan), color="#7d3c98", lw=1.3, ls="--", label="$e_{rot}$ [rad]")
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("path error [m]" + (", orientation error [rad]" if "e_rot" in columns else ""))
        ax.set_title("a – path errors")
        ax.legend()
        ax = fig.add_subplot(2, 3, 2, projection="3d")
        if "r_x" in columns:
            ax.plot(columns["r_x"], columns["r_y"], columns["r_z"], color="k", lw=1.0, ls="--", label="path $r(s)$")
        ax.plot(columns["x"], columns["y"], columns["z"], color=PANEL_COLOURS[0], lw=1.3, label="end-effector $p$")
        ax.scatter([columns["x"][0]], [columns["y"][0]], [columns["z"][0]], color=PANEL_COLOURS[0], s=12)
        _space_axes(ax, np.stack([columns["x"], columns["y"], columns["z"]], axis=1))
        ax.set_title("b – path and end-effector trace")
        ax.legend(fontsize=8, loc="upper left")
        ax = fig.add_subplot(2, 3, 3)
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
        ax.set_title("c – joints against their limits (dashed)" if limited else "c – joints")
        ax.legend(ncol=4, fontsize=8, loc="best")
        ax = fig.add_subplot(2, 3, 4)
        for i in range(n):
            ax.plot(t, columns[f"u{i + 1}"], color=colours[i], lw=1.1, label=f"$u_{{{i + 1}}}$")
            if effort is not None and np.isfinite(effort[i]):
                ax.axhline(float(effort[i]), color=colours[i], lw=0.6, ls=":")
                ax.axhline(-float(effort[i]), color=colours[i], lw=0.6, ls=":")
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("torque [N·m] (force [N] for prismatic joints)")
        ax.set_title("d – joint torques (dotted: effort limits)" if effort is not None else "d – joint torques")
        ax.legend(ncol=4, fontsize=8, loc="best")
        ax = fig.add_subplot(2, 3, 5)
        ax.plot(t, columns["w_nullspace"], color="#7d3c98", lw=1.3)
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("$w(\\theta)$")
        ax.set_title("e – null-space objective (0 without redundancy)")
        if "x_base" in columns:  # a mobile base: its trace under the end effector's, seen from above
            _top_view(fig.add_subplot(2, 3, 6), columns)
        if title:
            fig.suptitle(title)
        fig.tight_layout()
    return fig


def _top_view(ax, columns):
    """f - the floor seen from above: the path, the end-effector's trace and the base's (x_base,
    y_base), with the base's heading phi_base drawn at a dozen instants."""
    if "r_x" in columns:
        ax.plot(columns["r_x"], columns["r_y"], color="k", lw=1.0, ls="--", label="path $r(s)$")
    ax.plot(columns["x"], columns["y"], color=PANEL_COLOURS[0], lw=1.3, label="end-effector $p$")
    xb, yb, phi = (np.asarray(columns[k], dtype=float) for k in ("x_base", "y_base", "phi_base"))
    ax.plot(xb, yb, color=PANEL_COLOURS[1], lw=1.3, label="base $(x, y)$")
    every = max(1, len(xb) // 12)
    ax.quiver(xb[::every], yb[::every], np.cos(phi[::every]), np.sin(phi[::every]), color=PANEL_COLOURS[1],
              angles="xy", scale_units="xy", scale=8.0, width=0.004)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("$x$ [m]")
    ax.set_ylabel("$y$ [m]")
    ax.set_title("f – top view: the base under the end effector (arrows: heading)")
    ax.legend(fontsize=8, loc="best")


def frames_figure(frenet_points, transported_points, u, *, title: str = ""):
    """The Serret-Frenet frame and a transported (rotation-minimizing) frame along a path, from two
    `PathPoint`s batched over the curve parameters u: a the path with both frames' first normal
    every few samples (where kappa = 0 the Frenet normal does not exist); b the curvature kappa and
    the angle of the Frenet N in the transported frame's normal plane, atan2((N, N2), (N, N1)) [deg]:
    it turns smoothly with the torsion and jumps by 180 deg where the Frenet frame flips."""
    import matplotlib.pyplot as plt

    f, g = frenet_points, transported_points
    r, n_f, n1, n2 = (np.asarray(x) for x in (f.r, f.N1, g.N1, g.N2))
    kappa = np.hypot(np.asarray(g.k1), np.asarray(g.k2))
    exists = np.linalg.norm(n_f, axis=1) > 0.5
    angle = np.where(exists, np.degrees(np.arctan2(np.sum(n_f * n2, axis=1), np.sum(n_f * n1, axis=1))), np.nan)
    with plt.rc_context(RC):
        fig = figure(figsize=(13, 5.5))
        ax = fig.add_subplot(1, 2, 1, projection="3d")
        ax.plot(r[:, 0], r[:, 1], r[:, 2], color="k", lw=1.2, label="path")
        every = max(1, len(u) // 30)
        scale = 0.06 * float(np.max(np.ptp(r, axis=0)))
        k = slice(None, None, every)
        for normals, colour, label in ((n_f, PANEL_COLOURS[0], "Frenet $N$"), (n1, PANEL_COLOURS[1], "rotation-minimizing $N_1$")):
            keep = exists[k] if normals is n_f else np.ones(len(r[k]), bool)
            ax.quiver(*r[k][keep].T, *normals[k][keep].T, length=scale, color=colour, lw=1.0, label=label)
        _space_axes(ax, r)
        ax.set_title("a – the two frames' first normals along the path")
        ax.legend(fontsize=8, loc="upper left")
        ax = fig.add_subplot(1, 2, 2)
        ax.plot(u, kappa, color="k", lw=1.3, label="$\\kappa$ [1/m]")
        ax.set_xlabel("curve parameter $u$")
        ax.set_ylabel("$\\kappa$ [1/m]")
        twin = ax.twinx()
        twin.plot(u, angle, color=PANEL_COLOURS[0], lw=1.3, label="angle of Frenet $N$ from $N_1$ [deg]")
        twin.set_ylabel("angle of the Frenet normal in $(N_1, N_2)$ [deg]")
        twin.set_ylim(-185, 185)
        twin.set_yticks([-180, -90, 0, 90, 180])
        ax.set_title("b – curvature, and where the Frenet frame flips")
        lines = ax.get_lines() + twin.get_lines()
        ax.legend(lines, [line.get_label() for line in lines], fontsize=8, loc="upper right")
        if title:
            fig.suptitle(title)
        fig.tight_layout()
    return fig
