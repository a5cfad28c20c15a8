"""The paper's claims about its Figures 5-12 (section 5), checked on the data: one definition,
read by report.md and by the tests. Each claim holds or not, with the evidence in numbers."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..io import time_to_tolerance, trajectory_columns
from ..simulation import Result

ERRORS = ("e_s", "e_2", "e_3")
#: 10 x atol: below it the sign of e is solver noise (e2 ~ 0.1 exp(-0.1 t) is 1e-14 at 300 s)
FLOOR = 1e-9


@dataclasses.dataclass
class Run:
    """One of the paper's cases: its K_p and its Result, read through the trajectory columns."""

    kp: float
    result: Result

    def __post_init__(self):
        self.columns = trajectory_columns(self.result)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def t(self) -> np.ndarray:
        return self.result.t

    @property
    def stats(self) -> dict:
        return self.result.stats

    def final(self, name: str) -> float:
        return float(self.columns[name][-1])

    def peak(self, name: str) -> float:
        return float(np.max(np.abs(self.columns[name])))


@dataclasses.dataclass(frozen=True)
class Claim:
    text: str
    holds: bool
    evidence: str


def _value_at(r: Run, name: str, t: float) -> float:
    i = int(np.argmin(np.abs(r.t - t)))
    return float(r[name][i]) if abs(r.t[i] - t) < 1e-9 else float("nan")


def errors_vanish(name: str, group: list[Run]) -> Claim:
    """e_s, e_2, e_3 at 300 s: below 1 % of their peak, no larger than at 200 s, and within 10x of
    the exponential decay 0.11 exp(-K_p 300) m (+ the noise floor) from a start ~0.1 m off."""
    ok, ev = True, []
    for r in group:
        worst = max(abs(r.final(k)) / r.peak(k) for k in ERRORS)
        bound = 0.11 * np.exp(-r.kp * r.t[-1]) + FLOOR
        ok &= worst < 0.01 and all(abs(r.final(k)) <= abs(_value_at(r, k, 200.0)) for k in ERRORS)
        ok &= all(abs(r.final(k)) < 10 * bound for k in ERRORS)
        ok &= max(abs(r[k][0]) + r.peak(k) for k in ("e_2", "e_3")) > 0.1
        ev.append(f"K_p = {r.kp:g}: max |e(300 s)|/peak = {worst:.1e}")
    return Claim(f"{name}: tracking errors go to zero (below 1 % of their peak at 300 s, still falling, "
                 "at the rate exp(−K_p t))", bool(ok), ", ".join(ev))


def s_reaches_s_d(name: str, group: list[Run]) -> Claim:
    """|s - s_d| at 300 s below 1 % of its peak, and not growing after 100 s."""
    ok, ev = True, []
    for r in group:
        gap = np.abs(r["s"] - r["s_d"])
        late = r.t >= 100
        ok &= bool(gap[-1] < 0.01 * gap.max())
        ok &= bool(np.all(np.diff(gap[late]) < 1e-12) or gap[-1] < FLOOR)
        ev.append(f"|s − s_d|(300 s) = {gap[-1]:.2e} m of peak {gap.max():.2e} m")
    return Claim(f"{name}: s(t) tends to s_d(t)", bool(ok), ", ".join(ev))


def normal_errors_positive(name: str, group: list[Run]) -> Claim:
    """e_2, e_3 > 0 until |e| < FLOOR (and never below -FLOOR), for more than half the run."""
    ok = True
    for r in group:
        for k in ("e_2", "e_3"):
            e = r[k]
            below = np.nonzero(np.abs(e) < FLOOR)[0]
            before = e[: below[0]] if below.size else e
            ok &= bool(np.all(before > 0) and e.min() > -FLOOR and len(before) > 0.5 * len(e))
    mins = ", ".join(f"min e₂ = {np.min(r['e_2']):.1e}, min e₃ = {np.min(r['e_3']):.1e}" for r in group)
    return Claim(f"{name}: e₂ and e₃ stay positive (until |e| < {FLOOR:g} m, the solver's noise floor)", bool(ok), mins)


def larger_gain_faster(name: str, group: list[Run], tol: float = 1e-3) -> Claim:
    """For each of e_2, e_3, e_s the time to |e| < tol falls strictly as K_p grows (group in
    increasing K_p)."""
    ok, ev = True, []
    for k in ("e_2", "e_3", "e_s"):
        times = [time_to_tolerance(r.t, r[k], tol) for r in group]
        ok &= all(t is not None for t in times) and all(a > b for a, b in zip(times, times[1:]))
        if k == "e_2":
            ev = [f"K_p = {r.kp:g}: e₂ < 1e−3 after {'never' if t is None else f'{t:.1f} s'}"
                  for r, t in zip(group, times)]
    return Claim(f"{name}: a larger K_p converges faster (e₂, e₃, e_s)", bool(ok), ", ".join(ev))


def paper_matrix_regular(name: str, group: list[Run]) -> Claim:
    """While q2 > FLOOR (most of the run): det P = -1/(kappa q2) to 1e-9 and finite."""
    ok = True
    for r in group:
        positive = r["q2"] > FLOOR
        det, expected = r["det_P"][positive], -1 / (r["kappa"][positive] * r["q2"][positive])
        ok &= bool(positive.mean() > 0.5 and np.all(np.isfinite(det)) and np.allclose(det, expected, rtol=1e-9, atol=0))
        ok &= bool(np.all(r["q2"][np.abs(r["q2"]) > FLOOR] > 0))
    dets = ", ".join(f"|det P| ≤ {np.max(np.abs(r['det_P'])):.3g}" for r in group)
    return Claim(f"{name}: P stays regular (q₂ > 0, det P = −1/(κ q₂) finite)", bool(ok),
                 dets + " - finite, but growing as 1/(κ q₂) while the arm nears the path: why the paper must switch there")


CLAIMS = (errors_vanish, s_reaches_s_d, normal_errors_positive, larger_gain_faster, paper_matrix_regular)


def claims(cases: dict[str, list[Run]]) -> list[Claim]:
    """Every claim for every parametrisation: cases = {"linear": [Run, ...], "quadratic": [...]}."""
    return [claim(name, group) for name, group in cases.items() for claim in CLAIMS]
