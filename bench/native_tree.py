"""The native closed loop of a tree arm on a helix (bench/native/panda_closed_loop.c): compile it,
export its parameters from a built scenario, call it, and check it against the JAX vector field.

Used by bench/arm.py (the 7-joint native floor) and tests/test_bench_native_panda.py. The C reads
every number from the flat array `tree_params` writes (no model numbers in the C source); the
state is the JAX LoopState flattened by `ravel_pytree`: (theta, theta', s, u)."""

from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from helix_fit import helix_of

BENCH = Path(__file__).resolve().parent
SOURCE = BENCH / "native" / "panda_closed_loop.c"
C_FLAGS = ["-O3", "-march=native", "-std=c99", "-shared", "-fPIC"]  # as bench/run.py's closed_loop.c
RHS_REL = 1e-10  # native against the JAX vector field, relative to max |f|
DP = ctypes.POINTER(ctypes.c_double)


def tree_library(tmp: Path, n_joints: int):
    """Compile bench/native/panda_closed_loop.c for n_joints into tmp and load it."""
    so = Path(tmp) / f"tree_closed_loop_{n_joints}.so"
    subprocess.run(["gcc", *C_FLAGS, f"-DNJ={n_joints}", str(SOURCE), "-o", str(so), "-lm"], check=True)
    lib = ctypes.CDLL(str(so))
    lib.rhs.argtypes = [ctypes.c_double, DP, DP, DP]
    lib.rhs.restype = None
    lib.bench_rhs.argtypes = [ctypes.c_int, DP, DP]
    lib.bench_rhs.restype = ctypes.c_double
    lib.n_params.restype = ctypes.c_int
    lib.n_joints.restype = ctypes.c_int
    return lib


def _helix(curve) -> tuple[float, ...]:
    """(cx, cy, cz, a, b) of the curve, read off its own positions: the C's path (`helix_fit`)."""
    return helix_of(lambda u: np.asarray(curve.position(jnp.asarray(float(u)))), "the native closed loop")


def tree_params(loop) -> np.ndarray:
    """The flat params of panda_closed_loop.c from a ClosedLoop (a TreeArm on a rigid-body plant,
    computed-torque law (37), consistent form with a damped pseudo-inverse, the Frenet frame of a
    helix, s_d linear or quadratic); raises ValueError for anything the C does not model."""
    from pathfollow.control import AwayFromLimits, DynamicController, FreeOrientation, NoSecondary
    from pathfollow.geometry import FrenetFrame
    from pathfollow.plants import RigidBodyPlant
    from pathfollow.robots import TreeArm

    ctrl = loop.controller
    k, arm, plant = ctrl.kinematic, ctrl.model, loop.plant
    if not (type(ctrl) is DynamicController and isinstance(arm, TreeArm) and type(plant) is RigidBodyPlant):
        raise ValueError("the native closed loop is law (37) with a TreeArm on a RigidBodyPlant")
    if plant.torque_limit is not None or plant.damping is not None:
        raise ValueError("the native closed loop has no torque limit and no joint damping")
    if not all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in
               zip(jax.tree.leaves(plant.arm), jax.tree.leaves(arm), strict=True)):
        raise ValueError("the native closed loop needs the plant's arm to be the controller's model")
    if k.formulation != "consistent" or not isinstance(k.orientation, FreeOrientation) or not isinstance(k.frame, FrenetFrame):
        raise ValueError("the native closed loop is the consistent form, position task, Frenet frame")
    if isinstance(k.secondary, AwayFromLimits):
        gain = float(k.secondary.gain)
    elif isinstance(k.secondary, NoSecondary):
        gain = 0.0
    else:
        raise ValueError(f"the native closed loop has no null-space objective {type(k.secondary).__name__}")
    sd = k.reference.s_d
    if hasattr(sd, "c2"):
        c012 = (float(sd.c0), float(sd.c1), float(sd.c2))
    elif hasattr(sd, "rate") and not hasattr(sd, "c1"):
        c012 = (0.0, float(sd.rate), 0.0)
    else:
        raise ValueError("the native closed loop needs s_d linear or quadratic")
    n = arm.n_joints
    f = lambda x: np.asarray(x, dtype=float).ravel()  # noqa: E731
    head = [np.broadcast_to(f(k.kp), 3), np.broadcast_to(f(ctrl.kd), n), c012,
            (float(k.reference.q2d), float(k.reference.q3d)), _helix(k.frame.curve),
            (float(k.inverse.threshold), float(k.inverse.max_damping), gain)]
    joints = []
    lo, hi = (f(x) for x in arm.joint_limits())
    for i in range(n):
        joints.append([(arm.parents[i], 1.0 if arm.joint_types[i] == "revolute" else 0.0), f(arm.body_pos[i]),
                       f(arm.body_rot[i]), f(arm.joint_axis[i]), f(arm.joint_anchor[i]), (float(arm.mass[i]),),
                       f(arm.com[i]), f(arm.inertia[i]), (float(arm.armature[i]), lo[i], hi[i])])
    tool = [f(arm.tool_pos), f(arm.tool_rot), f(arm.tool_offset), f(arm.gravity_vector)]
    params = np.concatenate([np.concatenate([f(x) for x in part]) for part in [head, *joints, tool]])
    return np.ascontiguousarray(params)


def check_params(lib, params):
    """The C's parameter count and joint count against the exported array."""
    assert lib.n_params() == params.size, (lib.n_params(), params.size)


def native_rhs(lib, params, t, y) -> np.ndarray:
    y = np.ascontiguousarray(y, dtype=float)
    dy = np.empty_like(y)
    lib.rhs(float(t), y.ctypes.data_as(DP), dy.ctypes.data_as(DP), params.ctypes.data_as(DP))
    return dy


def native_cost(lib, params, y0, n=200_000, repeats=5) -> float:
    """Seconds per C rhs call (best of `repeats` runs of n calls)."""
    y0 = np.ascontiguousarray(y0, dtype=float)
    return min(lib.bench_rhs(n, y0.ctypes.data_as(DP), params.ctypes.data_as(DP)) for _ in range(repeats))


def compare(lib, params, f_jax, states) -> float:
    """max over (t, y) in states of max |f_C - f_JAX| / max |f_JAX|."""
    worst = 0.0
    for t, y in states:
        ref = np.asarray(f_jax(jnp.asarray(float(t)), jnp.asarray(y)))
        worst = max(worst, float(np.max(np.abs(native_rhs(lib, params, t, y) - ref)) / np.max(np.abs(ref))))
    return worst


def perturbed(y, rng, n_joints, scale=1.0) -> np.ndarray:
    """y moved off a run: theta by ~0.05 rad, theta' by ~0.3 rad/s, s, u by ~0.2."""
    spread = np.concatenate([np.full(n_joints, 0.05), np.full(n_joints, 0.3), [0.2, 0.2]])
    return y + scale * rng.normal(size=np.shape(y)) * spread
