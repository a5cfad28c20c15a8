"""A program of moves, like an industrial robot's LIN and CIRC: straight lines and circular arcs
through three points, their corners replaced by polynomial blends that match the 4-jet."""

from __future__ import annotations

import math
from dataclasses import dataclass

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._curve import AbstractCurve, _curvature_zeros
from ._line import as_vector
from ._spline import _GL_W, _GL_X, horner

#: Blends match the derivatives of orders 0.._ORDER at both ends: Hermite of degree 2 _ORDER + 1.
_ORDER = 4
_DEGREE = 2 * _ORDER + 1


@dataclass(frozen=True)
class LineMove:
    """A straight line from the current point to `to` (LIN)."""

    to: tuple[float, float, float]


@dataclass(frozen=True)
class ArcMove:
    """The circular arc from the current point through `via` to `to` (CIRC)."""

    via: tuple[float, float, float]
    to: tuple[float, float, float]


def as_move(move, i: int) -> LineMove | ArcMove:
    """A `LineMove`/`ArcMove`, a dict {"kind": "line", "to": ...} / {"kind": "arc", "via": ..., "to": ...},
    or a tuple ("line", to) / ("arc", via, to), as a move."""
    if isinstance(move, LineMove | ArcMove):
        return move
    if isinstance(move, dict):
        kind, keys = move.get("kind"), {"line": ("to",), "arc": ("via", "to")}
        if kind not in keys:
            raise ValueError(f"move {i}: kind must be 'line' or 'arc', got {kind!r}")
        extra = set(move) - {"kind", *keys[kind]}
        missing = [k for k in keys[kind] if k not in move]
        if missing or extra:
            what = "a line move takes kind, to" if kind == "line" else "an arc move takes kind, via, to"
            raise ValueError(f"move {i}: {what}; missing {missing}, unknown {sorted(extra)}")
        return LineMove(move["to"]) if kind == "line" else ArcMove(move["via"], move["to"])
    if isinstance(move, tuple | list) and move and move[0] in ("line", "arc"):
        n = 2 if move[0] == "line" else 3
        if len(move) != n:
            raise ValueError(f"move {i}: write ('line', to) or ('arc', via, to), got {move!r}")
        return LineMove(move[1]) if n == 2 else ArcMove(move[1], move[2])
    raise ValueError(f"move {i}: expected LineMove, ArcMove, a dict with 'kind' or ('line', to) / ('arc', via, to), got {move!r}")


# ------------------------------------------------------------------------------ host geometry


@dataclass
class _Piece:
    """r(x) = p0 + T0 S(x) + N0 V(x) + sum_j c[j] x^j on [0, extent], S = sin(k x)/k, V = (1 - cos(k x))/k."""

    kind: str
    move: int
    p0: np.ndarray
    T0: np.ndarray
    N0: np.ndarray
    k: float
    extent: float
    c: np.ndarray

    def jet(self, x):
        """r and its derivatives of orders 1.._ORDER with respect to arc length at x (a line or arc)."""
        k = self.k
        ca, sa = math.cos(k * x), math.sin(k * x)
        S = x if k == 0 else sa / k
        V = 0.0 if k == 0 else 2.0 * math.sin(0.5 * k * x) ** 2 / k
        T, N = self.T0 * ca + self.N0 * sa, self.N0 * ca - self.T0 * sa
        return [self.p0 + self.T0 * S + self.N0 * V, T, k * N, -(k**2) * T, -(k**3) * N][: _ORDER + 1]

    def cut(self, a, b) -> _Piece:
        """The same line or arc on [a, b] of its own parameter."""
        r, T, kN, *_ = self.jet(a)
        N = kN / self.k if self.k != 0 else self.N0
        return _Piece(self.kind, self.move, r, T, N, self.k, b - a, self.c)


def _line(a, to, i):
    v = to - a
    L = float(np.linalg.norm(v))
    if L <= 1e-12 * max(1.0, float(np.abs(a).max()), float(np.abs(to).max())):
        raise ValueError(f"move {i} (line): zero length, 'to' equals the current point {a.tolist()}; a line needs a different target")
    return _Piece("line", i, a, v / L, np.zeros(3), 0.0, L, np.zeros((_DEGREE + 1, 3)))


