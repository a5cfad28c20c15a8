"""The paper's claims about its Figures 5-12 (section 5), as tests that could fail, on the six
cases solved in one batch exactly as `pathfollow reproduce` solves them."""

import numpy as np
import pytest

from pathfollow.io import time_to_tolerance
from pathfollow.scenario import build
from pathfollow.scenario.paper import GAINS, paper_cases
from pathfollow.simulation import simulate, simulate_batch


@pytest.fixture(scope="module")
def six():
    cases = paper_cases()
    built = [build(s, label) for _, _, s, label in cases]
    sim = built[0].scenario.simulation
    results = simulate_batch([b.loop for b in built], [b.y0 for b in built], sim.t_end, sim.output_dt,
                             rtol=sim.rtol, atol=sim.atol, limits=[b.limits for b in built])
    return [(figs.parametrisation, kp, b, r) for (figs, kp, _, _), b, r in zip(cases, built, results)]


def test_six_cases_in_figure_order(six):
    assert [(p, kp) for p, kp, _, _ in six] == [(p, kp) for p in ("linear", "quadratic") for kp in GAINS]
    assert all(r.status == "done" and r.t_final == 300 for *_, r in six)


def test_the_batch_equals_single_runs(six):
    _, _, b, r = six[4]  # quadratic, K_p = 0.05
    single = simulate(b.loop, b.y0, **b.simulate_kwargs())
    for k in ("e_s", "e_2", "e_3"):
        np.testing.assert_allclose(r[k], single[k], rtol=0, atol=1e-10)


def test_tracking_errors_go_to_zero(six):
    for p, kp, _, r in six:
        start = max(abs(r[k][0]) + abs(r.peak(k)) for k in ("e_2", "e_3"))
        for k in ("e_s", "e_2", "e_3"):
            bound = 0.11 * np.exp(-kp * 300) + 1e-9  # e(0) ~ 0.1 m decaying at K_p
            assert abs(r.final(k)) < 10 * bound, (p, kp, k, r.final(k))
        assert start > 0.1


def test_s_tends_to_s_d(six):
    for p, kp, _, r in six:
        gap = np.abs(r["s"] - r["s_d"])
        assert gap[-1] < 0.01 * gap.max(), (p, kp, gap[-1])
        late = r.t >= 100
        assert np.all(np.diff(gap[late]) < 1e-12) or gap[-1] < 1e-9, (p, kp)  # still closing


FLOOR = 1e-9  # 10 x atol: below it the sign of e is solver noise (e2 ~ 0.1 exp(-0.1 t) is 1e-14 at 300 s)


def test_e2_and_e3_stay_positive(six):
    for p, kp, _, r in six:
        for k in ("e_2", "e_3"):
            e = r[k]
            below = np.nonzero(np.abs(e) < FLOOR)[0]
            before = e[: below[0]] if below.size else e
            assert np.all(before > 0) and e.min() > -FLOOR, (p, kp, k, e.min())
            assert len(before) > 0.5 * len(e)


def test_a_larger_kp_converges_faster(six):
    for p in ("linear", "quadratic"):
        group = [r for pp, _, _, r in six if pp == p]
        for k in ("e_2", "e_3", "e_s"):
            times = [time_to_tolerance(r.t, r[k], 1e-3) for r in group]
            assert all(t is not None for t in times), (p, k)
            assert times[0] > times[1] > times[2], (p, k, times)


def test_p_stays_regular_while_q2_positive(six):
    for p, kp, _, r in six:
        positive = r["q2"] > FLOOR
        assert positive.mean() > 0.5
        np.testing.assert_allclose(r["det_P"][positive], -1 / (0.5 * r["q2"][positive]), rtol=1e-9)
        assert np.all(np.isfinite(r["det_P"][positive]))
