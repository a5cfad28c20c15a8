"""The closed loop against the paper's own identities: the Lyapunov function (39) never
increases and its rate is -e'^T K_d e' (40); e_xi decays as exp(-K_p t); the integrated s is the
projected s; the paper's form switches where it should and agrees with the consistent one;
events stop the run with a reason."""


import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from pathfollow.geometry import project
from pathfollow.plants import JointState
from pathfollow.robots import RTR
from pathfollow.scenario import build, load_scenario
from pathfollow.simulation import LoopState, simulate, stack

from support import Columns

pytestmark = pytest.mark.slow  # whole closed-loop runs (left out by `make test-fast`)


def run(*overrides):
    scenario, label = load_scenario("paper-linear", list(overrides))
    built = build(scenario, label)
    return built, Columns(simulate(built.loop, built.state0, **built.simulate_kwargs()))


@pytest.fixture(scope="module")
def paper():
    return run("simulation.output_dt=0.5")


@eqx.filter_jit
def lyapunov_and_rate(loop, t, y):
    """V = 1/2 e'^T M e' (39) with the plant's M and its exact time derivative along the closed
    loop (jax.jvp)."""

    def V(t, y):
        theta, dtheta = y.plant.theta, y.plant.dtheta
        ref = loop.controller.kinematic.theta_dot_ref(loop.controller.model, t, theta, y.s, y.u)
        e = dtheta - ref
        return 0.5 * e @ loop.plant.arm.mass_matrix(theta) @ e, e

    (v, e), (dv, _) = jax.jvp(V, (t, y), (jnp.ones_like(t), loop(t, y)))
    return v, dv, -e @ (loop.controller.kd * e)


def rows_of(states, rows):
    return jax.tree.map(lambda x: jnp.asarray(x[rows]), states)


def test_lyapunov_never_increases(paper):
    _, r = paper
    V = r["V"]
    assert V[0] > 0.1  # the arm starts at rest while theta'_ref != 0
    assert np.all(np.diff(V) <= 1e-13 * V[0]), np.max(np.diff(V))
    assert V[-1] < 1e-12 * V[0]


