"""The time-optimal s_d of `[reference] s_d = "time-optimal"` (TOPP-RA by toppra, control._time_optimal):
its duration against an independent brute force (the maximum velocity curve by bisection at each
grid point, then a forward and a backward pass, written plainly in NumPy with the model's M, C, D),
the theory's scaling of the limits, the piecewise-quadratic s_d's derivatives, the closed loop at
the limits with a matched model, and the bad input."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

import pathfollow  # noqa: F401  (64-bit floats)
from pathfollow.cli import app
from pathfollow.control import Limits, TimeOptimal, nominal_path, plan
from pathfollow.scenario import ScenarioError, build, load_scenario
from pathfollow.simulation import initial_state

from support import one_error_line

RTR_LINE = """
name = "rtr-line-fastest"
[robot]
model = "rtr"
{robot}
[path]
type = "line"
start = [1.2, -0.5, 0.2]
end = [1.2, 0.8, 1.0]
[reference]
s_d = "time-optimal"
{reference}
[controller]
kp = 0.5
kd = 50.0
[initial]
s0 = 0.0
offset = [0.0, 0.0]
[simulation]
t_end = 4.0
output_dt = 0.01
{extra}
"""
LIMITS = 'velocity_limit = [1.0, 0.5, 1.0]\nacceleration_limit = 2.0\ntorque_limit = [100.0, 600.0, 100.0]\n'


def _scenario(tmp_path, reference=LIMITS, robot="", extra="", name="s.toml"):
    path = tmp_path / name
    path.write_text(RTR_LINE.format(reference=reference, robot=robot, extra=extra))
    return str(path)


def brute_force(model, path, vel=None, acc=None, tau=None):
    """(duration, x = s'^2 per grid point), independently of toppra and of control._time_optimal:
    |theta'_j| s' <= vel_j in closed form; |theta'_j s'' + theta''_j s'^2| <= acc_j and
    |M theta' s'' + (M theta'' + C(theta, theta') theta') s'^2 + D| <= tau_j as rows
    |a s'' + b x + c| <= h; the largest feasible x at each point by bisection (the maximum
    velocity curve), then x_{i+1} <= x_i + 2 ds u_max(i, x_i) forward from rest and
    x_i <= x_{i+1} - 2 ds u_min(i+1, x_{i+1}) backward to rest."""
    th, d1, d2, s = (jnp.asarray(x) for x in (path.theta, path.dtheta, path.ddtheta, path.s))
    M = np.asarray(jax.vmap(model.mass_matrix)(th))
    Cv = np.asarray(jax.vmap(lambda q, v: model.coriolis(q, v) @ v)(th, d1))
    g = np.asarray(jax.vmap(model.gravity)(th))
    d1, d2, s = np.asarray(d1), np.asarray(d2), np.asarray(s)
    rows = []
    if acc is not None:
        rows.append((d1, d2, np.zeros_like(d1), np.broadcast_to(acc, d1.shape)))
    if tau is not None:
        rows.append((np.einsum("kij,kj->ki", M, d1), np.einsum("kij,kj->ki", M, d2) + Cv, g,
                     np.broadcast_to(tau, d1.shape)))
    A, B, C, H = (np.concatenate(r, axis=1) for r in zip(*rows))
    xv = np.full(len(s), 1e6)
    if vel is not None:
        with np.errstate(divide="ignore"):
            xv = np.minimum(xv, np.min(np.where(np.abs(d1) > 0, (vel / np.abs(d1)) ** 2, np.inf), axis=1))

    def u_bounds(i, x):
        a, lo_r, hi_r = A[i], -H[i] - C[i] - B[i] * x, H[i] - C[i] - B[i] * x
        lo, hi = -np.inf, np.inf
        for aj, l, h in zip(a, lo_r, hi_r):
            if abs(aj) < 1e-12:
                if l > 0 or h < 0:
                    return np.inf, -np.inf
                continue
            l, h = (l / aj, h / aj) if aj > 0 else (h / aj, l / aj)
            lo, hi = max(lo, l), min(hi, h)
        return lo, hi

    mvc = np.empty(len(s))
    for i in range(len(s)):
        lo_x, hi_x = 0.0, xv[i]
        if np.less_equal(*u_bounds(i, hi_x)):
            mvc[i] = hi_x
            continue
        for _ in range(60):
            mid = 0.5 * (lo_x + hi_x)
            lo_x, hi_x = (mid, hi_x) if np.less_equal(*u_bounds(i, mid)) else (lo_x, mid)
        mvc[i] = lo_x
    ds, x = np.diff(s), mvc.copy()
    x[0] = 0.0
    for i in range(len(s) - 1):
        x[i + 1] = min(x[i + 1], x[i] + 2 * ds[i] * u_bounds(i, x[i])[1])
    x[-1] = 0.0
    for i in range(len(s) - 2, -1, -1):
        x[i] = min(x[i], x[i + 1] - 2 * ds[i] * u_bounds(i + 1, x[i + 1])[0])
    v = np.sqrt(np.maximum(x, 0.0))
    return float(np.sum(2 * ds / (v[:-1] + v[1:]))), x


@pytest.fixture(scope="module")
def rtr_line(tmp_path_factory):
    """The RTR's loop on the line, its model, kinematic law, the on-path start and the path length."""
    b = build(*load_scenario(_scenario(tmp_path_factory.mktemp("rtr"))))
    loop = b.loop
    kin, model = loop.controller.kinematic, loop.controller.model
    start = initial_state(loop, s0=0.0, u0=0.0, offset=[0.0, 0.0])
    length = float(kin.frame.curve.length())
    return dict(built=b, kin=kin, model=model, theta0=start.plant.theta, u0=start.u, length=length)


