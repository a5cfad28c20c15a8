"""The free foot point (`[path] projection = "free"`, issue 23): the non-orthogonal
Serret-Frenet parametrization. Its kinematics q' = Q^T p' - s' c(q) against automatic
differentiation of q = Q^T (p - r(s)) itself; the law's error rates at any state; runs whose
errors follow the closed-form solutions and the Lyapunov bound of docs/path-kinematics.md; the
distance to the path by an independent bounded search on the curve; the free and the orthogonal
forms against each other inside the tube; the start check and the stops without the tube; bad
input."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.geometry import FreeFoot, FrenetFrame, Helix, OrthogonalFoot, RotationMinimizingFrame, parameter_at_arc_length
from pathfollow.scenario import build, build_loop, load_scenario
from pathfollow.simulation import LoopState, check_start, simulate

from support import one_error_line

# the paper's RTR on a tighter helix (radius 0.5 m, rise 0.1 m/rad: kappa = 1.92 1/m, the tube
# 0.47 m), stiff enough that the dynamic transient is short: the normal tier's runs
RTR = ["path.radius=0.5", "path.rise=0.1", "controller.kp=[2.0, 1.5, 1.0]", "controller.kd=400",
       "reference.rate=0.05", "simulation.output_dt=0.05"]
FAR = ["initial.offset=[-0.6, 0.5]"]  # kappa |q| = 1.5: far outside the tube
NEAR = ["initial.offset=[0.1, 0.05]"]  # kappa |q| = 0.21
FREE = ["path.projection=free", "path.projection_gain=0.7"]
runner = CliRunner()


def _run(scenario, sets, out):
    return runner.invoke(app, ["run", scenario, "--out", str(out), "--no-view", *sum((["--set", s] for s in sets), [])])


def _helix(a, b):
    """The scenario's helix r(u) by arc length (geometry.Helix) and r'(u), written out with NumPy."""
    c = np.hypot(a, b)
    return (lambda u: np.array([a * np.cos(u / c), a * np.sin(u / c), b * u / c]),
            lambda u: np.array([-a * np.sin(u / c), a * np.cos(u / c), b]) / c)


def _far_start_curve():
    """far-start's path (the formulas of its scenario file) and r'(u), with NumPy."""
    return (lambda u: np.array([0.55 - 0.05 * np.cos(u), -0.05 * np.sin(u), 0.48 + 0.01 * u]),
            lambda u: np.array([0.05 * np.sin(u), -0.05 * np.cos(u), 0.01]))


def distance_to_curve(curve, p, lo, hi, n=4001):
    """min |p - r(u)| over u in [lo, hi], independent of the loop's foot point: the nearest of n
    samples, then the root of (r'(u), r(u) - p) between its neighbours (Brent's method; the
    distance itself is too flat at its minimum to locate a foot point to better than 1e-8)."""
    r, dr = curve
    us = np.linspace(lo, hi, n)
    d = np.linalg.norm(np.stack([r(u) for u in us]) - p, axis=1)
    i = int(np.argmin(d))
    a, b = us[max(i - 1, 0)], us[min(i + 1, n - 1)]
    g = lambda u: float(dr(u) @ (r(u) - p))  # noqa: E731
    if g(a) * g(b) >= 0:
        return float(d[i])
    return min(float(np.linalg.norm(r(brentq(g, a, b, xtol=1e-15, rtol=1e-15)) - p)), float(d[i]))


# -- the kinematics, at points (no run) -------------------------------------------------------------
@pytest.mark.parametrize("frame_kind", ["frenet", "rotation-minimizing"])
def test_the_offsets_rate_is_the_derivative_of_the_offsets(frame_kind):
    """q = Q^T (p - r(s)) differentiated by forward mode along (p', u', the frame state's rate)
    equals Q^T p' - s' c(q) (`AbstractPathFrame.carried`), at points far off the path too."""
    curve = Helix(radius=jnp.asarray(0.5), rise=jnp.asarray(0.1))
    frame = (FrenetFrame(curve=curve) if frame_kind == "frenet" else RotationMinimizingFrame(curve=curve))
    rng = np.random.default_rng(0)
    for _ in range(5):
        u = jnp.asarray(rng.uniform(0.0, 3.0))
        state = frame.init_state(u)
        p, dp = jnp.asarray(rng.normal(size=3)), jnp.asarray(rng.normal(size=3))
        du = jnp.asarray(rng.normal())
        point = frame.point(u, state)
        dstate = frame.state_rate(point, state, du)

        def q_of(p, u, state):
            return frame.offsets(frame.point(u, state), p)

        q, dq = jax.jvp(q_of, (p, u, state), (dp, du, dstate))
        ds = du * point.speed
        np.testing.assert_allclose(dq, point.Q.T @ dp - ds * frame.carried(point, q), atol=1e-12)
        # on the orthogonal projection (q1 = 0) it is the consistent form Pbar p'
        p0 = point.r + 0.2 * point.N1 - 0.1 * point.N2
        q0 = frame.offsets(point, p0)
        ds0, _ = frame.path_rates(point, q0, dp)
        rates = point.Q.T @ dp - ds0 * frame.carried(point, q0)
        np.testing.assert_allclose(rates[0], 0.0, atol=1e-12)
        np.testing.assert_allclose(jnp.stack([ds0, rates[1], rates[2]]), frame.coordinate_matrix(point, q0) @ dp,
                                   atol=1e-12)


def _rates_under_the_law(loop, t, theta, s, u, frame_state):
    """(e_s', q1', e2', e3') when theta' = theta'_ref: q' by forward-mode differentiation of the
    offsets along p' = J theta'_ref and the foot point's own rate."""
    kin, model = loop.controller.kinematic, loop.controller.model
    ref = kin.theta_dot_ref(model, t, theta, s, u, frame_state)
    frame = loop.frame
    point = frame.point(u, frame_state)
    q = frame.offsets(point, model.fk(theta))
    ds, du = kin.foot_rates(t, s, point, q, model.jacobian(theta) @ ref)
    dstate = frame.state_rate(point, frame_state, du)
    _, dq = jax.jvp(lambda th, u, fs: frame.offsets(frame.point(u, fs), model.fk(th)), (theta, u, frame_state),
                    (ref, du, dstate))
    _, dsd = kin.reference.xi_d_and_rate(t)
    xi_d = kin.reference.xi_d(t)
    return (np.asarray([ds - dsd[0], dq[0], dq[1], dq[2]]),
            np.asarray([s - xi_d[0], q[0], q[1] - xi_d[1], q[2] - xi_d[2]]))


@pytest.mark.parametrize("scenario, sets", [
    ("paper-linear", RTR + FREE + FAR),
    ("paper-linear", RTR + FREE + FAR + ["path.frame=rotation-minimizing"]),
    ("far-start", []),
])
def test_the_law_gives_the_claimed_error_rates_anywhere(scenario, sets):
    """At states far outside the tube, with the foot point away from the nearest point (q1 != 0):
    theta' = theta'_ref gives e_s' = -k0 e_s + g q1, q1' = -k0 q1, e2' = -k1 e2, e3' = -k2 e3
    (the redundant Panda too: A theta'_ref = b exactly away from singularities)."""
    scen, label = load_scenario(scenario, sets)
    scen, loop = build_loop(scen, label)
    state = build(scen, label).state0
    k0, k1, k2 = (float(x) for x in loop.controller.kinematic.kp)
    g = float(loop.controller.kinematic.foot.gain)
    theta = loop.plant.measure(state.plant)[0]
    for shift, t in ((0.0, 0.0), (0.03, 0.7), (-0.05, 2.0)):
        u = parameter_at_arc_length(loop.frame.curve, state.u, shift)
        fs = loop.frame.init_state(u)
        rates, e = _rates_under_the_law(loop, jnp.asarray(t), theta, state.s + shift, u, fs)
        expected = [-k0 * e[0] + g * e[1], -k0 * e[1], -k1 * e[2], -k2 * e[3]]
        np.testing.assert_allclose(rates, expected, atol=1e-10)


# -- runs -------------------------------------------------------------------------------------------
def _kinematic_start(built, shift=0.0):
    """built.state0 with the foot point moved by `shift` along the path and theta' = theta'_ref
    there: a matched computed torque then keeps theta' = theta'_ref, so the errors follow the
    kinematic law (36) exactly from t = 0."""
    loop, st = built.loop, built.state0
    u = parameter_at_arc_length(loop.frame.curve, st.u, shift)
    s, fs = st.s + shift, loop.frame.init_state(u)
    theta = loop.plant.measure(st.plant)[0]
    ref = loop.controller.kinematic.theta_dot_ref(loop.controller.model, jnp.asarray(0.0), theta, s, u, fs)
    return LoopState(plant=loop.plant.init(theta, ref), s=s, u=u, frame=fs, controller=st.controller)


def _errors(result, loop):
    k = result.signals.kinematics
    q = np.asarray(k.q)
    e = np.asarray(result.signals.e)
    return np.asarray(result.t), np.column_stack([e[:, 0], q[:, 0], e[:, 1], e[:, 2]])


@pytest.mark.slow
@pytest.mark.parametrize("frame", ["frenet", "rotation-minimizing"])
def test_the_errors_follow_the_law_and_the_lyapunov_bound_along_a_far_run(frame):
    """The RTR far outside the tube, the foot point 0.1 m ahead of the nearest point: along the
    run q1 = q1(0) e^(-k0 t), e_s = (e_s(0) + g q1(0) t) e^(-k0 t), e_i = e_i(0) e^(-k_i t), and
    V = (e_s^2 + (g/k0)^2 q1^2 + e2^2 + e3^2)/2 decays at least as e^(-2 lambda t),
    lambda = min(k0/2, k1, k2), with dV/dt as docs/path-kinematics.md states it."""
    built = build(*load_scenario("paper-linear", RTR + FREE + FAR + [f"path.frame={frame}"]))
    loop = built.loop
    result = simulate(loop, _kinematic_start(built, 0.1), 4.0, 0.05)
    assert result.status == "done", result.reason
    t, E = _errors(result, loop)
    k0, k1, k2 = (float(x) for x in loop.controller.kinematic.kp)
    g = float(loop.controller.kinematic.foot.gain)
    e0 = E[0]
    assert abs(e0[1]) > 0.05 and abs(e0[2]) > 0.5  # q1 != 0, far from the path
    decay = np.exp(-np.outer(t, [k0, k0, k1, k2]))
    exact = decay * e0
    exact[:, 0] += g * e0[1] * t * np.exp(-k0 * t)
    np.testing.assert_allclose(E, exact, atol=1e-8)
    beta = (g / k0) ** 2
    w = np.array([1.0, beta, 1.0, 1.0])
    V = 0.5 * (E**2) @ w
    lam = min(k0 / 2, k1, k2)
    assert np.all(V <= V[0] * np.exp(-2 * lam * t) * (1 + 1e-7) + 1e-15)
    dV = -k0 * E[:, 0] ** 2 + g * E[:, 0] * E[:, 1] - beta * k0 * E[:, 1] ** 2 - k1 * E[:, 2] ** 2 - k2 * E[:, 3] ** 2
    np.testing.assert_allclose(np.gradient(V, t, edge_order=2)[2:-2], dV[2:-2], rtol=1e-2)  # O(dt^2) differences
    assert np.all(dV <= -2 * lam * V + 1e-15)


@pytest.mark.slow
def test_a_far_start_converges_onto_the_path_by_an_independent_distance(tmp_path):
    """From rest far outside the tube (the orthogonal form refuses this start): the distance to
    the path, found by a bounded search on the curve, falls below 1e-6 m; inside the tube it lies
    between |q| - 2|q1| and |q|, and it equals |q| where q1 = 0 (the foot point is then the
    nearest point)."""
    sets = RTR + FAR + ["controller.kp=2", "simulation.t_end=10"]
    one_error_line(_run("paper-linear", sets, tmp_path / "refused"), "[initial] offset", "outside the tube")
    built = build(*load_scenario("paper-linear", sets + FREE))
    result = built.simulate()
    assert result.status == "done", result.reason
    k = result.signals.kinematics
    p, q = np.asarray(k.p), np.asarray(k.q)
    r = _helix(0.5, 0.1)
    dist = np.array([distance_to_curve(r, pi, -2.0, 8.0) for pi in p[::10]])
    q, tube = q[::10], np.asarray(result.signals.tube)[::10]
    assert dist[0] > 0.5 and dist[-1] < 1e-6, dist
    assert np.all(np.diff(dist[6:]) < 0)
    # inside the tube the foot point is within |q1| of the nearest point: |q| - |q1| <= distance
    # <= |q| (far outside it, at the start, q1 = 0 too but the foot point is not the nearest one)
    inside = tube < 0.9
    assert inside.sum() > 10
    norm = np.linalg.norm(q, axis=1)
    assert np.all(dist[inside] <= norm[inside] * (1 + 1e-9))
    assert np.all(dist[inside] >= norm[inside] - 2 * np.abs(q[inside, 0]) - 1e-12)
    # with q1 = 0 it equals |q|: from the same start with theta' = theta'_ref, q1 stays 0 (q1' = -k0 q1)
    kinematic = simulate(built.loop, _kinematic_start(built), 4.0, 0.05)
    k = kinematic.signals.kinematics
    p, q, tube = np.asarray(k.p)[::4], np.asarray(k.q)[::4], np.asarray(kinematic.signals.tube)[::4]
    assert np.max(np.abs(q[:, 0])) < 1e-9
    inside = tube < 0.9
    assert 5 < inside.sum() < len(q)
    dist = np.array([distance_to_curve(r, pi, -2.0, 8.0) for pi in p[inside]])
    np.testing.assert_allclose(dist, np.linalg.norm(q[inside], axis=1), rtol=1e-8, atol=1e-14)


@pytest.mark.slow
def test_free_and_orthogonal_agree_inside_the_tube():
    """A start inside the tube: with theta' = theta'_ref and q1(0) = 0 the free form stays on the
    orthogonal projection and the two runs are one trajectory from t = 0; from rest, they agree
    after the dynamic transient to 1e-8."""
    runs = {}
    for name, extra in (("orthogonal", []), ("free", FREE)):
        built = build(*load_scenario("paper-linear", RTR + NEAR + extra + ["simulation.t_end=10"]))
        kinematic = simulate(built.loop, _kinematic_start(built), 3.0, 0.05)
        rest = built.simulate()
        assert kinematic.status == rest.status == "done"
        runs[name] = kinematic, rest
    (ko, ro), (kf, rf) = runs["orthogonal"], runs["free"]
    th = lambda r: np.asarray(r.signals.kinematics.theta)  # noqa: E731
    assert np.max(np.abs(th(ko) - th(kf))) < 1e-8
    assert np.max(np.abs(np.asarray(kf.signals.kinematics.q)[:, 0])) < 1e-9
    late = np.asarray(ro.t) >= 8.0
    assert np.max(np.abs(th(ro) - th(rf))[late]) < 1e-8
    assert np.max(np.abs(th(ro) - th(rf))) > 1e-6  # they do differ during the transient


# -- the start and the stops --------------------------------------------------------------------------
def test_a_free_start_needs_no_tube_and_its_loop_no_tube_stop():
    scen, label = load_scenario("paper-linear", RTR + FAR)
    _, orth = build_loop(scen, label)
    free = eqx.tree_at(lambda l: l.controller.kinematic.foot, orth, FreeFoot(gain=jnp.asarray(1.0)))
    offset = jnp.asarray([-0.6, 0.5])
    c_orth, c_free = check_start(orth, offset=offset), check_start(free, offset=offset)
    assert not bool(c_orth.ok) and not bool(c_orth.inside_tube)
    assert bool(c_free.ok) and float(c_free.tube_measure) > 1.4
    names = lambda loop: [n for n, _, _ in loop.stop_conditions(jnp.asarray(0.0))]  # noqa: E731
    assert "tube" in names(orth) and "tube" not in names(free)
    assert isinstance(orth.controller.kinematic.foot, OrthogonalFoot)


def test_the_free_foot_of_a_theta_start_is_the_nearest_point():
    """initial.theta: the foot point is the nearest point of the curve (q1 = 0), s0 centring the
    search; far from the path, where the orthogonal start is refused."""
    theta = [0.3, 0.6, -1.2]
    scen, label = load_scenario("paper-linear", RTR + FREE + [f"initial.theta={theta}"])
    built = build(scen, label)
    k = built.loop.kinematics(built.state0)
    r = _helix(0.5, 0.1)
    d = distance_to_curve(r, np.asarray(k.p), -5.0, 5.0)
    assert d > 0.3
    np.testing.assert_allclose(float(jnp.linalg.norm(k.q)), d, atol=1e-9)
    assert abs(float(k.q[0])) < 1e-9


@pytest.mark.parametrize("sets, words", [
    (["path.projection=tangent"], ["[path] projection", "orthogonal", "free"]),
    (["path.projection=free", "path.projection_gain=0"], ["[path] projection_gain", "greater than 0"]),
    (["path.projection=free", "path.projection_gain=-1"], ["[path] projection_gain"]),
    (["path.projection_gain=1"], ["[path] projection_gain", "orthogonal"]),
    (["path.projection=free", "controller.formulation=paper"], ["[path] projection", "consistent"]),
])
def test_bad_projection_input_is_one_line_exit_2(tmp_path, sets, words):
    one_error_line(_run("paper-linear", sets, tmp_path / "out"), *words)
    assert not (tmp_path / "out").exists()


# -- every law, plant and frame ---------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("scenario, sets", [
    ("paper-linear", RTR + FAR + FREE + ["controller.kp=2", "controller.law=adaptive", "simulation.t_end=5"]),
    ("paper-linear", RTR + FAR + FREE + ["controller.kp=2", "control.period=0.005", "simulation.t_end=5"]),
    ("paper-linear", RTR + FAR + FREE + ["controller.kp=2", "path.frame=rotation-minimizing", "simulation.t_end=5"]),
    ("line", FREE + ["initial.offset=[0.3, -0.2]", "controller.kp=1", "controller.kd=400"]),
], ids=["adaptive", "sampled", "rotation-minimizing", "line-profile"])
def test_the_free_foot_point_with_other_laws_plants_and_frames(scenario, sets):
    """Far off the path with the adaptive law, sampled control, the rotation-minimizing frame, and
    a straight line whose profile ends the run `completed` once |(e_xi, q1)| < its tolerance."""
    built = build(*load_scenario(scenario, sets))
    result = built.simulate()
    q = np.asarray(result.signals.kinematics.q)
    errors = np.column_stack([np.asarray(result.signals.e), q[:, 0]])
    size = np.linalg.norm(errors, axis=1)
    if scenario == "line":
        assert result.outcome_name == "completed" and size[-1] < 1e-6, (result.reason, size[-1])
    else:
        assert result.status == "done", result.reason
        # the adaptive law converges more slowly (its estimate's transient), as with the orthogonal form
        assert size[0] > 0.7 and size[-1] < (1e-2 if "controller.law=adaptive" in sets else 1e-3) * size[0], size[[0, -1]]
        half = size[len(size) // 2:]
        assert np.all(np.diff(half) < 0)


@pytest.mark.slow
def test_mujoco_and_the_sampled_jax_plant_agree_with_a_free_foot_point():
    """The foot point's own law integrated over each period from MuJoCo's states (its time
    passed to every RK4 stage) against the sampled JAX plant: the same run to rounding."""
    pytest.importorskip("mujoco", reason="the MuJoCo plant needs the mujoco package")
    sets = RTR + FAR + FREE + ["control.period=0.001", "control.substeps=10", "simulation.t_end=0.4",
                               "simulation.output_dt=0.01"]
    runs = [build(*load_scenario("paper-linear", sets + [f"plant.engine={e}"])).simulate() for e in ("mujoco", "jax")]
    assert runs[0].status == runs[1].status == "done"
    q = [np.asarray(r.signals.kinematics.q) for r in runs]
    e = [np.asarray(r.signals.e) for r in runs]
    delta = max(np.max(np.abs(q[0] - q[1])), np.max(np.abs(e[0] - e[1])))
    assert delta < 1e-12, delta
    assert np.max(np.abs(q[1][:, 0])) > 1e-4  # q1 moves: the foot point's own law is exercised


# -- the long tier ------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.long  # 64 RTR runs in one vmapped sweep (about a minute): `make test-long`
def test_a_sweep_of_64_far_starts_all_converge():
    """4 x 4 offsets (the grid's product), |q| from 0.6 to 1.3 m (kappa |q| = 1.15 to 2.5, the
    tube ends at 0.9), times 4 gains: every case valid (no tube, no unique projection needed),
    done, and on the path to 1e-6 m."""
    from pathfollow.sweep import run_sweep

    grid = {"initial.offset[0]": np.linspace(-1.0, -0.6, 4), "initial.offset[1]": np.linspace(-0.8, 0.8, 4),
            "path.projection_gain": np.array([0.3, 0.7, 1.0, 3.0])}
    assert np.min(np.abs(grid["initial.offset[0]"])) * 0.5 / 0.26 > 1.1
    table = run_sweep("paper-linear", grid, RTR + FREE + ["controller.kp=2", "simulation.t_end=12",
                                                          "simulation.output_dt=0.5"], chunk_size=64)
    assert len(table["case"]) == 64 and list(np.unique(table["status"])) == ["done"], np.unique(table["status"])
    final = np.abs(np.column_stack([table[f"final_{k}"] for k in ("e_s", "e_2", "e_3")]))
    assert np.max(final) < 1e-6, np.max(final, axis=0)
    assert np.min(np.abs(table["peak_e_2"])) > 0.5


@pytest.mark.slow
@pytest.mark.long  # the Panda for 20 s from its home posture (about a minute): `make test-long`
def test_far_start_reaches_the_path_by_an_independent_distance(tmp_path):
    """The bundled far-start: the orthogonal form refuses it (exit 2, one line: outside the tube);
    the free form brings the Panda's tool onto the 5 cm helix - the distance found by a search on
    the curve (the scenario's formulas, not the loop's s) below 1e-6 m; inside the tube it lies
    between |q| - 2|q1| and |q|; with q1 -> 0 it equals |q|."""
    one_error_line(_run("far-start", ["path.projection=orthogonal"], tmp_path / "refused"), "[initial] theta",
                   "outside the tube")
    built = build(*load_scenario("far-start", ["simulation.t_end=20", "simulation.output_dt=0.5"]))
    result = built.simulate()
    assert result.status == "done", result.reason
    k = result.signals.kinematics
    p, q, tube = np.asarray(k.p), np.asarray(k.q), np.asarray(result.signals.tube)
    assert tube[0] > 3.0  # kappa |q| at the start: far outside the tube
    dist = np.array([distance_to_curve(_far_start_curve(), pi, -3.0, 6.0) for pi in p])
    assert dist[0] > 0.15 and dist[-1] < 1e-6, dist[[0, -1]]
    norm = np.linalg.norm(q, axis=1)
    inside = tube < 0.9
    assert np.all(dist[inside] <= norm[inside] * (1 + 1e-9))
    assert np.all(dist[inside] >= norm[inside] - 2 * np.abs(q[inside, 0]) - 1e-12)
    np.testing.assert_allclose(dist[-1], norm[-1], rtol=1e-2)


def test_the_projection_figure_draws_both_forms_and_the_far_start(tmp_path):
    """plots.projection_figure from trajectory-like columns: six panels, saved as PNG and SVG."""
    import matplotlib

    matplotlib.use("Agg")
    from pathfollow.plots import projection_figure, save

    t = np.linspace(0.0, 5.0, 51)

    def columns(scale):
        decay = scale * np.exp(-t)
        return {"t": t, "e_s": decay, "q1": 0.1 * decay, "q2": decay, "q3": -decay, "distance": 1.7 * decay,
                "kappa_q": 3.0 * decay, "x": np.cos(t), "y": np.sin(t), "z": 0.1 * t,
                "r_x": np.cos(t), "r_y": np.sin(t), "r_z": 0.1 * t}

    fig = projection_figure({"orthogonal": columns(0.1), "free": columns(0.12)}, columns(1.0), titles=("a", "b"))
    assert len(fig.axes) == 6
    paths = save(fig, tmp_path, "far-start")
    assert all(p.stat().st_size > 1000 for p in paths)


def test_the_gain_is_sweepable_only_with_a_free_foot_point(tmp_path):
    res = runner.invoke(app, ["sweep", "paper-linear", "--grid", "path.projection_gain=0.5,1", "--out",
                              str(tmp_path / "out")])
    one_error_line(res, "path.projection_gain", 'needs path.projection = "free"')
    assert not (tmp_path / "out").exists()