def _arc(a, via, to, i):
    e1, e2 = via - a, to - a
    n = np.cross(e1, e2)
    lens = [np.linalg.norm(e1), np.linalg.norm(e2), np.linalg.norm(to - via)]
    if min(lens) <= 1e-12 * max(lens) or np.linalg.norm(n) <= 1e-9 * lens[0] * lens[1]:
        raise ValueError(
            f"move {i} (arc): the current point {a.tolist()}, via {via.tolist()} and to {to.tolist()} are collinear or "
            "coincident; an arc needs three distinct points not on one line"
        )
    p, q = a - to, via - to
    pxq = np.cross(p, q)
    centre = to + np.cross(np.dot(p, p) * q - np.dot(q, q) * p, pxq) / (2.0 * np.dot(pxq, pxq))
    ra, rc = a - centre, to - centre
    R = float(np.linalg.norm(ra))
    nh = n / np.linalg.norm(n)  # a -> via -> to runs anticlockwise about nh
    theta = math.atan2(float(np.dot(nh, np.cross(ra, rc))), float(np.dot(ra, rc))) % (2.0 * math.pi)
    return _Piece("arc", i, a, np.cross(nh, ra) / R, -ra / R, 1.0 / R, R * theta, np.zeros((_DEGREE + 1, 3)))


def _hermite(ja, jb, ell):
    """Coefficients in sigma in [0, 1] of the degree-_DEGREE polynomial with d^i r/dsigma^i = ell^i jet_i at both ends."""
    ff = lambda j, i: math.factorial(j) // math.factorial(j - i) if j >= i else 0
    a = np.zeros((_DEGREE + 1, 3))
    for i in range(_ORDER + 1):
        a[i] = ell**i * ja[i] / math.factorial(i)
    M = np.array([[ff(j, i) for j in range(_ORDER + 1, _DEGREE + 1)] for i in range(_ORDER + 1)], dtype=float)
    rhs = np.stack([ell**i * jb[i] - sum(ff(j, i) * a[j] for j in range(_ORDER + 1)) for i in range(_ORDER + 1)])
    a[_ORDER + 1 :] = np.linalg.solve(M, rhs)
    return a


def _sigma_derivatives(a, sigma, n=3):
    """d^j r/dsigma^j, j = 1..n, of the polynomial with coefficients a (ascending) at each sigma."""
    out = []
    for _ in range(n):
        a = a[1:] * np.arange(1, len(a))[:, None]
        out.append(horner(a[:, None, :], sigma[:, None]))
    return out


def _jerk_energy(a):
    """int |d^3 r/ds^3|^2 ds over the blend (Gauss-Legendre), s its arc length."""
    d1, d2, d3 = _sigma_derivatives(a, 0.5 * (_GL_X + 1.0))
    dot = lambda x, y: np.sum(x * y, axis=1, keepdims=True)
    v = np.linalg.norm(d1, axis=1, keepdims=True)
    v1 = dot(d1, d2) / v
    v2 = (dot(d2, d2) + dot(d1, d3)) / v - v1**2 / v
    r_sss = (d3 / v**2 - 3 * d2 * v1 / v**3 - d1 * v2 / v**3 + 3 * d1 * v1**2 / v**4) / v
    return 0.5 * float(np.sum(_GL_W * v[:, 0] * np.sum(r_sss**2, axis=1)))


