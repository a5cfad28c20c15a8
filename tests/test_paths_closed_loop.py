"""Issue 9 end to end: the RTR follows paths where the Serret-Frenet frame does not exist (a
straight line, an inflection point) and a closed spline, with the rotation-minimizing frame; the
distance to the curve is measured independently of our frame and projection."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import make_interp_spline
from scipy.optimize import minimize_scalar

from support import run_scenario

pytestmark = pytest.mark.slow  # whole closed-loop runs


def _decay_rate(t, x, after):
    keep = (t > after) & (np.abs(x) > 1e-10)
    return np.polyfit(t[keep], np.log(np.abs(x[keep])), 1)[0]


def _distance_to(position, p, u_grid):
    """min_u |p - r(u)| for each p: nearest sample of a dense grid, then a bounded scalar search."""
    samples = np.stack([position(u) for u in u_grid])
    h = u_grid[1] - u_grid[0]
    out = []
    for point in p:
        i = int(np.argmin(np.sum((samples - point) ** 2, axis=1)))
        res = minimize_scalar(lambda u: np.sum((position(u) - point) ** 2), bounds=(u_grid[i] - h, u_grid[i] + h),
                              method="bounded", options={"xatol": 1e-13})
        out.append(np.sqrt(res.fun))
    return np.asarray(out)


def test_a_straight_line_followed_to_rest_at_its_end():
    """Line + trapezoidal profile: distance to the line and s - s_d decay as exp(-K_p t), the
    integrated s is the projection's arc length, and the run ends completed on arrival (|e| < 1e-6
    after the profile has come to rest) - not at t_end."""
    b, r = run_scenario("line")
    assert r.status == "done" and r.reason is None, r.reason
    profile = b.loop.controller.kinematic.reference.s_d
    assert float(profile.t_final) <= r.t_final < b.scenario.simulation.t_end
    a, z = np.asarray(b.scenario.path.start), np.asarray(b.scenario.path.end)
    d = (z - a) / np.linalg.norm(z - a)
    p = np.asarray(r.signals.kinematics.p)
    distance, along = np.linalg.norm(np.cross(p - a, d), axis=1), (p - a) @ d
    np.testing.assert_allclose(np.asarray(r.states.s), along, atol=1e-9)
    kp = float(np.asarray(b.loop.controller.kinematic.kp)[1])
    assert distance[0] > 0.05 and distance[-1] < 1e-6 and np.linalg.norm(np.asarray(r.signals.e)[-1]) < 1e-6
    assert abs(_decay_rate(r.t, distance, 8.0) + kp) < 1e-3 * kp
    assert abs(_decay_rate(r.t, along - np.asarray(r.signals.s_d), 8.0) + kp) < 1e-3 * kp
    assert np.asarray(r.signals.s_d)[-1] == pytest.approx(np.linalg.norm(z - a), abs=1e-12)


def test_a_linear_reference_stops_at_the_end_of_an_open_path():
    b, r = run_scenario("line", ["reference.s_d=linear", "reference.rate=0.1", "simulation.t_end=40"])
    length = float(np.linalg.norm(np.subtract(b.scenario.path.end, b.scenario.path.start)))
    assert r.status == "stopped" and r.event == "path_end", r.reason
    assert r.t_final == pytest.approx(length / 0.1, abs=1e-6) and f"L = {length:.6g} m" in r.reason


def _inflection_position(u):
    return np.array([1.2 + 0.1 * np.sin(3 * u - 2), u - 0.75, 0.4 + 0.2 * u])


def test_the_rotation_minimizing_frame_passes_an_inflection_point():
    """The curve's curvature vanishes at u = 2/3, where a Frenet run stops: the rotation-minimizing
    run passes it and the distance to the curve decays as exp(-K_p t) all along."""
    b, r = run_scenario("inflection")
    assert r.status == "done", r.reason
    u = np.asarray(r.states.u)
    assert u[0] < 2 / 3 < u[-1]
    distance = _distance_to(_inflection_position, np.asarray(r.signals.kinematics.p)[::5], np.linspace(-0.5, 2.5, 3001))
    kp = float(np.asarray(b.loop.controller.kinematic.kp)[1])
    assert distance[-1] < 1e-6 and abs(_decay_rate(r.t[::5], distance, 8.0) + kp) < 1e-3 * kp
    np.testing.assert_allclose(distance, np.hypot(np.asarray(r.signals.e)[::5, 1], np.asarray(r.signals.e)[::5, 2]),
                               atol=1e-9)
    # (a Frenet run stops at such a zero: tests/test_simulation.py::test_stops_where_the_curvature_vanishes)


@pytest.mark.long
def test_a_closed_waypoint_loop_followed_to_a_micrometre():
    """A periodic quintic spline through 7 points, followed past its seam to |e| < 1e-6 m; the
    distance to the spline (rebuilt with scipy from the points, projected in numpy) matches."""
    b, r = run_scenario("waypoints", ["reference.rate=0.25"])
    assert r.status == "done", r.reason
    curve = b.loop.frame.curve
    points = np.asarray(b.scenario.path.points)
    closed = np.vstack([points, points[:1]])
    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
    spline = make_interp_spline(knots, closed, k=5, bc_type="periodic")
    assert float(np.asarray(r.states.s)[-1]) > curve.length()  # past the seam: more than one lap
    p = np.asarray(r.signals.kinematics.p)[::10]
    grid = np.linspace(0.0, knots[-1], 4001)
    distance = _distance_to(lambda u: spline(np.mod(u, knots[-1])), p, grid)
    assert np.max(np.abs(np.asarray(r.signals.e)[-1])) < 1e-6 and distance[-1] < 1e-6
    np.testing.assert_allclose(distance, np.hypot(np.asarray(r.signals.e)[::10, 1], np.asarray(r.signals.e)[::10, 2]),
                               atol=1e-8)

