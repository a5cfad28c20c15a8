"""The tool's orientation along the path (control._orientation): the SO(3) exp/log pair against
scipy and smooth at the identity, the rpy convention, the path frame's angular velocity against
autodiff of Q(u(t)), the 6-row task [Pbar J; J_omega] theta'_ref = [v; omega_ref] met exactly
on a 7-joint (Panda) and a 6-joint (UR5) arm with the null space left free, e_R' = -ko e_R at
those states, e_R(t) = exp(-ko t) e_R(0) and e_xi(t) = exp(-K_p t) e_xi(0) along the kinematic
closed loop, and the errors for arms that cannot carry the task."""

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pathfollow.control import (
    AwayFromLimits,
    FreeOrientation,
    KinematicController,
    PathOrientation,
    Quadratic,
    Reference,
    path_angular_velocity,
    so3_exp,
    so3_log,
    tool_rotation_from_rpy,
)
from pathfollow.geometry import FrenetFrame, Helix, ParametricCurve, RotationMinimizingFrame
from pathfollow.robots import RTR, EnergyArm, panda, ur5

RNG = np.random.default_rng(9)
OFFSET = (0.02, -0.015)  # (q2, q3) of the arm's home tool point from the path at u = 0


def unit(v):
    return v / np.linalg.norm(v)


def vee(S):
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


# -- SO(3) ----------------------------------------------------------------------------------------

_exp, _log = jax.jit(so3_exp), jax.jit(so3_log)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-5, 0.0999, 0.1001, 0.7, np.pi / 2 - 1e-9, np.pi / 2 + 1e-9, 2.5,
                                   np.pi - 1e-3, np.pi - 1e-6])
def test_exp_and_log_against_scipy(angle):
    for _ in range(4):
        phi = angle * unit(RNG.normal(size=3))
        R = Rotation.from_rotvec(phi).as_matrix()
        np.testing.assert_allclose(np.asarray(_exp(phi)), R, rtol=0, atol=1e-15)
        np.testing.assert_allclose(np.asarray(_log(R)), phi, rtol=0, atol=2e-15)
        np.testing.assert_allclose(np.asarray(_log(_exp(phi))), phi, rtol=0, atol=2e-15)
    for R in Rotation.random(20, random_state=3):
        np.testing.assert_allclose(np.asarray(_log(R.as_matrix())), R.as_rotvec(), rtol=0, atol=1e-14)


@jax.jit
def _derivatives(x, h):
    """d/dx log(exp(x)) and the second derivative of it along h (a jvp of a jvp)."""
    f = lambda x: so3_log(so3_exp(x))  # noqa: E731
    return jax.jacfwd(f)(x), jax.jvp(lambda x: jax.jvp(f, (x,), (h,))[1], (x,), (h,))[1]


@jax.jit
def _bch(a, b):
    """The first two derivatives in t of log(exp(t a) exp(t b)) at t = 0."""
    g = lambda t: so3_log(so3_exp(t * a) @ so3_exp(t * b))  # noqa: E731
    one = jnp.ones(())
    return jax.jvp(lambda t: jax.jvp(g, (t,), (one,)), (jnp.zeros(()),), (one,))[1]


def test_log_is_smooth_at_the_identity():
    """log(exp(x)) = x for |x| < pi, so its derivative is the identity and its second derivative 0 - at
    x = 0, at 1e-9, across the switch to the power series (|x|^2 = 1e-2) and at a large angle."""
    for x in (np.zeros(3), 1e-9 * unit(RNG.normal(size=3)), 0.099999 * unit(RNG.normal(size=3)),
              0.100001 * unit(RNG.normal(size=3)), 2.0 * unit(RNG.normal(size=3))):
        d1, d2 = (np.asarray(d) for d in _derivatives(jnp.asarray(x), jnp.asarray(RNG.normal(size=3))))
        np.testing.assert_allclose(d1, np.eye(3), rtol=0, atol=1e-14)
        np.testing.assert_allclose(d2, 0.0, atol=1e-13)
    # second order through a product: log(exp(t a) exp(t b)) = t (a + b) + t^2/2 a x b + O(t^3) (BCH)
    a, b = RNG.normal(size=3), RNG.normal(size=3)
    dg, ddg = (np.asarray(d) for d in _bch(jnp.asarray(a), jnp.asarray(b)))
    np.testing.assert_allclose(dg, a + b, atol=1e-14)
    np.testing.assert_allclose(ddg, np.cross(a, b), atol=1e-13)