def _blend(ja, jb, corner: int, move: int):
    """The blend piece between two jets, in x = ell sigma: its x-derivatives at the ends are the arc-length
    ones (|r'(x)| = 1 there). ell, the one free number, minimises the jerk energy int |r_sss|^2 ds (a search
    in log ell over 0.5 - 4 chords): the fairest blend, with lower peak curvature than ell = chord at sharp
    corners, and |r'(x)| close to 1 (about 0.8 - 1.2) between the ends."""
    chord = float(np.linalg.norm(jb[0] - ja[0]))
    energy = lambda t: _jerk_energy(_hermite(ja, jb, chord * math.exp(t)))
    grid = np.linspace(math.log(0.5), math.log(4.0), 25)
    i = int(np.argmin([energy(t) for t in grid]))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    g = (math.sqrt(5.0) - 1.0) / 2.0  # golden-section refinement
    for _ in range(30):
        t1, t2 = hi - g * (hi - lo), lo + g * (hi - lo)
        lo, hi = (lo, t2) if energy(t1) < energy(t2) else (t1, hi)
    ell = chord * math.exp(0.5 * (lo + hi))
    a = _hermite(ja, jb, ell)
    if np.linalg.norm(_sigma_derivatives(a, np.linspace(0.0, 1.0, 513), 1)[0], axis=1).min() <= 1e-6 * ell:
        raise ValueError(f"the blend at the corner at move {corner} is not regular (the path turns back there); use a smaller blend")
    c = a / ell ** np.arange(_DEGREE + 1)[:, None]
    z = np.zeros(3)
    return _Piece("blend", move, z, z, z, 0.0, ell, c)


def _pieces(start, moves, blend):
    if not moves:
        raise ValueError("Segments: the program has no moves; give at least one line or arc move")
    prims, here = [], start
    for i, m in enumerate(moves):
        m = as_move(m, i)
        to = as_vector(m.to, f"move {i}: 'to'")
        if isinstance(m, LineMove):
            prims.append(_line(here, to, i))
        else:
            prims.append(_arc(here, as_vector(m.via, f"move {i}: 'via'"), to, i))
        here = to
    blended = [False] * (len(prims) + 1)
    for i in range(1, len(prims)):
        ja, jb = prims[i - 1].jet(prims[i - 1].extent), prims[i].jet(0.0)
        c = float(np.clip(np.dot(ja[1], jb[1]), -1.0, 1.0))
        corner = np.linalg.norm(ja[1] - jb[1]) > 1e-9
        jump = np.linalg.norm(ja[2] - jb[2]) > 1e-9 * max(abs(prims[i - 1].k), abs(prims[i].k))
        if corner and c < -1.0 + 1e-9:
            raise ValueError(f"the path turns back by 180 deg at move {i}; a blend cannot turn back, add a move in between")
        if corner and blend == 0.0:
            turn = math.degrees(math.acos(c))
            raise ValueError(f"a corner at move {i} needs a blend radius > 0 (the tangent turns by {turn:.6g} deg there)")
        blended[i] = bool(corner or jump) and blend > 0.0
    out = []
    for i, p in enumerate(prims):
        a = blend if blended[i] else 0.0
        b = blend if blended[i + 1] else 0.0
        if (a or b) and blend > 0.5 * p.extent * (1 + 1e-12):
            raise ValueError(
                f"move {i} ({p.kind}): blend radius {blend:g} is larger than half its length {p.extent:g}; "
                f"use blend <= {0.5 * p.extent:g}"
            )
        if a:
            q = prims[i - 1]
            out.append(_blend(q.jet(q.extent - blend), p.jet(blend), i, i))
        if p.extent - a - b > 1e-12 * p.extent:
            out.append(p.cut(a, p.extent - b))
    return out


