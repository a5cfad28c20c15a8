"""An independent physics engine as oracle: MuJoCo's rigid-body dynamics of the RTR (two thin
homogeneous rods) against the closed form of section 5 - and against the printed (41), which
must disagree (the erratum in (41), docs/erratum-41.md)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import pathfollow  # noqa: F401  (turns on 64-bit floats)
from pathfollow.robots import RTR

RNG = np.random.default_rng(3)

# MuJoCo rejects a zero principal inertia ("must be larger than mjMINVAL" = 1e-15); a rod's
# inertia about its own axis is then set to this, and it enters M and the bias by at most
# 2 * AXIAL * (1 + |theta'|^2), far below the tolerances used here.
AXIAL = 1e-12
TOL = 1e-8


def rtr_mjcf(l2=0.9, l3=1.0, m2=20.0, m3=20.0, g=9.81, axial=AXIAL) -> str:
    """MJCF of the RTR: body "link2" on a hinge about z (theta1) and a slide along z (theta2),
    a rod from the axis to radius l2; body "link3" at (l2, 0, 0) on a hinge about (0, -1, 0)
    (theta3 > 0 raises the end-effector), a rod of length l3; the end-effector site at its tip.
    Explicit inertials, no geoms, no contacts, no damping or armature."""
    i2, i3 = m2 * l2**2 / 12, m3 * l3**2 / 12
    return f"""
<mujoco model="rtr">
  <option gravity="0 0 {-g!r}" timestep="0.001">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="link2" pos="0 0 0">
      <joint name="theta1" type="hinge" axis="0 0 1" pos="0 0 0" damping="0" armature="0"/>
      <joint name="theta2" type="slide" axis="0 0 1" pos="0 0 0" damping="0" armature="0"/>
      <inertial pos="{l2 / 2!r} 0 0" mass="{m2!r}" diaginertia="{axial!r} {i2!r} {i2!r}"/>
      <body name="link3" pos="{l2!r} 0 0">
        <joint name="theta3" type="hinge" axis="0 -1 0" pos="0 0 0" damping="0" armature="0"/>
        <inertial pos="{l3 / 2!r} 0 0" mass="{m3!r}" diaginertia="{axial!r} {i3!r} {i3!r}"/>
        <site name="ee" pos="{l3!r} 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def mujoco_dynamics(model, data, theta, dtheta):
    """(M, C theta' + D, end-effector position) from MuJoCo at (theta, theta')."""
    data.qpos[:] = theta
    data.qvel[:] = dtheta
    data.qacc[:] = 0.0
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    if hasattr(data, "qM"):  # MuJoCo 3: mj_fullM(m, dst, qM)
        mujoco.mj_fullM(model, M, data.qM)
    else:  # MuJoCo 4: mj_fullM(m, d, dst)
        mujoco.mj_fullM(model, data, M)
    return M, data.qfrc_bias.copy(), data.site("ee").xpos.copy()


@eqx.filter_jit
def ours(arm, theta, dtheta):
    return arm.mass_matrix(theta), arm.bias(theta, dtheta), arm.fk(theta)


PARAMS = [
    dict(l2=0.9, l3=1.0, m2=20.0, m3=20.0, g=9.81),  # the paper's
    dict(l2=1.4, l3=0.6, m2=4.0, m3=9.0, g=9.81),
    dict(l2=0.5, l3=1.2, m2=13.0, m3=2.5, g=3.7),
]


def test_mujoco_rejects_zero_axial_inertia_and_tiny_one_is_negligible():
    with pytest.raises(ValueError, match="mjMINVAL"):
        mujoco.MjModel.from_xml_string(rtr_mjcf(axial=0.0))
    theta, dtheta = np.array([0.3, 0.1, 0.9]), np.array([1.0, -0.5, 2.0])
    out = []
    for axial in (AXIAL, 1e-9):
        model = mujoco.MjModel.from_xml_string(rtr_mjcf(axial=axial))
        out.append(mujoco_dynamics(model, mujoco.MjData(model), theta, dtheta))
    # linear in the axial inertia: 1e-12 moves M by ~1e-12, 1e-9 by ~1e-9
    dM = np.abs(out[1][0] - out[0][0]).max()
    assert 1e-11 < dM < 1e-8
    assert dM * AXIAL / 1e-9 < 1e-3 * TOL


@pytest.mark.parametrize("params", PARAMS)
def test_physical_rtr_matches_mujoco(params):
    model = mujoco.MjModel.from_xml_string(rtr_mjcf(**params))
    data = mujoco.MjData(model)
    assert model.nq == model.nv == 3
    arm = RTR(variant="physical", **params)
    n = 20 if params is PARAMS[0] else 7
    for _ in range(n):
        theta = np.array([RNG.uniform(-np.pi, np.pi), RNG.uniform(-1.0, 1.0), RNG.uniform(-np.pi, np.pi)])
        dtheta = RNG.normal(scale=1.5, size=3)
        M_mj, bias_mj, p_mj = mujoco_dynamics(model, data, theta, dtheta)
        M, bias, p = (np.asarray(a) for a in ours(arm, jnp.asarray(theta), jnp.asarray(dtheta)))
        np.testing.assert_allclose(M, M_mj, rtol=0, atol=TOL)
        np.testing.assert_allclose(bias, bias_mj, rtol=0, atol=TOL)
        np.testing.assert_allclose(p, p_mj, rtol=0, atol=1e-12)


def test_printed_rtr_disagrees_with_mujoco():
    params = PARAMS[0]  # the paper's own values: l2 = 0.9, so the factor l2 matters
    model = mujoco.MjModel.from_xml_string(rtr_mjcf(**params))
    data = mujoco.MjData(model)
    arm = RTR(variant="paper", **params)
    for _ in range(5):
        # |cos theta3| > 0.5: the printed M23 is off by m3 l3 (1 - l2) |cos theta3| / 2 > 0.5
        theta = np.array([RNG.uniform(-np.pi, np.pi), RNG.uniform(-1.0, 1.0), RNG.uniform(-1.0, 1.0)])
        dtheta = RNG.normal(scale=1.5, size=3)
        M_mj, bias_mj, _ = mujoco_dynamics(model, data, theta, dtheta)
        M, bias, _ = (np.asarray(a) for a in ours(arm, jnp.asarray(theta), jnp.asarray(dtheta)))
        assert np.abs(M - M_mj).max() > 0.1
        assert abs(M[1, 2] - M_mj[1, 2]) > 0.1
        # ... and only there: every other entry agrees with the engine
        mask = np.ones((3, 3), bool)
        mask[1, 2] = mask[2, 1] = False
        np.testing.assert_allclose(M[mask], M_mj[mask], rtol=0, atol=TOL)
