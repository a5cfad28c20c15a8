"""The figure of the two foot points (`[path] projection`): the orthogonal projection (7) and the
free foot point on a case both can run, and the free one alone from a start far outside the tube
- from trajectory columns with a `distance` column (the end effector's distance to the path,
found by the caller)."""

from __future__ import annotations

import numpy as np

from ._style import PANEL_COLOURS, RC, figure

_OFFSETS = (("e_s", "$|e_s|$"), ("q1", "$|q_1|$"), ("q2", "$|q_2|$"), ("q3", "$|q_3|$"))
_COLOURS = (*PANEL_COLOURS, "#7d3c98")


def _log(ax, t, values, **kwargs):
    v = np.abs(np.asarray(values, dtype=float))
    ax.semilogy(t, np.where(v > 0, v, np.nan), **kwargs)


def projection_figure(both: dict, far: dict, *, titles=("", "")):
    """Six panels. Top, a case inside the tube run by both forms (`both`: {"orthogonal": columns,
    "free": columns}): a |e_s|, |q1|, |q2|, |q3| [m] (solid orthogonal, dashed free); b the
    distance to the path and |q| of each; c |p_free - p_orthogonal| [m], the two runs' difference.
    Bottom, `far` (the free form from far outside the tube): d the same offsets; e the distance and
    the tube measure kappa |(q2, q3)| with the tube's edge (0.9); f the path and the end effector's
    trace in 3-D. `titles`: the two rows' case names."""
    import matplotlib.pyplot as plt

    with plt.rc_context(RC):
        fig = figure(figsize=(17, 9))
        orth, free = both["orthogonal"], both["free"]
        ax = fig.add_subplot(2, 3, 1)
        for (key, label), colour in zip(_OFFSETS, _COLOURS):
            _log(ax, orth["t"], orth[key], color=colour, lw=1.3, label=f"{label} orthogonal")
            _log(ax, free["t"], free[key], color=colour, lw=1.3, ls="--", label=f"{label} free")
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("[m]")
        ax.set_title(f"a – {titles[0]}: errors and offsets, both forms")
        ax.legend(ncol=2, fontsize=7)
        ax = fig.add_subplot(2, 3, 2)
        for cols, name, ls in ((orth, "orthogonal", "-"), (free, "free", "--")):
            _log(ax, cols["t"], cols["distance"], color=PANEL_COLOURS[0], lw=1.3, ls=ls, label=f"distance, {name}")
            _log(ax, cols["t"], np.linalg.norm(np.stack([cols["q1"], cols["q2"], cols["q3"]]), axis=0),
                 color=PANEL_COLOURS[1], lw=1.0, ls=ls, label=f"$|q|$, {name}")
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("[m]")
        ax.set_title("b – distance to the path and $|q|$")
        ax.legend(fontsize=8)
        ax = fig.add_subplot(2, 3, 3)
        diff = np.linalg.norm(np.stack([np.asarray(free[k]) - np.asarray(orth[k]) for k in ("x", "y", "z")]), axis=0)
        _log(ax, orth["t"], diff, color="k", lw=1.3)
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("$|p_{free} - p_{orthogonal}|$ [m]")
        ax.set_title("c – the two forms' end effectors: apart in the transient, then one")
        ax = fig.add_subplot(2, 3, 4)
        for (key, label), colour in zip(_OFFSETS, _COLOURS):
            _log(ax, far["t"], far[key], color=colour, lw=1.3, label=label)
        ax.set_xlabel("$t$ [s]")
        ax.set_ylabel("[m]")
        ax.set_title(f"d – {titles[1]} (free): errors and offsets")
        ax.legend(fontsize=8)
        ax = fig.add_subplot(2, 3, 5)
        _log(ax, far["t"], far["distance"], color=PANEL_COLOURS[0], lw=1.3, label="distance to the path [m]")
        _log(ax, far["t"], far["kappa_q"], color=PANEL_COLOURS[1], lw=1.3, label=r"tube measure $\kappa|(q_2, q_3)|$")
        ax.axhline(0.9, color=PANEL_COLOURS[1], lw=0.9, ls=":", label="the tube's edge (orthogonal: refused above)")
        ax.set_xlabel("$t$ [s]")
        ax.set_title("e – distance and tube measure")
        ax.legend(fontsize=8)
        ax = fig.add_subplot(2, 3, 6, projection="3d")
        if "r_x" in far:
            ax.plot(far["r_x"], far["r_y"], far["r_z"], color="k", lw=1.0, ls="--", label="foot point $r(s)$")
        ax.plot(far["x"], far["y"], far["z"], color=PANEL_COLOURS[0], lw=1.3, label="end-effector $p$")
        ax.scatter([far["x"][0]], [far["y"][0]], [far["z"][0]], color=PANEL_COLOURS[0], s=12)
        points = np.stack([far["x"], far["y"], far["z"]], axis=1)
        ranges = np.ptp(points, axis=0)
        ax.set_box_aspect(np.maximum(ranges, 0.2 * max(float(ranges.max()), 1e-12)))
        ax.locator_params(nbins=4)
        ax.set_xlabel("$x$ [m]")
        ax.set_ylabel("$y$ [m]")
        ax.set_zlabel("$z$ [m]")
        ax.set_title("f – from far outside the tube onto the path")
        ax.legend(fontsize=8, loc="upper left")
        fig.tight_layout()
    return fig
