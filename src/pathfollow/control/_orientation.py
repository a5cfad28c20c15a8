"""The tool's orientation along the path, a task of 3 more rows for arms with n >= 6 joints.

The tool frame is held at a fixed rotation R_t relative to the path frame at the foot point:

    R_d(u) = Q(u) R_t,   Q = [T N1 N2],

so the columns of R_t are the tool's axes written in (T, N1, N2) (a torch along -N2 has the third
column (0, 0, -1)). The orientation error, in the world frame, in rad, is

    e_R = log(R R_d^T)^vee       (the SO(3) logarithm, |e_R| <= pi the angle between R and R_d),

R the tool rotation of the arm (`tool_pose`). Along the path the frame turns with (any adapted
frame, `geometry._frames`)

    Q' = [omega_d]x Q,   omega_d = s' (w T - k2 N1 + k1 N2),

and R_t is constant, so R_d' = [omega_d]x R_d; with R' = [omega]x R (omega the tool's angular
velocity, the angular rows J_omega of the geometric Jacobian), R_e = R R_d^T moves as

    R_e' = [omega]x R_e - R_e [omega_d]x = [omega - R_e omega_d]x R_e.

For R_e = exp([e_R]x), R_e' = [J_l(e_R) e_R']x R_e (J_l the left Jacobian of SO(3), invertible
for |e_R| < 2 pi), hence

    e_R' = J_l(e_R)^-1 (omega - R_e omega_d).

The kinematic controller's task becomes A6 theta'_ref = v6 with A6 = [Pbar J; J_omega] (6 x n) and
v6 = [xi'_d - K_p e_xi; omega_ref]: solved exactly for n = 6, by the damped pseudo-inverse with the
secondary objective in the null space for n > 6 (`KinematicController`).

The commanded angular velocity is omega_ref = R_e omega_d - ko e_R (the path frame's angular
velocity at the commanded path rate s'_c, carried over to the tool's actual orientation, less
the feedback). Since J_l(phi) phi = phi, J_l(e_R)^-1 e_R = e_R, and with omega = omega_ref

    e_R' = -ko e_R,   e_R(t) = exp(-ko t) e_R(0):

the axis stays fixed and the angle decays as exp(-ko t), from any start with |e_R(0)| < pi. This
holds when the 6 task rows are met (n = 6 and A6 regular, or n >= 7 with the pseudo-inverse
undamped), so that omega = omega_ref and s' = s'_c (the position rows give xi' = v), and
theta' = theta'_ref (the kinematic loop; the dynamic controller (37) makes theta' -> theta'_ref).
With the plain feed-forward omega_d instead of R_e omega_d, the norm would still decay as
exp(-ko t) (e_R . e_R' = e_R . (omega - omega_d), because J_l(e)^-T e = e and R_e^T e_R = e_R),
but the axis of e_R would turn (the two agree where e_R = 0).

`so3_exp` and `so3_log` are smooth to any order of forward-mode differentiation near the angle 0
(power series in the squared angle there) and accurate near pi (the axis from the symmetric part
of R there); the logarithm is discontinuous at exactly pi, as it must be.
"""

from __future__ import annotations

import abc
import math
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..geometry import PathPoint
from ..robots import AbstractArm

#: the squared angle below which exp and log use their power series
_SERIES = 1e-2
#: (-1)^k / (2k+1)!: sin(a)/a;  (-1)^k / (2k+2)!: (1 - cos a)/a^2;  as series in y = a^2
_SINC = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(8))
_COSC = tuple((-1) ** k / math.factorial(2 * k + 2) for k in range(8))
#: (2k)! / (4^k (k!)^2 (2k+1)): asin(x)/x as a series in y = x^2
_ASINC = tuple(math.factorial(2 * k) / (4**k * math.factorial(k) ** 2 * (2 * k + 1)) for k in range(9))


def _series(y, coefficients):
    out = jnp.zeros_like(y) + coefficients[-1]
    for c in coefficients[-2::-1]:
        out = out * y + c
    return out


def skew(v) -> Float[Array, "3 3"]:
    """[v]x with [v]x w = v x w."""
    x, y, z = v[0], v[1], v[2]
    o = jnp.zeros_like(x)
    return jnp.stack([jnp.stack([o, -z, y]), jnp.stack([z, o, -x]), jnp.stack([-y, x, o])])


