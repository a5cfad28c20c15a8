"""Piecewise-polynomial paths: `Spline`, the common evaluator, and the quintic splines built from
points: `Waypoints` (interpolating) and `SmoothingSpline` (within a tolerance of the points)."""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._curve import AbstractCurve

if TYPE_CHECKING:
    from scipy.interpolate import BSpline  # scipy is imported when a spline is built, not with the package

#: Gauss-Legendre nodes and weights on [-1, 1] for the length of each piece.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _float_array(x):
    return jnp.asarray(x, dtype=float)


def horner(c, x):
    """sum_j c[j] x^j for coefficients c of shape (d+1, ...) in ascending powers."""
    r = c[-1]
    for j in range(c.shape[0] - 2, -1, -1):
        r = r * x + c[j]
    return r


class Spline(AbstractCurve):
    """A piecewise-polynomial curve: on [knots[i], knots[i+1]],
    r(u) = sum_j coefficients[i, j] (u - knots[i])^j (local power basis, ascending powers).

    u outside [knots[0], knots[-1]] extrapolates the end polynomials of an open spline; a closed
    spline is periodic with period knots[-1] - knots[0]. Knots and coefficients are array leaves."""

    knots: Float[Array, " m1"] = eqx.field(converter=_float_array)
    coefficients: Float[Array, "m d1 3"] = eqx.field(converter=_float_array)
    closed: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        m = self.knots.shape[0] - 1
        if self.knots.ndim != 1 or m < 1 or self.coefficients.shape[::2] != (m, 3) or self.coefficients.ndim != 3:
            raise ValueError(
                f"Spline: need m + 1 >= 2 knots and coefficients of shape (m, degree + 1, 3), got knots "
                f"{self.knots.shape} and coefficients {self.coefficients.shape}"
            )

    @property
    def degree(self) -> int:
        return self.coefficients.shape[1] - 1

    def position(self, u):
        u = jnp.asarray(u, dtype=float)
        k = self.knots
        if self.closed:
            u = k[0] + jnp.mod(u - k[0], k[-1] - k[0])
        i = jnp.clip(jnp.searchsorted(k, u, side="right", method="compare_all") - 1, 0, k.shape[0] - 2)
        return horner(self.coefficients[i], u - k[i])

    def domain(self):
        k = np.asarray(self.knots)
        return float(k[0]), float(k[-1])

    def piece_lengths(self) -> np.ndarray:
        """The length of each piece by 64-node Gauss-Legendre quadrature of |r'(u)| (host code)."""
        k, c = np.asarray(self.knots), np.asarray(self.coefficients)
        h = np.diff(k)
        x = 0.5 * (_GL_X + 1.0)[None, :] * h[:, None]  # (m, n) nodes in each piece
        d = c[:, 1:] * np.arange(1, c.shape[1])[None, :, None]  # r' coefficients (m, d, 3)
        dr = np.broadcast_to(horner(np.moveaxis(d, 1, 0)[:, :, None, :], x[:, :, None]), x.shape + (3,))  # (m, n, 3)
        return 0.5 * h * (np.linalg.norm(dr, axis=-1) @ _GL_W)

    def cumulative_length(self) -> np.ndarray:
        """The arc length s at each knot, from s = 0 at knots[0] (host code)."""
        return np.concatenate([[0.0], np.cumsum(self.piece_lengths())])

    def length(self):
        return float(np.sum(self.piece_lengths()))

    def curvature_zeros(self, u_lo, u_hi, kappa_min, n_grid=20001):
        if not np.any(np.asarray(self.coefficients)[:, 2:]):  # a polygon of lines: kappa = 0 everywhere
            return np.array([float(u_lo)])
        return super().curvature_zeros(u_lo, u_hi, kappa_min, n_grid)


# ------------------------------------------------------------------------------ from points


def _checked_points(points, closed: bool, who: str):
    """The chord-length parameters x (N + 1 of them for a closed path) and the points y there."""
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{who}: points must be an N x 3 array of numbers") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{who}: points must be an N x 3 array (one row x, y, z per point), got shape {p.shape}")
    bad = np.nonzero(~np.all(np.isfinite(p), axis=1))[0]
    if bad.size:
        raise ValueError(f"{who}: points must be finite, points[{bad[0]}] = {p[bad[0]].tolist()}")
    scale = 1e-12 * max(1.0, float(np.abs(p).max(initial=0.0)))
    if closed and len(p) > 1 and np.linalg.norm(p[-1] - p[0]) <= scale:
        p = p[:-1]  # the first point repeated at the end: the loop closes by itself
    need = 4 if closed else 2
    if len(p) < need:
        kind = "a closed path needs at least 4 distinct points" if closed else "a path needs at least 2 points"
        raise ValueError(f"{who}: {len(p)} point(s) given; {kind}")
    y = np.concatenate([p, p[:1]]) if closed else p
    d = np.linalg.norm(np.diff(y, axis=0), axis=1)
    rep = np.nonzero(d <= scale)[0]
    if rep.size:
        i = int(rep[0])
        raise ValueError(f"{who}: points[{i + 1}] repeats points[{i}]; consecutive points must differ")
    return np.concatenate([[0.0], np.cumsum(d)]), y, p