def test_rpy_is_extrinsic_xyz():
    for roll, pitch, yaw in RNG.uniform(-np.pi, np.pi, (10, 3)):
        expected = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()
        np.testing.assert_allclose(np.asarray(tool_rotation_from_rpy(roll, pitch, yaw)), expected, atol=1e-15)
    # a torch along -N2 tilted 15 deg towards T: R_t's z column is -N2 turned about N1
    R_t = np.asarray(tool_rotation_from_rpy(np.pi, np.radians(15), 0.0))
    np.testing.assert_allclose(R_t[:, 2], [-np.sin(np.radians(15)), 0.0, -np.cos(np.radians(15))], atol=1e-15)


# -- the path frame's angular velocity ------------------------------------------------------------

def helix_around(centre):
    """The bundled panda-helix's curve (radius 0.1 m, 0.02 m rise per rad), moved so that the
    point `centre` is at the offsets OFFSET from r(0)."""
    base = ParametricCurve(x=lambda u: 0.1 * jnp.cos(u), y=lambda u: 0.1 * jnp.sin(u), z=lambda u: 0.02 * u)
    f = FrenetFrame(base).point(jnp.zeros(()))
    c = np.asarray(centre) - np.asarray(f.r + OFFSET[0] * f.N1 + OFFSET[1] * f.N2)
    return ParametricCurve(x=lambda u: c[0] + 0.1 * jnp.cos(u), y=lambda u: c[1] + 0.1 * jnp.sin(u),
                           z=lambda u: c[2] + 0.02 * u)


@pytest.mark.parametrize("frame", [FrenetFrame(Helix(radius=1.0, rise=0.6)), FrenetFrame(helix_around([0.3, 0.0, 0.5])),
                                   RotationMinimizingFrame(helix_around([0.3, 0.0, 0.5]))],
                         ids=["helix-frenet", "parametric-frenet", "parametric-rmf"])
def test_omega_d_is_the_frames_angular_velocity(frame):
    """dQ/dt Q^T = [omega_d]x along u(t) with u' = s'/|r'(u)| (and the transported normal's own rate)."""

    @jax.jit
    def rates(u, ds, state):
        pt = frame.point(u, state)
        du = ds / pt.speed
        dstate = frame.state_rate(pt, state, du)
        Q, dQ = jax.jvp(lambda u, st: frame.point(u, st).Q, (u, state), (du, dstate))
        return dQ @ Q.T, path_angular_velocity(pt, ds)

    for u, ds in zip(RNG.uniform(-2.0, 4.0, 4), RNG.uniform(-0.5, 0.5, 4), strict=True):
        u = jnp.asarray(u)
        W, omega = (np.asarray(x) for x in rates(u, jnp.asarray(ds), frame.init_state(u)))
        np.testing.assert_allclose(W, -W.T, atol=1e-12)
        np.testing.assert_allclose(vee(W), omega, rtol=0, atol=1e-11 * max(1.0, np.abs(omega).max()))
        assert np.abs(omega).max() > 1e-3 * abs(ds)


# -- the 6-row task at states of a 7-joint and a 6-joint arm ---------------------------------------

@pytest.fixture(scope="module")
def panda_arm():
    return panda()


_FRAMES = {}


def frame_for(arm):
    """One frame per arm (its curve's functions are static: a new one would compile anew)."""
    key = tuple(np.asarray(arm.home).tolist())
    if key not in _FRAMES:
        _FRAMES[key] = FrenetFrame(helix_around(np.asarray(arm.fk(arm.home))))
    return _FRAMES[key]