def vee(S) -> Float[Array, "3"]:
    """The vector of the skew-symmetric part of S: vee([v]x) = v."""
    return 0.5 * jnp.stack([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def so3_exp(phi) -> Float[Array, "3 3"]:
    """exp([phi]x) = I + sin(a)/a K + (1 - cos a)/a^2 K^2, K = [phi]x, a = |phi| (Rodrigues)."""
    phi = jnp.asarray(phi, dtype=float)
    y = phi @ phi
    small = y < _SERIES
    a = jnp.sqrt(jnp.where(small, 1.0, y))
    sinc = jnp.where(small, _series(y, _SINC), jnp.sin(a) / a)
    half = jnp.sin(0.5 * a) / a
    cosc = jnp.where(small, _series(y, _COSC), 2.0 * half * half)
    K = skew(phi)
    return jnp.eye(3) + sinc * K + cosc * (K @ K)


def so3_log(R) -> Float[Array, "3"]:
    """phi with exp([phi]x) = R, |phi| <= pi (the rotation vector, as scipy's as_rotvec).

    With c = cos a = (tr R - 1)/2 and v = vee(R) = sin(a) n: for c >= 0 (a <= pi/2),
    phi = a / sin(a) v, a/sin(a) = asin(x)/x of x^2 = |v|^2 (a series for small angles, smooth at
    the identity); for c < 0 the axis n is the largest column of (R + R^T)/2 - c I = (1 - c) n n^T,
    its sign that of n . v, and a = atan2(n . v, c) (accurate near pi, where v -> 0)."""
    R = jnp.asarray(R, dtype=float)
    v = vee(R)
    c = 0.5 * (jnp.trace(R) - 1.0)
    # a <= pi/2
    y = v @ v
    small = y < _SERIES
    x = jnp.sqrt(jnp.where(small, 1.0, y))
    near = jnp.where(small, _series(y, _ASINC), jnp.arctan2(x, jnp.where(small, 1.0, c)) / x) * v
    # a > pi/2
    B = 0.5 * (R + R.T) - c * jnp.eye(3)
    col = B[:, jnp.argmax(jnp.diag(B))]
    wide = c >= 0.0
    n = col / jnp.sqrt(jnp.where(wide, 1.0, col @ col))
    n = jnp.where(n @ v < 0.0, -n, n)
    far = jnp.arctan2(n @ v, jnp.where(wide, -1.0, c)) * n
    return jnp.where(wide, near, far)


def tool_rotation_from_rpy(roll, pitch, yaw) -> Float[Array, "3 3"]:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (rad): roll about x, then pitch about y, then yaw about z,
    all about the fixed axes (URDF's rpy; scipy's Rotation.from_euler("xyz", [roll, pitch, yaw])).
    As a tool rotation R_t the fixed axes are the path frame's (x = T, y = N1, z = N2)."""
    def axis(i, a):
        return so3_exp(jnp.asarray(a, dtype=float) * jnp.eye(3)[i])

    return axis(2, yaw) @ axis(1, pitch) @ axis(0, roll)


def path_angular_velocity(point: PathPoint, ds) -> Float[Array, "3"]:
    """omega_d = s' (w T - k2 N1 + k1 N2): the angular velocity of the path frame Q = [T N1 N2]
    when the foot point moves at s' = `ds` (Q' = [omega_d]x Q)."""
    return ds * (point.w * point.T - point.k2 * point.N1 + point.k1 * point.N2)


def _is_concrete(*xs) -> bool:
    return not any(isinstance(x, jax.core.Tracer) for x in xs)


class AbstractOrientationTask(eqx.Module):
    """Rows added to the kinematic controller's position task (36): `rows` gives k rows J_k of
    the joint velocities and their commanded values v_k, so that the task is
    [Pbar J; J_k] theta'_ref = [v; v_k]. `n_rows` is k."""

    #: what `[task] orientation` calls it
    name: ClassVar[str] = ""
    n_rows: ClassVar[int] = 0

    def check(self, arm: AbstractArm) -> None:
        """Raise ValueError where `arm` cannot carry this task (host code; `rows` calls it too)."""

    @abc.abstractmethod
    def rows(self, arm: AbstractArm, theta, point: PathPoint, ds_commanded):
        """(J_k (k x n), v_k (k,)) at joints theta, the path frame `point` at the foot point and
        the commanded path rate s'_c = `ds_commanded`."""

    @abc.abstractmethod
    def error(self, arm: AbstractArm, theta, point: PathPoint) -> Float[Array, "3"]:
        """The orientation error e_R (world frame, rad; zeros where the task has none)."""

    def singularity_margin(self, arm: AbstractArm, theta) -> Float[Array, ""]:
        """The distance of the whole task from a singularity (the `singular` stop): the arm's
        position margin where the task has no rows of its own."""
        return arm.singularity_margin(theta)


class FreeOrientation(AbstractOrientationTask):
    """No orientation task: the tool turns freely (the 3-D position task of (36) alone)."""

    name: ClassVar[str] = "free"

    def rows(self, arm, theta, point, ds_commanded):
        theta = jnp.asarray(theta)
        return jnp.zeros((0, theta.shape[0]), theta.dtype), jnp.zeros((0,), theta.dtype)

    def error(self, arm, theta, point):
        return jnp.zeros(3, jnp.asarray(theta).dtype)


class PathOrientation(AbstractOrientationTask):
    """The tool held at `tool_rotation` R_t relative to the path frame: R_d = Q R_t, the error
    e_R = log(R R_d^T)^vee decaying as exp(-ko t) (the module's docstring). Rows: the angular
    rows J_omega of the arm's geometric Jacobian, commanded omega_ref = R R_d^T omega_d - ko e_R.
    Needs an arm with n >= 6 joints that gives its tool rotation and geometric Jacobian
    (`tool_pose(theta) -> (R, p)`, `geometric_jacobian(theta)` with the angular rows last, as
    `robots.TreeArm`)."""

    name: ClassVar[str] = "path"
    n_rows: ClassVar[int] = 3
    tool_rotation: Float[Array, "3 3"] = eqx.field(converter=lambda x: jnp.asarray(x, dtype=float))
    ko: Float[Array, ""] = eqx.field(default=1.0, converter=lambda x: jnp.asarray(x, dtype=float))

    def __check_init__(self):
        if not _is_concrete(self.tool_rotation, self.ko):
            return
        R = np.asarray(self.tool_rotation)
        if R.shape[-2:] != (3, 3) or not np.all(np.isfinite(R)):
            raise ValueError(f"tool_rotation must be a finite 3 x 3 matrix, got shape {R.shape}")
        orthogonal = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-2, -1)) < 1e-6
        if not np.all(orthogonal & (np.linalg.det(R) > 0)):
            raise ValueError("tool_rotation must be a rotation matrix (R^T R = I to 1e-6, det R = +1); "
                             f"got {np.round(R, 6).tolist()}")
        ko = np.asarray(self.ko)
        if not np.all(ko >= 0):
            raise ValueError(f"ko must be >= 0 (1/s), got {ko.tolist()}")

    def check(self, arm):
        n = arm.n_joints
        if n < 6:
            raise ValueError(f"orientation = 'path' needs an arm with at least 6 joints; the arm has {n}")
        missing = [m for m in ("tool_pose", "geometric_jacobian") if not callable(getattr(arm, m, None))]
        if missing:
            raise ValueError(f"orientation = 'path' needs an arm model that gives its tool rotation and angular "
                             f"Jacobian ({', '.join(missing)}, as a TreeArm from a URDF/MJCF file or a bundled arm); "
                             f"{type(arm).__name__} has none")

    def desired(self, point: PathPoint) -> Float[Array, "3 3"]:
        """R_d = Q R_t."""
        return point.Q @ self.tool_rotation

    def error(self, arm, theta, point):
        self.check(arm)
        R, _ = arm.tool_pose(theta)
        return so3_log(R @ self.desired(point).T)

    def singularity_margin(self, arm, theta):
        """min(the arm's position margin, sigma_min / sigma_max of the 6 x n geometric Jacobian with
        its linear rows divided by the tool point's distance from the base, at least 0.1 m) - so
        that a wrist singularity, where the angular rows lose rank, stops the run too."""
        J = arm.geometric_jacobian(theta)
        length = jnp.maximum(jnp.linalg.norm(arm.fk(theta)), 0.1)
        sv = jnp.linalg.svd(jnp.concatenate([J[:3] / length, J[3:]]), compute_uv=False)
        return jnp.minimum(arm.singularity_margin(theta), sv[-1] / sv[0])

    def rows(self, arm, theta, point, ds_commanded):
        self.check(arm)
        R, _ = arm.tool_pose(theta)
        R_e = R @ self.desired(point).T
        omega_ref = R_e @ path_angular_velocity(point, ds_commanded) - self.ko * so3_log(R_e)
        return arm.geometric_jacobian(theta)[3:], omega_ref


#: `[task] orientation` names
ORIENTATIONS = {"free": FreeOrientation, "path": PathOrientation}