def _power_pieces(spline: BSpline, breaks: np.ndarray, degree: int) -> np.ndarray:
    """Local power-basis coefficients (m, degree + 1, 3) of a scipy spline on each [breaks[i], breaks[i+1]]:
    its Taylor coefficients at each interval's midpoint, shifted to the interval's left end."""
    a, b = breaks[:-1], breaks[1:]
    mid = 0.5 * (a + b)
    t = np.stack([spline(mid, nu=j) / math.factorial(j) for j in range(degree + 1)], axis=1)  # (m, d+1, 3)
    h = (a - mid)[:, None]
    c = np.zeros_like(t)
    for j in range(degree + 1):
        for k in range(j, degree + 1):
            c[:, j] += math.comb(k, j) * t[:, k] * h ** (k - j)
    return c


def _interpolate(x, y, closed):
    from scipy.interpolate import make_interp_spline

    if closed:
        return make_interp_spline(x, y, k=5, bc_type="periodic"), 5
    k = min(5, len(x) - 1)
    return make_interp_spline(x, y, k=k), k  # not-a-knot ends


class Waypoints(Spline):
    """The quintic (C^4) spline through every point, `Waypoints(points, closed=False)`.

    Chord-length parametrisation: knots[i] is the parameter of points[i], knots[0] = 0 and
    knots[i+1] - knots[i] = |points[i+1] - points[i]| (u is close to arc length). Open: "not-a-knot"
    ends (no end conditions are imposed; scipy's default), so any quintic polynomial in u is
    reproduced. Closed: periodic, C^4 across the seam too (do not repeat the first point; a last
    point equal to the first is dropped). With N < 6 points an open path is the single polynomial
    of degree N - 1 through them (2 points: a line)."""

    def __init__(self, points, closed: bool = False):
        x, y, _ = _checked_points(points, bool(closed), "Waypoints")
        spline, k = _interpolate(x, y, bool(closed))
        self.knots = x
        self.coefficients = _power_pieces(spline, x, k)
        self.closed = bool(closed)


def _max_distance(spline: BSpline, points, breaks, closed, n_per_piece=24, iterations=10):
    """max over points of min_u |p - r(u)|: nearest of a dense sample, refined by Newton (host code)."""
    lo, hi = breaks[0], breaks[-1]
    us = np.concatenate([np.linspace(a, b, n_per_piece, endpoint=False) for a, b in zip(breaks[:-1], breaks[1:])] + [[hi]])
    rs = spline(us)
    worst = 0.0
    chunk = max(1, 2_000_000 // len(us))
    for s in range(0, len(points), chunk):
        p = points[s : s + chunk]
        d2 = np.sum((p[:, None, :] - rs[None, :, :]) ** 2, axis=-1)
        j = np.argmin(d2, axis=1)
        u = us[j]
        for _ in range(iterations):
            e = spline(u) - p
            d1, d2u = spline(u, nu=1), spline(u, nu=2)
            g, dg = np.sum(d1 * e, axis=1), np.sum(d2u * e, axis=1) + np.sum(d1 * d1, axis=1)
            u = u - np.where(dg > 0, g / np.where(dg > 0, dg, 1.0), 0.0)
            u = lo + np.mod(u - lo, hi - lo) if closed else np.clip(u, lo, hi)
        dist = np.minimum(np.linalg.norm(spline(u) - p, axis=1), np.sqrt(d2[np.arange(len(p)), j]))
        worst = max(worst, float(dist.max()))
    return worst


class SmoothingSpline(Spline):
    """A quintic (C^4) smoothing spline that passes within `tolerance` of every point,
    `SmoothingSpline(points, tolerance, closed=False)`.

    scipy's `splprep` (FITPACK, k = 5, periodic when closed) with the chord-length parameters of
    `Waypoints`; the smoothing factor s starts at N tolerance^2 and is halved until the largest
    distance from a point to the curve (nearest of a dense sample, refined by Newton) is <= tolerance
    (s = 0 interpolates, so this ends), then bisected (in log s) towards the largest s that passes: the
    smoothest such fit, which may lie up to `tolerance` from the points. The knots are FITPACK's, not
    the points' parameters. With fewer points than a quintic fit needs (open < 6, closed < 5) it is
    `Waypoints`' curve."""

    def __init__(self, points, tolerance, closed: bool = False):
        from scipy.interpolate import BSpline, splprep

        closed = bool(closed)
        x, y, p = _checked_points(points, closed, "SmoothingSpline")
        try:
            tol = float(tolerance)
        except (TypeError, ValueError):
            tol = float("nan")
        if not (np.isfinite(tol) and tol > 0):
            raise ValueError(f"SmoothingSpline: tolerance must be a finite number > 0, got {tolerance!r}")
        if len(p) < (5 if closed else 6):
            spline, k = _interpolate(x, y, closed)
            breaks = x
        else:
            k = 5

            def fit(s):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    (t, c, _), _ = splprep(y.T, u=x, k=k, s=s, per=int(closed), quiet=1)
                spline, n = BSpline(t, np.asarray(c).T, k), len(t) - k - 1
                breaks = np.unique(t[k : n + 1])
                return spline, breaks, s == 0.0 or _max_distance(spline, p, breaks, closed) <= tol

            s_fail, s = None, len(p) * tol**2
            spline, breaks, ok = fit(s)
            while not ok:  # halve s until the fit is within tolerance (s = 0 interpolates)
                s_fail, s = s, (0.5 * s if s > 1e-3 * tol**2 else 0.0)
                spline, breaks, ok = fit(s)
            for _ in range(6 if s_fail is not None and s > 0 else 0):  # then bisect towards the largest such s
                mid = math.sqrt(s * s_fail)
                trial = fit(mid)
                if trial[2]:
                    s, (spline, breaks, _) = mid, trial
                else:
                    s_fail = mid
        self.knots = breaks
        self.coefficients = _power_pieces(spline, breaks, k)
        self.closed = closed