def controller(arm, tool_rotation, ko, gain=0.0):
    frame = frame_for(arm)
    return KinematicController(frame=frame, reference=Reference(Quadratic(-0.01, 0.02, 0.0)),
                               kp=jnp.array([1.0, 1.3, 0.8]), secondary=AwayFromLimits(gain=jnp.asarray(gain)),
                               orientation=PathOrientation(tool_rotation, jnp.asarray(ko)))


@eqx.filter_jit
def _task(kin, arm, t, theta, s, u):
    point, _, q, _, v = kin.path_state(arm, t, theta, s, u)
    A = kin.frame.coordinate_matrix(point, q) @ arm.jacobian(theta)
    Jg = arm.geometric_jacobian(theta)
    ref = kin.theta_dot_ref(arm, t, theta, s, u)
    du = v[0] / point.speed
    Q, dQ = jax.jvp(lambda u: kin.frame.point(u).Q, (u,), (du,))  # the frame's rate at s'_c = v[0], by autodiff
    ds = kin.frame.path_rates(point, q, arm.jacobian(theta) @ ref)[0]  # the foot point's rate at theta' = theta'_ref
    (R, p), (dR, dp) = jax.jvp(arm.tool_pose, (theta,), (ref,))  # the tool's velocity by autodiff of its pose
    R_t = kin.orientation.tool_rotation
    e, de = jax.jvp(lambda R, Q: so3_log(R @ (Q @ R_t).T), (R, Q), (dR, dQ))  # e_R and its rate
    return dict(A=A, Jg=Jg, v=v, ref=ref, R=R, Q=Q, dQ=dQ, e=e, de=de, ds=ds, W=dR @ R.T, dp=dp, p=p,
                e_controller=kin.orientation_error(arm, theta, u))


@eqx.filter_jit
def _foot_residual(frame, p, u):
    """(T(u), p - r(u)) and its derivative in u."""
    return jax.jvp(lambda u: jnp.dot(frame.point(u).T, p - frame.point(u).r), (u,), (jnp.ones_like(u),))


def foot_point(frame, p, u=0.0):
    """u with (T(u), p - r(u)) = 0 near u: the orthogonal projection (7), by Newton."""
    for _ in range(8):
        f, df = _foot_residual(frame, jnp.asarray(p), jnp.asarray(u))
        u = u - float(f) / float(df)
    return u


