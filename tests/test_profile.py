"""The trapezoidal profile s_d(t) of `[reference] s_d = "profile"`: from s0 to s1, starting and
ending at rest, within v_max and a_max - checked against the profile integrated independently
from its acceleration."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

import pathfollow  # noqa: F401  (64-bit floats)
from pathfollow.control import Profile


def _derivatives(profile, t):
    d1 = jax.vmap(jax.grad(profile))(t)
    d2 = jax.vmap(jax.grad(jax.grad(profile)))(t)
    return np.asarray(jax.vmap(profile)(t)), np.asarray(d1), np.asarray(d2)


@pytest.mark.parametrize(("s0", "s1", "v_max", "a_max", "cruises"), [
    (0.1, 1.0, 0.2, 0.5, True),     # reaches v_max: accelerate, cruise, decelerate
    (0.0, 0.05, 0.2, 0.5, False),   # too short for v_max: a triangle
    (2.0, 0.5, 0.3, 1.0, True),     # backwards
])
def test_starts_and_ends_at_rest_within_the_limits(s0, s1, v_max, a_max, cruises):
    p = Profile(jnp.asarray(s0), jnp.asarray(s1), jnp.asarray(v_max), jnp.asarray(a_max))
    t_f = float(p.t_final)
    edges = [0.0, *p.switching_times()]
    assert len(edges) == (4 if cruises else 3) and edges[-1] == pytest.approx(t_f)
    tn = np.union1d(np.linspace(0.0, t_f + 1.0, 20001), edges)  # the switching times are grid points
    t = jnp.asarray(tn)
    s, v, a = _derivatives(p, t)
    assert s[0] == pytest.approx(s0, abs=1e-15) and s[-1] == pytest.approx(s1, abs=1e-12)
    assert abs(v[0]) < 1e-15 and np.all(np.abs(v[tn >= t_f]) < 1e-12)
    assert np.max(np.abs(v)) <= v_max * (1 + 1e-12) and np.max(np.abs(a)) <= a_max * (1 + 1e-12)
    peak = np.max(np.abs(v))
    assert (peak == pytest.approx(v_max, rel=1e-9)) if cruises else (peak == pytest.approx(np.sqrt(abs(s1 - s0) * a_max), rel=1e-9))
    # independent: the acceleration is +-a_max or 0 between the switching times; integrate it twice
    # (exactly: piecewise constant on the grid's intervals, whose ends include the switching times)
    def acceleration(x):
        phases = [a_max, 0.0, -a_max] if cruises else [a_max, -a_max]
        return np.select([x < e for e in edges[1:]], phases, 0.0) * np.sign(s1 - s0)

    mid = 0.5 * (tn[1:] + tn[:-1])
    vel = np.concatenate([[0.0], np.cumsum(acceleration(mid) * np.diff(tn))])
    pos = s0 + cumulative_trapezoid(vel, tn, initial=0.0)
    acc = acceleration(tn)
    np.testing.assert_allclose(v, vel, atol=1e-12)
    np.testing.assert_allclose(s, pos, atol=1e-12)
    interior = np.all([np.abs(tn - e) > 1e-9 for e in edges], axis=0)
    np.testing.assert_allclose(a[interior], acc[interior], atol=1e-12)


@pytest.mark.parametrize("key", ["v_max", "a_max"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_non_positive_limits_are_errors(key, value):
    kwargs = dict(s0=0.0, s1=1.0, v_max=0.1, a_max=0.1)
    kwargs[key] = value
    with pytest.raises(ValueError, match=f"{key} must be > 0"):
        Profile(**kwargs)