def _path(rtr, points):
    return nominal_path(rtr["kin"], rtr["model"], rtr["theta0"], rtr["u0"], 0.0, rtr["length"], points)


def test_the_nominal_path_is_on_the_path(rtr_line):
    """theta(s) puts the tool at r(s), and theta'(s) is its rate: J theta' = T (the kinematic law at
    zero error, independent of the toppra part)."""
    path, model, frame = _path(rtr_line, 50), rtr_line["model"], rtr_line["kin"].frame
    p = np.asarray(jax.vmap(model.fk)(jnp.asarray(path.theta)))
    r = np.asarray(jax.vmap(frame.curve.position)(jnp.asarray(path.s)))  # a line: u = s
    np.testing.assert_allclose(p, r, atol=1e-9)
    T = (r[-1] - r[0]) / np.linalg.norm(r[-1] - r[0])
    Jd = np.einsum("kij,kj->ki", np.asarray(jax.vmap(model.jacobian)(jnp.asarray(path.theta))), path.dtheta)
    np.testing.assert_allclose(Jd, np.broadcast_to(T, Jd.shape), atol=1e-9)


@pytest.mark.parametrize("case", ["velocity+acceleration", "velocity+torque", "all"])
def test_the_duration_agrees_with_a_brute_force_on_a_fine_grid(rtr_line, case):
    """toppra's duration (400 grid points) within 1 % of the brute force's (3000 points)."""
    vel, acc, tau = np.array([1.0, 0.5, 1.0]), np.array([2.0, 2.0, 2.0]), np.array([100.0, 600.0, 100.0])
    lim = {"velocity+acceleration": dict(velocity=vel, acceleration=acc),
           "velocity+torque": dict(velocity=3 * vel, torque=tau), "all": dict(velocity=vel, acceleration=acc, torque=tau)}[case]
    model = rtr_line["model"]
    s_d = plan(model, _path(rtr_line, 400), Limits(**lim))
    T, _ = brute_force(model, _path(rtr_line, 3000), lim.get("velocity"), lim.get("acceleration"), lim.get("torque"))
    assert float(s_d.t_final) == pytest.approx(T, rel=0.01)
    kinds = {seg["constraint"] for seg in s_d.segments()}
    assert kinds <= {"velocity", "acceleration", "torque", "none"} and kinds & {"acceleration", "torque"}


def test_halving_every_limit_follows_the_theory(rtr_line):
    """Every limit x 1/2: where the joint velocities bind, s' halves (that stretch takes twice as
    long); where the torques bind and gravity does not enter (the RTR with g = 0), x = s'^2 halves
    (s' / sqrt 2: a torque-bound stretch takes sqrt 2 as long); the whole duration between."""
    import equinox as eqx

    model = eqx.tree_at(lambda m: m.g, rtr_line["model"], 0.0)
    path = _path(rtr_line, 400)
    lim = Limits(velocity=np.array([1.5, 0.75, 1.5]), torque=np.array([100.0, 600.0, 100.0]))
    full, half = plan(model, path, lim), plan(model, path, lim.scaled(0.5))
    v_full, v_half = np.asarray(full.v), np.asarray(half.v)
    kind_f, kind_h = np.asarray(full.active_kind), np.asarray(half.active_kind)
    both = lambda k: np.flatnonzero((kind_f[:-1] == k) & (kind_f[1:] == k) & (kind_h[:-1] == k) & (kind_h[1:] == k)) + 1  # noqa: E731
    vel, tor = both(1), both(3)
    assert len(vel) > 20 and len(tor) > 20
    np.testing.assert_allclose(v_half[vel] / v_full[vel], 0.5, rtol=1e-6)
    np.testing.assert_allclose(v_half[tor] / v_full[tor], 1 / np.sqrt(2), rtol=2e-3)
    ratio = float(half.t_final / full.t_final)
    assert np.sqrt(2) - 1e-3 < ratio < 2 + 1e-3