def check_task(kin, arm, theta, s, t):
    args = (jnp.asarray(t), jnp.asarray(theta), jnp.asarray(s))
    u = foot_point(kin.frame, _task(kin, arm, *args, jnp.zeros(()))["p"])
    out = {k: np.asarray(x) for k, x in _task(kin, arm, *args, jnp.asarray(u)).items()}
    A, Jg, v, ref = out["A"], out["Jg"], out["v"], out["ref"]
    # the geometric Jacobian's rows: the tool point's linear velocity, then the angular one (R' R^T = [omega]x)
    np.testing.assert_allclose(Jg[:3] @ ref, out["dp"], rtol=0, atol=1e-13)
    np.testing.assert_allclose(out["W"], -out["W"].T, atol=1e-13)
    np.testing.assert_allclose(Jg[3:] @ ref, vee(out["W"]), rtol=0, atol=1e-13)
    A6 = np.vstack([A, Jg[3:]])
    assert np.linalg.svd(A6, compute_uv=False)[-1] > 0.05  # regular: the pseudo-inverse is undamped
    R_d = out["Q"] @ np.asarray(kin.orientation.tool_rotation)
    R_e = out["R"] @ R_d.T
    e = Rotation.from_matrix(R_e).as_rotvec()
    omega_d = vee(out["dQ"] @ out["Q"].T)
    omega_ref = R_e @ omega_d - float(kin.orientation.ko) * e
    np.testing.assert_allclose(A @ ref, v, rtol=0, atol=1e-9 * max(1.0, np.abs(v).max()))
    np.testing.assert_allclose(Jg[3:] @ ref, omega_ref, rtol=0, atol=1e-9 * max(1.0, np.abs(omega_ref).max()))
    np.testing.assert_allclose(out["e"], e, atol=1e-12)
    np.testing.assert_allclose(out["e_controller"], e, atol=1e-12)
    # the claim at this state: theta' = theta'_ref moves the foot point at s'_c and turns e_R at -ko e_R
    np.testing.assert_allclose(out["ds"], v[0], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(out["de"], -float(kin.orientation.ko) * e, rtol=0, atol=1e-9)
    return A6, ref, e


@pytest.mark.slow  # a 6- or 7-joint arm's compile
def test_the_six_rows_are_met_on_seven_joints_and_the_null_space_is_free(panda_arm):
    arm = panda_arm
    moved = 0.0
    for _ in range(3):
        tool_rotation = Rotation.random(random_state=RNG).as_matrix()
        theta = np.asarray(arm.home) + RNG.normal(scale=0.1, size=7)
        t, s, ko = RNG.uniform(0, 2), RNG.uniform(-0.02, 0.02), RNG.uniform(0.5, 3)
        A6, base, e = check_task(controller(arm, tool_rotation, ko, gain=0.0), arm, theta, s, t)
        assert np.linalg.norm(e) > 0.1
        _, ref, _ = check_task(controller(arm, tool_rotation, ko, gain=1.0), arm, theta, s, t)
        # the minimum-norm solution has no null-space part; the joint-limit objective adds one that the rows do not see
        null = np.linalg.svd(A6)[2][6:].T
        np.testing.assert_allclose(null.T @ base, 0.0, atol=1e-10)
        np.testing.assert_allclose(A6 @ (ref - base), 0.0, atol=1e-9)
        moved = max(moved, np.abs(ref - base).max())
    assert moved > 1e-2


@pytest.mark.slow  # a 6- or 7-joint arm's compile
def test_the_six_rows_are_solved_exactly_on_six_joints():
    arm = ur5()
    for _ in range(2):
        tool_rotation = Rotation.random(random_state=RNG).as_matrix()
        theta = np.asarray(arm.home) + RNG.normal(scale=0.1, size=6)
        check_task(controller(arm, tool_rotation, RNG.uniform(0.5, 3)), arm, theta, 0.003, RNG.uniform(0, 2))


# -- the decay along the kinematic closed loop ----------------------------------------------------

@pytest.mark.slow  # a 6- or 7-joint arm's compile
def test_the_errors_decay_exponentially_along_the_kinematic_loop(panda_arm):
    """theta' = theta'_ref(t, theta, s, u), (s', u') from the frame's path rates: e_R(t) = exp(-ko t) e_R(0)
    (a fixed axis) and e_xi(t) = exp(-K_p t) e_xi(0), starting 0.4 rad and 2.5 cm off."""
    arm, ko = panda_arm, 1.5
    theta0 = jnp.asarray(arm.home)
    R0 = np.asarray(arm.tool_pose(theta0)[0])
    e0 = 0.4 * unit(np.array([0.3, -1.0, 0.6]))
    Q0 = np.asarray(frame_for(arm).point(jnp.zeros(())).Q)
    kin = controller(arm, Q0.T @ Rotation.from_rotvec(-e0).as_matrix() @ R0, ko)  # R_d(0) = exp(-e0) R0: e_R(0) = e0
    frame, kp = kin.frame, np.asarray(kin.kp)

    def field(t, y, args):
        theta, s, u = y
        ref = kin.theta_dot_ref(arm, t, theta, s, u)
        point = frame.point(u)
        q = frame.offsets(point, arm.fk(theta))
        ds, du = frame.path_rates(point, q, arm.jacobian(theta) @ ref)
        return ref, ds, du

    ts = np.linspace(0.0, 3.0, 13)

    @jax.jit
    def run():
        sol = diffrax.diffeqsolve(diffrax.ODETerm(field), diffrax.Tsit5(), 0.0, ts[-1], 0.01,
                                  (theta0, jnp.zeros(()), jnp.zeros(())), saveat=diffrax.SaveAt(ts=jnp.asarray(ts)),
                                  stepsize_controller=diffrax.PIDController(rtol=1e-11, atol=1e-12), max_steps=4096)
        theta, s, u = sol.ys

        def errors(t, theta, s, u):
            _, _, _, e_xi, _ = kin.path_state(arm, t, theta, s, u)
            return kin.orientation_error(arm, theta, u), e_xi

        return jax.vmap(errors)(jnp.asarray(ts), theta, s, u)

    e_R, e_xi = (np.asarray(x) for x in run())
    decay = np.exp(-ko * ts)[:, None]
    np.testing.assert_allclose(e_R[0], e0, atol=1e-12)
    np.testing.assert_allclose(e_R, decay * e0, rtol=0, atol=1e-7 * 0.4)
    slope = np.polyfit(ts, np.log(np.linalg.norm(e_R, axis=1)), 1)[0]
    assert abs(slope + ko) < 1e-3 * ko, slope
    np.testing.assert_allclose(e_xi[0], [0.01, *OFFSET], atol=1e-9)
    np.testing.assert_allclose(e_xi, np.exp(-kp * ts[:, None]) * e_xi[0], rtol=0, atol=1e-8)
    for j in range(3):
        slope = np.polyfit(ts, np.log(np.abs(e_xi[:, j])), 1)[0]
        assert abs(slope + kp[j]) < 1e-3 * kp[j], (j, slope)


# -- what cannot carry the task -------------------------------------------------------------------

def test_arms_that_cannot_carry_the_task_are_errors():
    task = PathOrientation(np.eye(3), 1.0)
    frame = FrenetFrame(Helix(radius=1.2, rise=0.5))
    kin = KinematicController(frame=frame, reference=Reference(Quadratic(0.0, 0.08, 0.0)), kp=jnp.full(3, 0.3),
                              orientation=task)
    message = "orientation = 'path' needs an arm with at least 6 joints; the arm has 3"
    with pytest.raises(ValueError, match=message):
        task.check(RTR())
    with pytest.raises(ValueError, match=message):
        kin.theta_dot_ref(RTR(), 0.0, jnp.array([0.3, 0.2, 0.5]), jnp.asarray(0.0), jnp.asarray(0.0))
    sticks = EnergyArm(dof=6, position=lambda th: th[:3], kinetic=lambda th, dth: dth @ dth, potential=lambda th: 0.0)
    with pytest.raises(ValueError, match="tool rotation and angular Jacobian .*EnergyArm has none"):
        task.check(sticks)
    with pytest.raises(ValueError, match="formulation 'paper' is a 3-D position task only"):
        KinematicController(frame=frame, reference=kin.reference, kp=kin.kp, formulation="paper", orientation=task)
    with pytest.raises(ValueError, match="rotation matrix"):
        PathOrientation(np.diag([1.0, 1.0, -1.0]), 1.0)
    with pytest.raises(ValueError, match="ko must be >= 0"):
        PathOrientation(np.eye(3), -1.0)
    # the default adds no rows: the 3-D task of (36)
    J, v = FreeOrientation().rows(RTR(), jnp.zeros(3), frame.point(jnp.zeros(())), 0.1)
    assert J.shape == (0, 3) and v.shape == (0,)
    assert KinematicController(frame=frame, reference=kin.reference, kp=kin.kp).orientation == FreeOrientation()


@pytest.mark.slow  # a 6-joint arm's compile
def test_a_wrist_singularity_is_a_singularity_of_the_six_row_task():
    """The UR5 with its wrist straight (theta5 = 0: the axes of joints 4 and 6 align) keeps full
    rank in the position rows but not in the 6-row task: the orientation task's margin is ~0
    there, the free task's is the position margin, and away from it both are clear of zero."""
    arm = ur5()
    task = PathOrientation(tool_rotation=jnp.eye(3), ko=1.0)
    home = jnp.asarray(arm.home)
    straight = home.at[4].set(0.0)
    margins = jax.jit(lambda th: (task.singularity_margin(arm, th), FreeOrientation().singularity_margin(arm, th),
                                  arm.singularity_margin(th)))
    six, free, position = (float(x) for x in margins(straight))
    assert six < 1e-12 and free == position and position > 0.05
    six_home, _, _ = (float(x) for x in margins(home))
    assert six_home > 0.05
