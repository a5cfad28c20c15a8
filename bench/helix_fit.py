"""The helix the native and the by-hand closed loops are written for, read off a path's positions:
(cx, cy, cz, a, b) with r(u) = (cx + a cos u, cy + a sin u, cz + b u), checked at other
parameters (NumPy only: the by-hand loop imports no JAX)."""

from __future__ import annotations

import numpy as np


def helix_of(r, who: str) -> tuple[float, ...]:
    """(cx, cy, cz, a, b) of the path r(u) (a function of a float giving a 3-vector); ValueError
    naming `who` (the loop that needs a helix) where r is not such a helix to 1e-12."""
    r0, r1 = np.asarray(r(0.0)), np.asarray(r(np.pi))
    a, b = 0.5 * (r0[0] - r1[0]), (r1[2] - r0[2]) / np.pi
    c = (0.5 * (r0[0] + r1[0]), r0[1], r0[2])
    for u in (-3.1, -0.7, 0.4, 1.3, 2.9, 7.5):
        want = np.array([c[0] + a * np.cos(u), c[1] + a * np.sin(u), c[2] + b * u])
        if np.max(np.abs(np.asarray(r(u)) - want)) > 1e-12:
            raise ValueError(f"{who} needs the path r(u) = (cx + a cos u, cy + a sin u, cz + b u)")
    return tuple(float(x) for x in (*c, a, b))