def test_the_piecewise_quadratic_s_d_and_its_exact_derivatives():
    """s_d passes through the grid with s' = sqrt(x) there and the constant s'' in between (grad of
    the JAX function against the grid's numbers); at rest at both ends and after t_final."""
    s = np.linspace(0.0, 1.0, 11)
    x = np.concatenate([[0.0], 0.3 + 0.1 * np.sin(np.arange(9)), [0.0]])
    f = TimeOptimal.from_grid(s, x)
    t = np.asarray(f.t)
    np.testing.assert_allclose(np.asarray(jax.vmap(f)(jnp.asarray(t))), s, atol=1e-14)
    v = np.asarray(jax.vmap(jax.grad(f))(jnp.asarray(t[:-1])))
    np.testing.assert_allclose(v, np.sqrt(x[:-1]), atol=1e-12)
    mid = 0.5 * (t[1:] + t[:-1])
    a = np.asarray(jax.vmap(jax.grad(jax.grad(f)))(jnp.asarray(mid)))
    np.testing.assert_allclose(a, np.diff(x) / (2 * np.diff(s)), atol=1e-12)
    assert float(f(t[-1] + 1.0)) == pytest.approx(1.0) and float(jax.grad(f)(t[-1] + 1.0)) == 0.0
    assert f.switching_times() == pytest.approx(list(t[1:]))


@pytest.mark.slow
def test_the_closed_loop_keeps_within_every_limit_on_the_path(tmp_path):
    """The RTR on the line at the time-optimal s_d, the plant clipping at the same torque limits
    and the model matched: every limit's peak fraction <= 1 + 1e-6, no torque saturated, the path
    errors below 1e-6 m, done (completed) just after the plan's duration."""
    from pathfollow.io import summarize

    b = build(*load_scenario(_scenario(tmp_path, extra="[plant]\ntorque_limit = [100.0, 600.0, 100.0]")))
    r = b.simulate()
    assert r.outcome_name == "completed"
    summary = summarize(r, scenario_name="x", state0=b.state0, loop=b.loop, scenario=b.scenario)
    duration = summary["time_optimal"]["duration"]
    assert duration - 1e-9 <= r.t_final < duration + 0.5
    fractions = summary["limit_fraction"]
    peaks = [v for kind in ("velocity", "acceleration", "torque") for v in fractions[kind].values()]
    assert max(peaks) <= 1 + 1e-6 and max(peaks) > 0.9  # at the (safety-scaled) limits, not past them
    assert all(v == 0.0 for v in summary["saturated_fraction"].values())
    assert max(summary["peak"].values()) < 1e-6


@pytest.mark.parametrize(("reference", "robot", "key", "words"), [
    ('velocity_limit = [1.0, 0.0, 1.0]\ntorque_limit = 100.0', "", "velocity_limit", ["must be > 0"]),
    ('acceleration_limit = -1.0\ntorque_limit = 100.0', "", "acceleration_limit", ["must be > 0"]),
    ('acceleration_limit = 1.0\ntorque_limit = 100.0', "", "velocity_limit", ['"model"', "no velocity limits"]),
    ('velocity_limit = 1.0\nacceleration_limit = 1.0', "", "torque_limit", ['"model"', "no effort limits"]),
    ('velocity_limit = 1.0\ntorque_limit = "none"', "", "acceleration_limit", ["acceleration or torque"]),
    ('velocity_limit = 1.0\ntorque_limit = [100.0, 100.0, 100.0]', "", "torque_limit", ["infeasible", "s = 0 m", "joint 2"]),
    ('velocity_limit = 1.0\ntorque_limit = 100.0\nrate = 1.0', "", "rate", ["not used"]),
])
def test_bad_limits_are_errors(tmp_path, reference, robot, key, words):
    with pytest.raises(ScenarioError) as err:
        build(*load_scenario(_scenario(tmp_path, reference=reference, robot=robot)))
    assert key in (err.value.key or "") or key in str(err.value)
    for w in words:
        assert w in str(err.value), str(err.value)


def test_a_path_without_an_end_is_an_error(tmp_path):
    """A closed path has no end to arrive at rest; a helix needs s_end."""
    closed = tmp_path / "closed.toml"
    closed.write_text(RTR_LINE.format(reference=LIMITS, robot="", extra="").replace(
        'type = "line"\nstart = [1.2, -0.5, 0.2]\nend = [1.2, 0.8, 1.0]',
        'type = "waypoints"\nclosed = true\npoints = [[1.2, -0.5, 0.2], [1.4, 0.0, 0.5], [1.2, 0.5, 0.2], [1.0, 0.0, 0.4]]'))
    with pytest.raises(ScenarioError, match="closed"):
        build(*load_scenario(str(closed)))
    helix = tmp_path / "helix.toml"
    helix.write_text(RTR_LINE.format(reference=LIMITS, robot="", extra="").replace(
        'type = "line"\nstart = [1.2, -0.5, 0.2]\nend = [1.2, 0.8, 1.0]', 'type = "helix"'))
    with pytest.raises(ScenarioError, match="s_end"):
        build(*load_scenario(str(helix)))


