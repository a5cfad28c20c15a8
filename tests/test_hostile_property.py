"""Issue 25's property-based round (Hypothesis): generated input is a result or one clear error.

- The formula grammar: any text built from the whitelist's pieces and from hostile ones (huge,
  tiny and malformed numbers, deep nesting, long chains, foreign tokens) either parses to a
  `Formula` - which then evaluates without raising and is the same structure when parsed again -
  or is an `ExpressionError` of one short line. Never another exception, never a hang (every
  size is bounded: `MAX_LENGTH`, `MAX_DEPTH`, `MAX_NODES`).
- The scenario schema (the long tier): a bundled scenario with a few keys replaced by generated
  values, run as a user runs it (`pathfollow run` in a new process, under a timeout), either runs
  (exit 0 or 3) or exits 2 with exactly one `error:` line and writes nothing; never exit 1, a
  traceback, a crash or a hang.
"""

from __future__ import annotations

import os
import subprocess
import sys

import jax.numpy as jnp
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pathfollow.scenario import MAX_NODES, ExpressionError, Formula, parse_expression

# -- the formula grammar ----------------------------------------------------------------------

NUMBERS = st.one_of(
    st.integers(min_value=0, max_value=10**6).map(str),
    st.floats(allow_nan=False, allow_infinity=False, min_value=0).map(repr),
    st.sampled_from(["1e400", "1e-400", "0", "0.0", "9" * 400, "1" + "0" * 5000, "1e308", "2.5e-320", ".5", "5."]),
)
ATOMS = st.one_of(NUMBERS, st.just("t"), st.just("pi"), st.sampled_from(["u", "x", "T", "nan", "inf", "e"]))
FUNCTIONS = st.sampled_from(["sin", "cos", "tan", "exp", "log", "sqrt", "abs", "open", "print", "__import__"])
OPERATORS = st.sampled_from(["+", "-", "*", "/", "**", "//", "%", "@", "<", ","])


def _expressions():
    return st.recursive(
        ATOMS,
        lambda inner: st.one_of(
            st.tuples(inner, OPERATORS, inner).map(lambda p: f"{p[0]} {p[1]} {p[2]}"),
            st.tuples(st.sampled_from(["-", "+", "--"]), inner).map(lambda p: f"{p[0]}{p[1]}"),
            st.tuples(FUNCTIONS, inner).map(lambda p: f"{p[0]}({p[1]})"),
            inner.map(lambda e: f"({e})"),
            st.tuples(inner, st.integers(1, 700)).map(lambda p: " + ".join([p[0]] * p[1])),  # long chains
            st.tuples(inner, st.integers(1, 150)).map(lambda p: "sin(" * p[1] + p[0] + ")" * p[1]),  # deep nesting
        ),
        max_leaves=12,
    )


HOSTILE_TEXT = st.one_of(_expressions(), st.text(max_size=60),
                         st.text(alphabet="t+-*/()0123456789.e pi", max_size=200))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(HOSTILE_TEXT, st.floats(min_value=-10, max_value=10))
def test_any_text_is_a_formula_or_one_short_expression_error(text, x):
    try:
        formula = parse_expression(text, "t")
    except ExpressionError as err:
        message = str(err)
        assert "\n" not in message and len(message) < 400, message
        return
    assert isinstance(formula, Formula) and len(formula.program) <= MAX_NODES
    assert parse_expression(text, "t") == formula and repr(parse_expression(text, "t")) == repr(formula)
    value = formula(jnp.asarray(x))  # evaluates (inf or nan at some t is the run's to report, not a crash)
    assert jnp.shape(jnp.asarray(value)) == ()  # a scalar function of t


# -- the scenario schema, run as a user runs it -------------------------------------------------

BASE = {
    "name": "hostile",
    "robot": {"model": "rtr"},
    "path": {"type": "helix", "radius": 1.0, "rise": 1.0},
    "reference": {"s_d": "linear", "rate": 0.1},
    "controller": {"formulation": "consistent", "kp": 0.05, "kd": 50.0},
    "initial": {"s0": 0.0, "offset": [0.1, 0.1]},
    "simulation": {"t_end": 2.0, "output_dt": 0.5},
}
#: the keys replaced, with the values they get (a mix of valid, odd and hostile ones)
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(min_value=-(10**30), max_value=10**30), st.booleans(),
    st.text(max_size=20), st.lists(st.floats(min_value=-2, max_value=2), max_size=4),
    st.sampled_from(["0.1*t", "1/0", "sin(t)**2", "t" + "*t" * 600, "waypoints", "segments", "points", "line",
                     "parametric", "frenet", "rotation-minimizing", "adaptive", "paper", "mujoco", "dh", "urdf",
                     "panda", "quadratic", "profile", "time-optimal", [], {}, [[0, 0, 0], [1, 0, 0]]]),
)
KEYS = st.sampled_from([
    ("robot", "model"), ("robot", "l2"), ("robot", "m3"), ("robot", "g"), ("robot", "file"), ("path", "type"),
    ("path", "radius"), ("path", "rise"), ("path", "points"), ("path", "x"), ("path", "frame"),
    ("reference", "s_d"), ("reference", "rate"), ("reference", "v_max"), ("controller", "kp"), ("controller", "kd"),
    ("controller", "law"), ("controller", "formulation"), ("initial", "offset"), ("initial", "theta"),
    ("initial", "s0"), ("simulation", "t_end"), ("simulation", "output_dt"), ("simulation", "max_steps"),
    ("control", "period"), ("plant", "engine"), ("plant", "mass_scale"), ("plant", "noise_theta"), ("task", "type"),
    ("nosuch", "key"), ("robot", "nosuch"),
])


@pytest.mark.long  # each example a new process (import, and a compile where the scenario is valid)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(KEYS, VALUES), min_size=1, max_size=3))
def test_a_generated_scenario_runs_or_is_one_line_of_bad_input(tmp_path_factory, changes):
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in BASE.items()}
    for (section, key), value in changes:
        data.setdefault(section, {})[key] = value
    folder = tmp_path_factory.mktemp("case")
    try:
        text = tomli_w.dumps(data)
    except (TypeError, ValueError):  # a value TOML cannot hold (nan in some writers): nothing to run
        return
    (folder / "s.toml").write_text(text)
    out = folder / "out"
    env = {k: v for k, v in os.environ.items() if not k.startswith("PATHFOLLOW_")}
    env["PATHFOLLOW_CACHE_DIR"] = str(tmp_path_factory.getbasetemp() / "cache")
    proc = subprocess.run([sys.executable, "-m", "pathfollow.cli", "run", str(folder / "s.toml"), "--out", str(out),
                           "--no-view"], capture_output=True, text=True, timeout=300, env=env)
    assert "Traceback" not in proc.stderr, proc.stderr
    assert proc.returncode in (0, 2, 3), (changes, proc.returncode, proc.stderr)
    if proc.returncode == 2:
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), (changes, proc.stderr)
        assert not out.exists()


@pytest.mark.parametrize("n", [700, 3000])
def test_a_refused_node_too_deep_to_print_is_one_short_error(n):
    """A comparison around a long + chain (one level for MAX_DEPTH, hundreds for ast.unparse's
    recursion; found by the property above in CI): one short ExpressionError, no RecursionError."""
    with pytest.raises(ExpressionError) as err:
        parse_expression("(" + " + ".join(["t"] * n) + ") < 1", "t")
    assert "\n" not in str(err.value) and len(str(err.value)) < 400