class Segments(AbstractCurve):
    """A program of moves from `start`: `Segments(start, moves, blend=0.0)`, each move a `LineMove(to)`,
    an `ArcMove(via, to)` (the exact circle through the current point, via and to), a dict
    {"kind": "line", "to": ...} / {"kind": "arc", "via": ..., "to": ...} or a tuple ("line", to) /
    ("arc", via, to).

    Where two moves meet with a jump in the tangent or the curvature vector and blend > 0, each is cut
    `blend` (arc length) from the junction and the cut points are joined by a degree-9 Hermite polynomial
    matching r and its arc-length derivatives of orders 1-4, so the path is C^4 in u everywhere (hence
    G^4: T, kappa N and its first two arc-length derivatives continuous). A corner (tangent jump) needs
    blend > 0; a curvature jump alone with blend = 0 is kept (only G^1 there).

    u runs over consecutive pieces from 0: lines and arcs by arc length, a blend by x = ell sigma, sigma in
    [0, 1], with ell chosen for the fairest blend (|r'| = 1 at its ends, about 0.8 - 1.2 between). The end pieces extrapolate beyond
    [0, u_end]. Piece data are array leaves; `kinds` names each piece ("line", "arc", "blend") and
    `moves` the move it belongs to (a blend: the move after its corner)."""

    bounds: Float[Array, " n1"]
    origin: Float[Array, "n 3"]
    tangent: Float[Array, "n 3"]
    normal: Float[Array, "n 3"]
    curvature: Float[Array, " n"]
    polynomial: Float[Array, "n d1 3"]
    kinds: tuple[str, ...] = eqx.field(static=True)
    moves: tuple[int, ...] = eqx.field(static=True)

    def __init__(self, start, moves, blend=0.0):
        start = as_vector(start, "Segments: start")
        try:
            b = float(blend)
        except (TypeError, ValueError):
            b = float("nan")
        if not (np.isfinite(b) and b >= 0.0):
            raise ValueError(f"Segments: blend must be a finite number >= 0, got {blend!r}")
        pieces = _pieces(start, list(moves), b)
        f = lambda xs: jnp.asarray(np.stack(xs), dtype=float)
        self.bounds = jnp.asarray(np.concatenate([[0.0], np.cumsum([p.extent for p in pieces])]))
        self.origin = f([p.p0 for p in pieces])
        self.tangent = f([p.T0 for p in pieces])
        self.normal = f([p.N0 for p in pieces])
        self.curvature = f([p.k for p in pieces])
        self.polynomial = f([p.c for p in pieces])
        self.kinds = tuple(p.kind for p in pieces)
        self.moves = tuple(p.move for p in pieces)

    def position(self, u):
        u = jnp.asarray(u, dtype=float)
        i = jnp.clip(jnp.searchsorted(self.bounds, u, side="right", method="compare_all") - 1, 0, self.bounds.shape[0] - 2)
        x = u - self.bounds[i]
        k = self.curvature[i]
        line = k == 0
        ks = jnp.where(line, 1.0, k)
        S = jnp.where(line, x, jnp.sin(k * x) / ks)
        V = jnp.where(line, 0.0, 2.0 * jnp.sin(0.5 * k * x) ** 2 / ks)
        return self.origin[i] + self.tangent[i] * S + self.normal[i] * V + horner(self.polynomial[i], x)

    def domain(self):
        return 0.0, float(self.bounds[-1])

    def piece_lengths(self) -> np.ndarray:
        """Each piece's length: its u-extent for lines and arcs, Gauss-Legendre quadrature for blends (host code)."""
        h = np.diff(np.asarray(self.bounds))
        c = np.asarray(self.polynomial)
        out = h.copy()
        for i, kind in enumerate(self.kinds):
            if kind == "blend":
                d = c[i, 1:] * np.arange(1, c.shape[1])[:, None]
                x = 0.5 * h[i] * (_GL_X + 1.0)
                out[i] = 0.5 * h[i] * float(np.linalg.norm(horner(d[:, None, :], x[:, None]), axis=-1) @ _GL_W)
        return out

    def length(self):
        return float(np.sum(self.piece_lengths()))

    def curvature_zeros(self, u_lo, u_hi, kappa_min, n_grid=20001):
        """Lines (and arcs with kappa < kappa_min) report their first point in range; blends are searched."""
        b, k, n = np.asarray(self.bounds), np.asarray(self.curvature), len(self.kinds)
        out = []
        for i, kind in enumerate(self.kinds):
            lo = u_lo if i == 0 else max(u_lo, b[i])
            hi = u_hi if i == n - 1 else min(u_hi, b[i + 1])
            if lo > hi:
                continue
            if kind == "blend":
                out.extend(_curvature_zeros(self, lo, hi, kappa_min, max(201, n_grid // n)))
            elif abs(k[i]) < kappa_min:
                out.append(lo)
        return np.unique(np.round(np.asarray(out, dtype=float), 12))