def test_the_command_line_says_an_infeasible_plan_in_one_line(tmp_path):
    scenario = _scenario(tmp_path, reference='velocity_limit = 1.0\ntorque_limit = [100.0, 100.0, 100.0]')
    res = CliRunner().invoke(app, ["run", scenario, "--out", str(tmp_path / "out")])
    one_error_line(res, "[reference] torque_limit", "infeasible", "joint 2")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.long  # the Panda's plan and closed loop: minutes on 2 cores
def test_the_weld_seam_is_done_faster_than_with_the_trapezoidal_profile_and_within_every_limit():
    """weld-seam-fastest against the bundled weld-seam's trapezoidal profile (its Profile's end
    time): faster, no limit exceeded (peak fractions <= 1 + 1e-6), no torque clipped, the path
    errors below 1e-6 m (started on the path), ended completed; every limit x 1/2 makes the plan
    between sqrt 2 and 2 times slower, its velocity-bound grid points exactly half as fast."""
    from pathfollow.io import summarize

    trapezoid = build(*load_scenario("weld-seam")).loop.controller.kinematic.reference.s_d
    b = build(*load_scenario("weld-seam-fastest"))
    r = b.simulate()
    assert r.outcome_name == "completed"
    summary = summarize(r, scenario_name="weld-seam-fastest", state0=b.state0, loop=b.loop, scenario=b.scenario)
    duration = summary["time_optimal"]["duration"]
    assert duration < 0.5 * float(trapezoid.t_final)
    fractions = summary["limit_fraction"]
    peaks = [v for kind in ("velocity", "acceleration", "torque") for v in fractions[kind].values()]
    assert max(peaks) <= 1 + 1e-6
    assert all(v == 0.0 for v in summary["saturated_fraction"].values())
    assert max(summary["peak"].values()) < 1e-6
    # halving every limit, on the same nominal path: the torques cannot be halved (gravity needs
    # 43.55 N m of joint 2 at s = 0.345 m, half its effort limit is 43.5), an infeasible plan naming
    # the joint; with the velocities and accelerations halved (the plan never touches the torques),
    # velocity-bound grid points are exactly half as fast and acceleration-bound ones 1/sqrt 2
    s_d, loop = b.loop.controller.kinematic.reference.s_d, b.loop
    from pathfollow.control import Limits as L
    from pathfollow.control import TimeOptimalError

    lim = L(velocity=np.asarray(s_d.velocity_limit), acceleration=np.asarray(s_d.acceleration_limit),
            torque=np.asarray(s_d.torque_limit), safety=float(s_d.safety))
    start = initial_state(loop, s0=0.0, u0=0.0, offset=[0.0, 0.0])
    path = nominal_path(loop.controller.kinematic, loop.controller.model, start.plant.theta, start.u,
                        float(s_d.s0), float(s_d.s1), len(np.asarray(s_d.s)))
    with pytest.raises(TimeOptimalError, match="joint 2"):
        plan(loop.controller.model, path, dataclasses.replace(lim.scaled(0.5), safety=1.0))
    half_lim = dataclasses.replace(lim.scaled(0.5), torque=lim.torque)
    full, half = plan(loop.controller.model, path, lim), plan(loop.controller.model, path, half_lim)
    assert float(full.t_final) == pytest.approx(duration, rel=1e-9)
    assert np.sqrt(2) - 1e-3 < float(half.t_final / full.t_final) < 2 + 1e-3
    kf, kh = np.asarray(full.active_kind), np.asarray(half.active_kind)
    assert not np.any(kf == 3) and not np.any(kh == 3)
    ratio = np.asarray(half.v)[1:-1] / np.asarray(full.v)[1:-1]  # at the interior grid points
    both = lambda kind: (kf[:-1] == kind) & (kf[1:] == kind) & (kh[:-1] == kind) & (kh[1:] == kind)  # noqa: E731
    assert both(1).sum() > 10 and both(2).sum() > 10
    np.testing.assert_allclose(ratio[both(1)], 0.5, rtol=1e-5)  # toppra solves to about 1e-6
    # acceleration-bound: between the two (a stretch that starts from a velocity-bound point starts
    # from a quarter of x), and 1/sqrt 2 on the first stretch, from rest
    assert np.all((ratio[both(2)] > 0.5 - 1e-6) & (ratio[both(2)] < 1 / np.sqrt(2) + 1e-3))
    first = np.flatnonzero(~both(2))[0]
    assert first > 5
    np.testing.assert_allclose(ratio[:first], 1 / np.sqrt(2), rtol=1e-3)
