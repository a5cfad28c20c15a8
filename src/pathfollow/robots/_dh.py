"""A `TreeArm` from a Denavit-Hartenberg table, standard (distal) or modified (proximal, Craig)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Literal, NamedTuple

import jax.numpy as jnp
import numpy as np

from .._kinds import GRAVITY
from .._limits import MAX_JOINTS
from ._load import ArmFileError
from ._tree import JOINT_TYPES, TreeArm

DH_TABLE = "DH table"


class DHRow(NamedTuple):
    """One joint and the link it moves (see `from_dh`). Lengths in m, angles in rad, mass in kg,
    inertia in kg m^2."""

    type: str
    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0
    mass: float = 0.0
    com: Sequence[float] = (0.0, 0.0, 0.0)
    inertia: Sequence = (0.0, 0.0, 0.0)
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    effort: float = math.inf
    name: str | None = None


def _rot_x(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _tool_rotation(value) -> np.ndarray:
    """The tool's axes in the last frame: identity for None, [roll, pitch, yaw] (URDF's rpy) or a
    3 x 3 rotation matrix; anything else is an `ArmFileError` naming tool_rotation."""
    if value is None:
        return np.eye(3)
    try:
        R = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        R = np.full(1, np.nan)
    if R.shape == (3,) and np.all(np.isfinite(R)):
        roll, pitch, yaw = (float(x) for x in R)
        return _rot_z(yaw) @ _rot_y(pitch) @ _rot_x(roll)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ArmFileError(DH_TABLE, "tool_rotation", "must be [roll, pitch, yaw] (rad) or a 3 x 3 rotation matrix")
    if not (np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0):
        raise ArmFileError(DH_TABLE, "tool_rotation", "must be a rotation matrix (R^T R = I to 1e-6, det R = +1); its "
                           "columns are the tool's axes in the last frame")
    return R


def _row(i: int, row) -> DHRow:
    try:
        if isinstance(row, Mapping):
            row = dict(row)
            limits = row.pop("limits", None)  # [lower, upper] in one key, as the scenario file writes it
            if limits is not None:
                row["lower"], row["upper"] = (float(x) for x in limits)
            row = DHRow(**row)
        else:
            row = DHRow(*row)
    except (TypeError, ValueError) as exc:
        raise ArmFileError(DH_TABLE, f"row {i}", f"{exc}; fields: {', '.join(DHRow._fields)}") from None
    if row.type not in JOINT_TYPES:
        raise ArmFileError(DH_TABLE, f"row {i}", f"joint type {row.type!r} is not supported; valid: {', '.join(JOINT_TYPES)}")
    return row


def _inertia(i: int, row: DHRow) -> np.ndarray:
    I = np.asarray(row.inertia, dtype=float)
    I = np.diag(I) if I.shape == (3,) else I
    if I.shape != (3, 3) or not np.all(np.isfinite(I)) or not np.allclose(I, I.T, rtol=1e-12, atol=1e-15):
        raise ArmFileError(DH_TABLE, f"row {i}", "inertia must be 3 principal values or a symmetric 3 x 3 matrix")
    eig = np.linalg.eigvalsh(I)
    if eig.min() < -1e-12 * max(1.0, eig.max()):
        raise ArmFileError(DH_TABLE, f"row {i}", f"inertia must be positive semi-definite, has eigenvalue {eig.min()!r}")
    if eig[2] > eig[0] + eig[1] + 1e-12 * max(1.0, eig[2]):  # a rigid body's principal moments: I3 <= I1 + I2
        raise ArmFileError(DH_TABLE, f"row {i}", f"inertia violates the triangle inequality: principal moment {eig[2]!r} "
                           f"exceeds the sum of the others {eig[0]!r} + {eig[1]!r} (no rigid body has it)")
    return 0.5 * (I + I.T)


def from_dh(
    rows: Sequence,
    convention: Literal["standard", "modified"] = "standard",
    gravity: float = GRAVITY,
    tool_offset: Sequence[float] = (0.0, 0.0, 0.0),
    home: Sequence[float] | None = None,
    tool_rotation: Sequence | None = None,
) -> TreeArm:
    """A serial arm from a Denavit-Hartenberg table, built directly (no file, no MuJoCo: a thin
    stick's zero inertia about its own axis is allowed here).

    Each row is a `DHRow`, a mapping with its field names, or a tuple in its order:
    (type, a=0, alpha=0, d=0, theta=0, mass=0, com=(0, 0, 0), inertia=(0, 0, 0), lower=-inf,
    upper=inf, velocity=inf, effort=inf, name=None) -

    - type: "revolute" (the joint variable q_i adds to theta) or "prismatic" (q_i adds to d);
    - a, alpha, d, theta: the row's DH parameters (m, rad), theta and d the offsets at q_i = 0;
    - mass (>= 0), com (3,) and inertia about the centre of mass (3 principal values along the
      frame's axes, or a symmetric positive semi-definite 3 x 3) of the link the joint moves, in
      that link's DH frame i;
    - lower, upper, velocity, effort: the joint's limits (a mapping may give limits=[lower, upper]
      instead); name: the joint's (default "joint<i>").

    convention="standard" (distal): ^{i-1}T_i = Rot_z(theta_i) Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i),
    joint i moves along or about z_{i-1}; "modified" (proximal, Craig): ^{i-1}T_i = Rot_x(alpha_{i-1})
    Trans_x(a_{i-1}) Rot_z(theta_i) Trans_z(d_i), row i holding a_{i-1} and alpha_{i-1}, joint i on z_i.
    Frame 0 is the base; the tool frame is frame n moved by `tool_offset` (m, along frame n's
    axes) and turned by `tool_rotation`: [roll, pitch, yaw] (rad, R = Rz(yaw) Ry(pitch) Rx(roll)
    about frame n's axes, as a URDF joint's rpy) or a 3 x 3 rotation matrix whose columns are the
    tool's axes in frame n (RTB's Panda: tool_offset (0, 0, 0.107 + 0.1034), tool_rotation
    (0, 0, -pi/4)); default none: the tool's axes are frame n's. gravity is `gravity` m/s^2 along
    -z_0. home defaults to zeros moved into the limits."""
    if convention not in ("standard", "modified"):
        raise ArmFileError(DH_TABLE, "convention", f"{convention!r} is not a DH convention; valid: standard, modified")
    rows = [_row(i, r) for i, r in enumerate(rows)]
    if not rows:
        raise ArmFileError(DH_TABLE, "rows", "a DH table needs at least one row")
    if len(rows) > MAX_JOINTS:
        raise ArmFileError(DH_TABLE, "rows", f"{len(rows)} rows, more than the limit of {MAX_JOINTS} joints (MAX_JOINTS)")
    pos, rot, axis, anchor, mass, com, inertia = [], [], [], [], [], [], []
    for i, r in enumerate(rows):
        if not (math.isfinite(r.mass) and r.mass >= 0):
            raise ArmFileError(DH_TABLE, f"row {i}", f"mass must be >= 0, got {r.mass!r}")
        if not (r.velocity >= 0 and r.effort >= 0):
            raise ArmFileError(DH_TABLE, f"row {i}", f"velocity and effort limits must be >= 0, got {r.velocity!r}, {r.effort!r}")
        if not r.lower <= r.upper:
            raise ArmFileError(DH_TABLE, f"row {i}", f"lower limit {r.lower!r} above upper limit {r.upper!r}")
        Rx, px = _rot_x(r.alpha), np.array([r.a, 0.0, 0.0])
        Rz, pz = _rot_z(r.theta), np.array([0.0, 0.0, r.d])
        if convention == "standard":  # placement Rz Tz Tx Rx; the joint on z_{i-1}, seen from frame i
            R, p = Rz @ Rx, pz + Rz @ px
            axis.append(Rx.T @ np.array([0.0, 0.0, 1.0]))
            anchor.append(-Rx.T @ px)
        else:  # placement Rx Tx Rz Tz; the joint on z_i through its origin
            R, p = Rx @ Rz, px + Rx @ pz
            axis.append(np.array([0.0, 0.0, 1.0]))
            anchor.append(np.zeros(3))
        pos.append(p)
        rot.append(R)
        mass.append(float(r.mass))
        c = np.asarray(r.com, dtype=float)
        if c.shape != (3,):
            raise ArmFileError(DH_TABLE, f"row {i}", "com must be 3 numbers")
        com.append(c)
        inertia.append(_inertia(i, r))
    tool_rot = _tool_rotation(tool_rotation)
    tool_offset = tool_rot.T @ np.broadcast_to(np.asarray(tool_offset, dtype=float), (3,))  # along the tool's axes
    lower = np.array([r.lower for r in rows], dtype=float)
    upper = np.array([r.upper for r in rows], dtype=float)
    home = np.clip(np.zeros(len(rows)), lower, upper) if home is None else np.asarray(home, dtype=float)
    f64 = lambda x: jnp.asarray(np.asarray(x, dtype=float))
    return TreeArm(
        joint_names=tuple(r.name or f"joint{i + 1}" for i, r in enumerate(rows)),
        joint_types=tuple(r.type for r in rows),
        parents=tuple(range(-1, len(rows) - 1)),
        body_names=tuple(f"link{i + 1}" for i in range(len(rows))),
        tool_body=f"link{len(rows)}",
        body_pos=f64(pos),
        body_rot=f64(rot),
        joint_axis=f64(axis),
        joint_anchor=f64(anchor),
        mass=f64(mass),
        com=f64(com),
        inertia=f64(inertia),
        armature=f64(np.zeros(len(rows))),
        tool_pos=f64(np.zeros(3)),
        tool_rot=f64(tool_rot),
        tool_offset=f64(tool_offset),
        gravity_vector=f64([0.0, 0.0, -float(gravity)]),
        lower=f64(lower),
        upper=f64(upper),
        velocity_limits=f64([r.velocity for r in rows]),
        effort_limits=f64([r.effort for r in rows]),
        home=f64(home),
    )
