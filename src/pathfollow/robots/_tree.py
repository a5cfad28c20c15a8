"""Any fixed-base arm of revolute and prismatic joints as a kinematic tree, its dynamics (1) by
the composite-rigid-body algorithm (M) and the recursive Newton-Euler algorithm (C theta' + D),
all in JAX; the loaders (`from_mjcf`, `from_urdf`, `from_dh`) build it from a file or a table."""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._arm import AbstractArm, ArmSource

JOINT_TYPES = ("revolute", "prismatic")


def _skew(v):
    """[v]x for a stack of 3-vectors (..., 3) -> (..., 3, 3): [v]x w = v x w."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = jnp.zeros_like(x)
    return jnp.stack([jnp.stack([o, -z, y], -1), jnp.stack([z, o, -x], -1), jnp.stack([-y, x, o], -1)], -2)


#: contractions up to this length are written out as products and sums (`_mm`, `_mv`); longer
#: ones (the spatial 6 x 6 algebra, n joints) are a product and a sum. Measured on panda-helix
#: (bench/RESULTS-controller.md, "Levers"): writing out the 6- and 7-term ones as well (8) made
#: the controller's step 5 % faster but the closed-loop solve's compile 1.2x and its warm run
#: 1.9x slower (not isolated further: XLA's fusions of the long written-out sums)
UNROLL = 3


def _mm(a, b):
    """a @ b over the last two axes. A short contraction (<= UNROLL: the rotations' 3) is written
    out as products and sums: elementwise work that XLA fuses into its neighbours, where a
    matrix-multiply call or a reduction would be a kernel of its own on the CPU, each with a
    fixed cost per call of the controller's step (bench/RESULTS-controller.md)."""
    k = a.shape[-1]
    if k > UNROLL:
        return jnp.sum(a[..., :, :, None] * b[..., None, :, :], axis=-2)
    out = a[..., :, 0:1] * b[..., None, 0, :]
    for j in range(1, k):
        out = out + a[..., :, j:j + 1] * b[..., None, j, :]
    return out


def _mv(a, v):
    """a @ v over the last axes, as `_mm`."""
    k = a.shape[-1]
    if k > UNROLL:
        return jnp.sum(a * v[..., None, :], axis=-1)
    out = a[..., 0] * v[..., None, 0]
    for j in range(1, k):
        out = out + a[..., j] * v[..., None, j]
    return out


def _rowdot(a, b):
    """sum of a * b over the last axis, as `_mm`."""
    return _mv(a[..., None, :], b)[..., 0]


def _select_sum(mask: np.ndarray, x):
    """out_i = sum of x_j over the j with mask[i, j] (mask: a static 0/1 matrix, the tree's
    ancestry): the tree's sums over a body's ancestors or subtree as additions of the rows
    that enter, no product with the matrix's zeros."""
    rows = []
    for i in range(mask.shape[0]):
        js = np.flatnonzero(mask[i])
        row = x[js[0]] if len(js) else jnp.zeros_like(x[0])
        for j in js[1:]:
            row = row + x[j]
        rows.append(row)
    return jnp.stack(rows)


def _motion_cross(v, m):
    """v x m for spatial motion vectors [w; v_O] (..., 6)."""
    w, u = v[..., :3], v[..., 3:]
    mw, mu = m[..., :3], m[..., 3:]
    return jnp.concatenate([jnp.cross(w, mw), jnp.cross(w, mu) + jnp.cross(u, mw)], -1)


def _force_cross(v, f):
    """v x* f for a spatial motion vector v = [w; v_O] and a force f = [n_O; f] (..., 6)."""
    w, u = v[..., :3], v[..., 3:]
    n, fl = f[..., :3], f[..., 3:]
    return jnp.concatenate([jnp.cross(w, n) + jnp.cross(u, fl), jnp.cross(w, fl)], -1)


class TreeArm(AbstractArm):
    """A fixed-base arm: n bodies, each moved by one revolute or prismatic joint, in a tree whose
    root is the fixed base (world frame: the base's frame; gravity `gravity_vector` in it).

    Joint i's body frame, in its parent's body frame (the base for parent -1), is

        X_i(theta_i) = (body_rot_i, body_pos_i) . J_i(theta_i),

    J_i a rotation by theta_i about the unit `joint_axis_i` through the point `joint_anchor_i`
    (revolute) or a translation by theta_i along it (prismatic), axis and anchor in the body's own
    frame; theta = 0 is the placement (body_pos, body_rot). Body i has mass `mass_i`, centre of
    mass `com_i` and inertia `inertia_i` about the centre of mass (3 x 3), both in its own frame;
    `armature_i` (a rotor inertia, MuJoCo's dof_armature) adds to M_ii. The tool frame is fixed in
    the last body: orientation `tool_rot`, origin `tool_pos + tool_rot @ tool_offset` (the end
    effector's frame, then the offset along its axes). `damping` (None: none given) is the file's
    viscous joint damping (MuJoCo's dof_damping; N m s/rad, N s/m): not part of (1)'s M, C, D, a
    plant may apply it (`plants.RigidBodyPlant(damping=...)`, `[plant] damping = "model"`).
    `source` is the file it was read from (`ArmSource`; None for a DH table).

    p = k(theta) (33) is the tool frame's origin; J (34) is assembled from the joint axes
    (revolute: z_i x (p - o_i), prismatic: z_i); M by the composite-rigid-body algorithm,
    C theta' + D (`bias`) by recursive Newton-Euler with the base accelerating against gravity,
    D = that at theta' = 0, and C from the Christoffel symbols of M (shared with `EnergyArm`), so
    that M' - 2C is skew-symmetric (2). Spatial vectors are [angular; linear] in the base frame,
    about its origin. Every number is an array leaf (change one with `eqx.tree_at`, vmap over
    many); names, joint types and the tree are static."""

    #: joint limits are read from the file: a run stops at them (`simulation.ClosedLoop`)
    limited: ClassVar[bool] = True
    takes_mass_scale: ClassVar[bool] = True
    takes_payload: ClassVar[bool] = True

    joint_names: tuple[str, ...] = eqx.field(static=True)
    joint_types: tuple[str, ...] = eqx.field(static=True)
    parents: tuple[int, ...] = eqx.field(static=True)
    body_names: tuple[str, ...] = eqx.field(static=True)
    tool_body: str = eqx.field(static=True)
    body_pos: Float[Array, "n 3"]
    body_rot: Float[Array, "n 3 3"]
    joint_axis: Float[Array, "n 3"]
    joint_anchor: Float[Array, "n 3"]
    mass: Float[Array, " n"]
    com: Float[Array, "n 3"]
    inertia: Float[Array, "n 3 3"]
    armature: Float[Array, " n"]
    tool_pos: Float[Array, "3"]
    tool_rot: Float[Array, "3 3"]
    tool_offset: Float[Array, "3"]
    gravity_vector: Float[Array, "3"]
    lower: Float[Array, " n"]
    upper: Float[Array, " n"]
    velocity_limits: Float[Array, " n"]
    effort_limits: Float[Array, " n"]
    home: Float[Array, " n"]
    damping: Float[Array, " n"] | None = None
    source: ArmSource | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        n = len(self.joint_names)
        if not (len(self.joint_types) == len(self.parents) == len(self.body_names) == n) or n == 0:
            raise ValueError("TreeArm needs one joint type, parent and body name per joint, and at least one joint")
        bad = [t for t in self.joint_types if t not in JOINT_TYPES]
        if bad:
            raise ValueError(f"TreeArm joint types must be in {JOINT_TYPES}, got {bad}")
        if any(not -1 <= p < i for i, p in enumerate(self.parents)):
            raise ValueError(f"TreeArm parents must precede their children (parents[i] < i), got {self.parents}")

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    # -- the tree, static ---------------------------------------------------------------------

    def _ancestry(self) -> np.ndarray:
        """A[i, j] = 1 where body i is body j or one of its ancestors (numpy, static)."""
        n = self.n_joints
        A = np.eye(n)
        for j in range(n):
            p = self.parents[j]
            while p >= 0:
                A[p, j] = 1.0
                p = self.parents[p]
        return A

    def _revolute(self) -> np.ndarray:
        return np.array([t == "revolute" for t in self.joint_types])

    # -- kinematics -----------------------------------------------------------------------------

    def _frames(self, theta):
        """World rotation and origin of every body (n, 3, 3), (n, 3); world joint axes z and
        anchors o (n, 3). Each body's motion in its parent's frame, for all bodies at once, as one
        4 x 6 block Y_i = [R_i p_i z_i o_i; 0 0 0 1 0 1] (rotation, origin, axis, anchor); then
        one Python loop over the bodies at trace time, one 3 x 4 by 4 x 6 product each,
        W_i = [R p]_parent Y_i (the Panda's frames: 17 kernels on the CPU, against 35 with the
        four quantities of a body computed apart; bench/RESULTS-controller.md)."""
        theta = jnp.asarray(theta)
        rev = self._revolute()
        a, c, B = self.joint_axis, self.joint_anchor, self.body_rot
        angle = jnp.where(rev, theta, 0.0)
        K = _skew(a)
        s, co = jnp.sin(angle)[:, None, None], jnp.cos(angle)[:, None, None]
        R_loc = jnp.eye(3) + s * K + (1.0 - co) * _mm(K, K)  # Rodrigues; the identity where prismatic
        p_loc = jnp.where(rev[:, None], c - _mv(R_loc, c), a * theta[:, None])
        columns = [_mm(B, R_loc), (self.body_pos + _mv(B, p_loc))[..., None], _mv(B, a)[..., None],
                   (self.body_pos + _mv(B, c))[..., None]]
        Y = jnp.concatenate([jnp.concatenate(columns, -1),
                             jnp.broadcast_to(jnp.asarray([0.0, 0.0, 0.0, 1.0, 0.0, 1.0]), (self.n_joints, 1, 6))], -2)
        W = []
        for i, par in enumerate(self.parents):
            W.append(Y[i, :3] if par < 0 else _mm(W[par][:, :4], Y[i]))
        W = jnp.stack(W)
        return W[:, :, :3], W[:, :, 3], W[:, :, 4], W[:, :, 5]

    def _tool(self, R_last, p_last):
        R = _mm(R_last, self.tool_rot)
        return R, p_last + _mv(R_last, self.tool_pos) + _mv(R, self.tool_offset)

    def with_payload(self, mass, com=(0.0, 0.0, 0.0)) -> TreeArm:
        """This arm carrying a point mass `mass` [kg] at `com` [m] in the tool frame (from the tool
        point, along the tool's axes): merged into the last body's mass, centre of mass and
        inertia (parallel-axis theorem) - e.g. the plant's arm with a payload its controller does
        not know."""
        m0, c0, I0 = self.mass[-1], self.com[-1], self.inertia[-1]
        mp = jnp.asarray(mass, dtype=float)
        cp = self.tool_pos + _mv(self.tool_rot, self.tool_offset + jnp.asarray(com, dtype=float))
        m = m0 + mp
        c = (m0 * c0 + mp * cp) / m

        def shift(d):
            return jnp.dot(d, d) * jnp.eye(3) - jnp.outer(d, d)

        inertia = I0 + m0 * shift(c0 - c) + mp * shift(cp - c)
        return eqx.tree_at(lambda a: (a.mass, a.com, a.inertia), self,
                           (self.mass.at[-1].set(m), self.com.at[-1].set(c), self.inertia.at[-1].set(inertia)))

    def with_mass_scale(self, scale) -> TreeArm:
        """This arm with each body's mass and inertia multiplied by scale[i] (centres of mass kept)."""
        scale = jnp.broadcast_to(jnp.asarray(scale, dtype=float), self.mass.shape)
        return eqx.tree_at(lambda a: (a.mass, a.inertia), self, (self.mass * scale, self.inertia * scale[:, None, None]))

    def tool_pose(self, theta) -> tuple[Float[Array, "3 3"], Float[Array, "3"]]:
        """(R, p): orientation and origin of the tool frame in the base frame."""
        R, p, _, _ = self._frames(theta)
        return self._tool(R[-1], p[-1])

    def body_poses(self, theta) -> tuple[Float[Array, "n 3 3"], Float[Array, "n 3"]]:
        """(R, p): every body's orientation and origin in the base frame, in joint order (the
        frames a 3-D view moves each link's geometry with)."""
        R, p, _, _ = self._frames(theta)
        return R, p

    def fk(self, theta):
        """p = k(theta) (33): the tool frame's origin."""
        return self.tool_pose(theta)[1]

    def _columns(self, z, o, p_tool):
        """Linear and angular velocity of the tool point per unit joint rate (n, 3) each."""
        rev = self._revolute()[:, None]
        on_path = jnp.asarray(self._ancestry()[:, -1])[:, None]  # joints that move the tool's body
        lin = jnp.where(rev, jnp.cross(z, p_tool - o), z) * on_path
        ang = jnp.where(rev, z, 0.0) * on_path
        return lin, ang

    def geometric_jacobian(self, theta) -> Float[Array, "6 n"]:
        """[v; w] = J_g theta': the tool point's linear velocity over the angular velocity, both in
        base axes (Pinocchio's LOCAL_WORLD_ALIGNED); from the joint axes, no differentiation."""
        R, p, z, o = self._frames(theta)
        _, p_tool = self._tool(R[-1], p[-1])
        lin, ang = self._columns(z, o, p_tool)
        return jnp.concatenate([lin.T, ang.T], 0)

    def jacobian(self, theta):
        """J = dk/dtheta (34) in closed form: column i is z_i x (p - o_i) for a revolute joint
        (axis z_i through o_i), z_i for a prismatic one."""
        R, p, z, o = self._frames(theta)
        _, p_tool = self._tool(R[-1], p[-1])
        return self._columns(z, o, p_tool)[0].T

    def joint_limits(self):
        """(lower, upper) position limits from the file; -inf, inf where a joint is unlimited."""
        return self.lower, self.upper

    # -- dynamics -------------------------------------------------------------------------------

    #: per body, the entries of `inertial_parameters`: mass, first moment m c and the inertia about
    #: the body's origin, in the body's axes (Pinocchio's dynamicParameters, in another order)
    PARAMETERS: ClassVar[tuple[str, ...]] = ("m", "mx", "my", "mz", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")

    def inertial_parameter_names(self) -> tuple[str, ...]:
        """"<body>.m", "<body>.mx", ... (`PARAMETERS`) for each body, in joint order."""
        return tuple(f"{b}.{p}" for b in self.body_names for p in self.PARAMETERS)

    def inertial_parameters(self):
        """pi (10 n): per body m, m c, and the inertia about the body's origin (parallel-axis from
        the centre of mass): M, C theta' and D are linear in them."""
        m, c = self.mass, self.com
        Io = self.inertia + m[:, None, None] * (jnp.sum(c * c, -1)[:, None, None] * jnp.eye(3)
                                                - c[:, :, None] * c[:, None, :])
        return jnp.concatenate([m[:, None], m[:, None] * c, Io[:, [0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]], -1).ravel()

    def with_inertial_parameters(self, pi) -> TreeArm:
        """This arm with the inertial parameters `pi` (`inertial_parameters`); a body of mass 0
        keeps its centre of mass at the origin. `reference_torque` uses pi directly instead."""
        m, h, Io = self._split(pi)
        safe = jnp.where(m > 0, m, 1.0)
        c = jnp.where((m > 0)[:, None], h / safe[:, None], 0.0)
        inertia = Io - m[:, None, None] * (jnp.sum(c * c, -1)[:, None, None] * jnp.eye(3) - c[:, :, None] * c[:, None, :])
        return eqx.tree_at(lambda a: (a.mass, a.com, a.inertia), self, (m, c, inertia))

    def _split(self, pi):
        """(m (n,), m c (n, 3), inertia about the origin (n, 3, 3)) from pi (10 n)."""
        p = jnp.reshape(jnp.asarray(pi), (self.n_joints, 10))
        xx, yy, zz, xy, xz, yz = (p[:, 4 + i] for i in range(6))
        Io = jnp.stack([jnp.stack([xx, xy, xz], -1), jnp.stack([xy, yy, yz], -1), jnp.stack([xz, yz, zz], -1)], -2)
        return p[:, 0], p[:, 1:4], Io

    def _spatial(self, theta, pi=None):
        """Motion subspaces S (n, 6) and spatial inertias I (n, 6, 6), in base axes about the
        base's origin; with inertial parameters pi, I is built from them linearly (None: the
        arm's own mass, centre of mass and inertia)."""
        R, p, z, o = self._frames(theta)
        rev = self._revolute()[:, None]
        S = jnp.concatenate([jnp.where(rev, z, 0.0), jnp.where(rev, jnp.cross(o, z), z)], -1)
        if pi is None:  # the arm's own: from the centre of mass directly (fewer products)
            c = p + _mv(R, self.com)
            Ic = _mm(_mm(R, self.inertia), jnp.swapaxes(R, -1, -2))
            m = self.mass[:, None, None]
            C = _skew(c)
            top = jnp.concatenate([Ic + m * _mm(C, jnp.swapaxes(C, -1, -2)), m * C], -1)
            bottom = jnp.concatenate([m * jnp.swapaxes(C, -1, -2), m * jnp.eye(3)], -1)
            return S, jnp.concatenate([top, bottom], -2)
        m, h, Io = self._split(pi)
        hw = _mv(R, h)  # first moment about the body's origin, base axes
        Iw = _mm(_mm(R, Io), jnp.swapaxes(R, -1, -2))
        P, H = _skew(p), _skew(hw)
        m3 = m[:, None, None]
        I_O = Iw - _mm(H, P) - _mm(P, H) - m3 * _mm(P, P)  # about the base's origin (parallel axes)
        H_O = _skew(hw + m[:, None] * p)  # [m c]x about the base's origin
        top = jnp.concatenate([I_O, H_O], -1)
        bottom = jnp.concatenate([jnp.swapaxes(H_O, -1, -2), m3 * jnp.eye(3)], -1)
        return S, jnp.concatenate([top, bottom], -2)

    def reference_torque(self, theta, dtheta, v, a, pi=None):
        """M a + C(theta, theta') v + D with the spatial inertias built from pi linearly (no
        division by a mass): CRBA, two polarized RNEA passes and one with gravity."""
        theta, dtheta = jnp.asarray(theta), jnp.asarray(dtheta)
        S, I = self._spatial(theta, pi)
        gravity = self._rnea_at(S, I, jnp.zeros_like(theta), jnp.concatenate([jnp.zeros(3), -self.gravity_vector]))
        return _mv(self._crba(S, I), a) + self._polarized_one(S, I, dtheta, v) + gravity

    def mass_matrix(self, theta):
        """M(theta) by the composite-rigid-body algorithm: M_ij = S_i . I^c_j S_j for body i an
        ancestor of body j (I^c_j: the spatial inertia of j's subtree), plus the armature."""
        return self._crba(*self._spatial(theta))

    def _crba(self, S, I):
        """M for motion subspaces S and spatial inertias I (`mass_matrix`)."""
        A = self._ancestry()
        Ic = _select_sum(A, I)  # subtree of i: the bodies j with A[i, j]
        F = _mv(Ic, S)
        upper = jnp.asarray(A) * _mm(S, F.T)
        return upper + upper.T - jnp.diag(jnp.diag(upper)) + jnp.diag(self.armature)

    def _rnea(self, theta, dtheta):
        """Inverse dynamics at theta'' = 0: C(theta, theta') theta' + D(theta)."""
        S, I = self._spatial(theta)
        return self._rnea_at(S, I, dtheta, jnp.concatenate([jnp.zeros(3), -self.gravity_vector]))

    def _rnea_at(self, S, I, dtheta, a0):
        """The recursive Newton-Euler pass for given S, I and a base acceleration a0 (gravity:
        the base accelerates against it; zeros: the velocity product C(theta, theta') theta' alone)."""
        A = self._ancestry()
        Sd = S * dtheta[:, None]
        v = _select_sum(A.T, Sd)  # v_i = sum over the joints j on i's path of S_j theta'_j
        acc = a0 + _select_sum(A.T, _motion_cross(v, Sd))  # a_i = a0 + sum_j (v_j x S_j) theta'_j
        Iv = _mv(I, v)
        f = _mv(I, acc) + _force_cross(v, Iv)
        return _rowdot(S, _select_sum(A, f))  # tau_i = S_i . (sum of the forces of i's subtree)

    def _polarized(self, theta, dtheta, vs):
        """C(theta, theta') v for each row v of vs, with the Christoffel C: the bilinear form
        B(a, b) = C(theta, a) b is symmetric (Gamma_ijk = Gamma_ikj), so by polarization
        B(theta', v) = (h(theta' + v) - h(theta' - v)) / 4 with h(x) = C(theta, x) x, the RNEA
        without gravity - two passes per v, no derivative of M."""
        S, I = self._spatial(theta)
        zero = jnp.zeros(6, dtype=S.dtype)
        h = jax.vmap(lambda x: self._rnea_at(S, I, x, zero))
        return 0.25 * (h(dtheta + vs) - h(dtheta - vs))

    def _polarized_one(self, S, I, dtheta, v):
        """`_polarized` for one v, as two plain RNEA passes: a vmap over the pair costs about 1.6x
        as much under a sweep's own vmap (bench/RESULTS-arms.md)."""
        zero = jnp.zeros(6, dtype=S.dtype)
        return 0.25 * (self._rnea_at(S, I, dtheta + v, zero) - self._rnea_at(S, I, dtheta - v, zero))

    def bias(self, theta, dtheta):
        """C(theta, theta') theta' + D(theta) by recursive Newton-Euler (the torque at zero
        acceleration)."""
        return self._rnea(jnp.asarray(theta), jnp.asarray(dtheta))

    def gravity(self, theta):
        """D(theta): recursive Newton-Euler at theta' = 0."""
        theta = jnp.asarray(theta)
        return self._rnea(theta, jnp.zeros_like(theta))

    def coriolis(self, theta, dtheta):
        """C(theta, theta') of the Christoffel symbols of M (M' = C + C^T (2)): column k is
        C(theta, theta') e_k, by polarization of the RNEA's velocity product (`_polarized`)."""
        theta, dtheta = jnp.asarray(theta), jnp.asarray(dtheta)
        return self._polarized(theta, dtheta, jnp.eye(theta.shape[0], dtype=dtheta.dtype)).T

    def coriolis_times(self, theta, dtheta, v):
        """C(theta, theta') v (what (37) needs) by two RNEA passes (`_polarized`)."""
        theta, dtheta = jnp.asarray(theta), jnp.asarray(dtheta)
        return self._polarized_one(*self._spatial(theta), dtheta, jnp.asarray(v))
