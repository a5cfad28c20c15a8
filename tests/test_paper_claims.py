"""The paper's claims about its Figures 5-12 (section 5) - the one definition in
`pathfollow.paper`, which report.md prints too - hold on the six cases solved in one batch
exactly as `pathfollow reproduce` solves them, and each claim fails on data that break it."""

import dataclasses

import numpy as np
import pytest

from pathfollow.paper import (
    CLAIMS,
    GAINS,
    Run,
    errors_vanish,
    larger_gain_faster,
    normal_errors_positive,
    paper_cases,
    paper_matrix_regular,
    s_reaches_s_d,
)
from pathfollow.scenario import build
from pathfollow.simulation import simulate, simulate_batch

from support import Columns

pytestmark = pytest.mark.slow  # whole closed-loop runs (left out by `make test-fast`)


@pytest.fixture(scope="module")
def six():
    cases = paper_cases()
    built = [build(s, label) for _, _, s, label in cases]
    results = simulate_batch([b.loop for b in built], [b.state0 for b in built], **built[0].simulate_kwargs())
    return [(figs.parametrisation, kp, b, r) for (figs, kp, _, _), b, r in zip(cases, built, results)]


def groups(six) -> dict[str, list[Run]]:
    out = {}
    for p, kp, _, r in six:
        out.setdefault(p, []).append(Run(kp, r))
    return out


def test_six_cases_in_figure_order(six):
    assert [(p, kp) for p, kp, _, _ in six] == [(p, kp) for p in ("linear", "quadratic") for kp in GAINS]
    assert all(r.status == "done" and r.t_final == 300 for *_, r in six)


def test_the_batch_equals_single_runs(six):
    _, _, b, r = six[4]  # quadratic, K_p = 0.05
    batch, single = Columns(r), Columns(simulate(b.loop, b.state0, **b.simulate_kwargs()))
    for k in ("e_s", "e_2", "e_3"):
        np.testing.assert_allclose(batch[k], single[k], rtol=0, atol=1e-10)


@pytest.mark.parametrize("claim", CLAIMS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("parametrisation", ["linear", "quadratic"])
def test_the_claim_holds(six, claim, parametrisation):
    c = claim(parametrisation, groups(six)[parametrisation])
    assert c.holds, (c.text, c.evidence)


def _edited(run: Run, **columns) -> Run:
    """A copy of `run` whose named columns are replaced (data that break a claim)."""
    out = dataclasses.replace(run)
    out.columns = {**run.columns, **columns}
    return out


def test_each_claim_fails_on_data_that_break_it(six):
    group = groups(six)["linear"]
    r = group[1]
    stuck = _edited(r, e_2=np.full_like(r["e_2"], 0.05))  # an error that never decays
    assert not errors_vanish("linear", [group[0], stuck, group[2]]).holds
    drifting = _edited(r, s=r["s"] + 0.01 * r.t / r.t[-1])  # s wanders off s_d at the end
    assert not s_reaches_s_d("linear", [group[0], drifting, group[2]]).holds
    negative = _edited(r, e_3=-r["e_3"])
    assert not normal_errors_positive("linear", [group[0], negative, group[2]]).holds
    assert not larger_gain_faster("linear", group[::-1]).holds  # K_p decreasing
    wrong_det = _edited(r, det_P=r["det_P"] * (1 + 1e-6))
    assert not paper_matrix_regular("linear", [group[0], wrong_det, group[2]]).holds
