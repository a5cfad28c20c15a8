"""Issue 21: summary.json's `reference` says s_d as the scenario writes it (a linear s_d is built
as a quadratic, so that the two batch together, and was reported as "quadratic")."""

import pytest

from pathfollow.io._summary import describe_path
from pathfollow.scenario import build, load_scenario

FORMULA = "0.05*t + 0.01*sin(t)"


@pytest.mark.parametrize("name, overrides, expected", [
    ("paper-linear", [], {"s_d": "linear", "rate": 0.1}),
    ("paper-linear", ["reference.rate=0.07"], {"s_d": "linear", "rate": 0.07}),
    ("paper-quadratic", [], {"s_d": "quadratic", "c0": 0.0, "c1": 0.1, "c2": -0.0001}),
    ("paper-linear", [f"reference.s_d='{FORMULA}'"], {"s_d": FORMULA}),
    ("line", [], {"s_d": "profile", "s0": 0.0, "v_max": 0.1, "a_max": 0.05, "tolerance": 1e-6}),
], ids=["linear", "linear rate", "quadratic", "formula", "profile"])
def test_reference_is_what_the_scenario_writes(name, overrides, expected):
    built = build(*load_scenario(name, overrides))
    reference = describe_path(built.loop, built.scenario)["reference"]
    assert reference["s_d"] == built.scenario.reference.s_d == expected["s_d"]
    if expected["s_d"] == "profile":  # and where it ends: the end of the line, at t_final
        assert reference["s1"] == pytest.approx(describe_path(built.loop)["path"]["length"]) and reference["t_final"] > 0
        reference = {k: v for k, v in reference.items() if k in expected}
    assert reference == pytest.approx(expected) if len(expected) > 1 else reference == expected


def test_without_the_scenario_the_loop_says_what_it_has():
    """A library user's loop (summarize without `scenario`): a linear s_d is the quadratic it is
    built as; a formula is its text."""
    built = build(*load_scenario("paper-linear"))
    assert describe_path(built.loop)["reference"] == {"s_d": "quadratic", "c0": 0.0, "c1": 0.1, "c2": 0.0}
    built = build(*load_scenario("paper-linear", [f"reference.s_d='{FORMULA}'"]))
    assert describe_path(built.loop)["reference"] == {"s_d": FORMULA}