def test_lyapunov_rate_is_minus_kd_quadratic(paper):
    built, r = paper
    rows = np.arange(0, 40)  # the transient, where V' is not negligible
    v, dv, expected = jax.vmap(lambda t, yy: lyapunov_and_rate(built.loop, t, yy))(jnp.asarray(r.t[rows]),
                                                                                  rows_of(r.states, rows))
    assert np.all(np.asarray(dv) <= 0)
    np.testing.assert_allclose(np.asarray(dv), np.asarray(expected), rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(np.asarray(v), r["V"][rows], rtol=1e-12, atol=1e-18)


def random_states(loop, n=20, seed=0):
    """Arm states near the path with theta3 away from pi/2 and random joint velocities."""
    rng = np.random.default_rng(seed)
    ys = []
    for s in rng.uniform(0, 20, n):
        f = loop.frame.curve.frenet(s)
        q2, q3 = rng.uniform(-0.3, 0.3, 2)
        theta, ok = loop.controller.model.inverse_kinematics(f.r + q2 * f.N + q3 * f.B, "up")
        assert bool(ok)
        ys.append(LoopState(plant=JointState(theta, jnp.asarray(rng.normal(size=3))), s=jnp.asarray(s),
                            u=jnp.asarray(s)))
    return jnp.asarray(rng.uniform(0, 100, n)), stack(ys)


@pytest.mark.parametrize("model, holds", [("physical", True), ("paper", False)])
def test_lyapunov_rate_identity_at_any_state(paper, model, holds):
    """V' = -e'^T K_d e' (40) is an algebraic consequence of (37) + (1) when the controller's
    model is the plant; with the printed (41) as the model of the physical plant it fails -
    the oracle can fail."""
    built, _ = paper
    loop = eqx.tree_at(lambda l: l.controller.model, built.loop, RTR(variant=model))
    ts, ys = random_states(loop)
    _, dv, expected = jax.vmap(lambda t, y: lyapunov_and_rate(loop, t, y))(ts, ys)
    rel = np.abs(np.asarray(dv) - np.asarray(expected)) / np.abs(np.asarray(expected))
    if holds:
        assert np.max(rel) < 1e-9, np.max(rel)
    else:
        assert np.max(rel) > 1e-5, np.max(rel)  # 4e-4 seen; the matched model gives < 1e-12


def test_errors_decay_at_rate_kp():
    kp = np.array([0.05, 0.1, 0.02])
    _, r = run("controller.kp=[0.05, 0.1, 0.02]", "simulation.t_end=150", "simulation.output_dt=1")
    window = (r.t >= 30) & (r.t <= 150)  # after the dynamic transient, e' ~ 0
    for k, rate in zip(("e_s", "e_2", "e_3"), kp):
        use = window & (np.abs(r[k]) > 1e-6)  # well above the solver's tolerance
        t, e = r.t[use], r[k][use]
        assert t[-1] - t[0] > 40, k
        slope = np.polyfit(t, np.log(np.abs(e)), 1)[0]
        assert abs(slope + rate) < 1e-4 * rate, (k, slope, rate)
        np.testing.assert_allclose(e, e[0] * np.exp(-rate * (t - t[0])), rtol=1e-4)


def test_integrated_s_is_the_projected_s(paper):
    built, r = paper
    curve = built.loop.frame.curve
    p = np.column_stack([r["x"], r["y"], r["z"]])
    for i in range(0, len(r.t), 60):
        proj = project(curve, p[i], r["s"][i] - 2.0, r["s"][i] + 2.0)
        assert bool(proj.inside_tube)
        assert abs(float(proj.u) - r["s"][i]) < 1e-9, (r.t[i], float(proj.u), r["s"][i])
    assert np.max(np.abs(r["q1"])) < 1e-9


def test_paper_formulation_switches_near_the_path_and_agrees(paper):
    _, consistent = paper
    _, r = run("simulation.output_dt=0.5", "controller.formulation=paper")
    assert r.status == "done"
    # the switch is where |q2| crosses q2_switch = 1e-3 on the consistent run
    q2 = consistent["q2"]
    i = np.nonzero(q2 < 1e-3)[0][0]
    t_cross = np.interp(1e-3, [q2[i], q2[i - 1]], [consistent.t[i], consistent.t[i - 1]])
    assert abs(r.t_switch - t_cross) < 0.05
    assert abs(r.t_switch - np.log(100) / 0.05) < 0.5  # q2 ~ 0.1 exp(-K_p t)
    for k in ("e_s", "e_2", "e_3"):
        np.testing.assert_allclose(r[k], consistent[k], rtol=0, atol=1e-8)
    before = r.t < r.t_switch
    det_p = -1 / (0.5 * r["q2"][before])
    np.testing.assert_allclose(r["det_P"][before], det_p, rtol=1e-9)
    np.testing.assert_allclose(r["det_Pbar"], 1 / (1 - 0.5 * r["q2"]), rtol=1e-12)


def test_the_paper_claims_positive_errors(paper):
    _, r = paper
    assert np.all(r["e_2"] > 0) and np.all(r["e_3"] > 0)
    assert abs(r.final("e_2")) < 1e-7 and abs(r.final("e_3")) < 1e-7 and abs(r.final("e_s")) < 1e-7


def test_stops_at_an_arm_singularity():
    """A helix of radius l2 + l3 can only be reached stretched out (sin theta3 = 0)."""
    _, r = run("path.radius=1.9", "simulation.output_dt=0.5")
    assert r.status == "stopped" and r.event == "singular"
    assert 0 < r.t_final < 300
    np.testing.assert_allclose(r["singularity_margin"][-1], 1e-2, rtol=1e-6)
    assert "singular" in r.reason


def test_stops_when_leaving_the_tube():
    _, r = run("simulation.tube=0.1", "initial.dtheta=[2, 0, 0]", "simulation.output_dt=0.5")
    assert r.status == "stopped" and r.event == "tube"
    np.testing.assert_allclose(r["kappa_q"][-1], 0.1, rtol=1e-6)
    assert np.all(r["kappa_q"][:-1] < 0.1)


def test_stops_where_the_curvature_vanishes():
    """x = u, y = 1.2 + 0.3 u^3 has an inflection at u = 0; the foot point must not cross it."""
    _, r = run(
        "path.type=parametric", "path.x=u", "path.y=1.2 + 0.3*u**3", "path.z=1.0", "path.u0=-1.0",
        "reference.rate=0.2", "controller.kp=0.5", "initial.offset=[0.02, 0.02]", "simulation.t_end=20",
    )
    assert r.status == "stopped" and r.event == "curvature_zero"
    assert abs(r["u_path"][-1]) < 1e-5 and np.all(r["u_path"] < 0)
    assert "curvature" in r.reason


def test_a_solver_that_runs_out_of_steps_stops_with_a_reason():
    _, r = run("simulation.max_steps=50", "simulation.output_dt=0.5")
    assert r.status == "stopped" and r.event == "solver" and "max_steps = 50" in r.reason
    assert r.stats["num_steps"] == 50 and 0 < r.t_final < 300 and r.t[-1] == r.t_final
