"""The welding Panda (issue 9): lines and an arc with blends, a trapezoidal profile and the tool's
orientation held along the path - in a file of its own, so that pytest-xdist can run this 7-joint
compile beside the RTR's path runs (tests/test_paths_closed_loop.py)."""

from __future__ import annotations

import numpy as np
import pytest

from support import run_scenario

pytestmark = [pytest.mark.slow, pytest.mark.long]  # a whole 7-joint closed-loop run: `make test-long`


def test_the_panda_welds_a_seam_holding_the_torch_down():
    """Lines and an arc with blends, a trapezoidal profile and the 6-D task on 7 joints: the run
    arrives (completed before t_end), no joint limit is reached, the start is placed on the torch's
    desired rotation too (6-D inverse kinematics), and after convergence the torch
    (the tool's z axis, from the arm's own forward kinematics) points straight down and its x axis
    along the seam's tangent to 1e-6 rad, with the path errors below 1e-6 m."""
    import jax

    b, r = run_scenario("weld-seam", ["simulation.rtol=1e-8", "simulation.atol=1e-8"])  # ~2x fewer steps than 1e-10
    assert r.status == "done" and r.t_final < b.scenario.simulation.t_end, r.reason
    model = b.loop.controller.model
    theta = np.asarray(r.signals.kinematics.theta)
    lo, hi = (np.asarray(x) for x in model.joint_limits())
    assert np.all(theta > lo + 0.05) and np.all(theta < hi - 0.05)
    R = np.asarray(jax.vmap(lambda th: model.tool_pose(th)[0])(theta))
    foot = np.stack([np.asarray(r.signals.kinematics.point.r)[:, i] for i in range(3)], axis=1)
    # the seam lies in the plane z = 0.25, where the rotation-minimizing N1 stays world z: torch down
    assert np.allclose(foot[:, 2], 0.25, atol=1e-12)
    curve = b.loop.frame.curve  # its geometry is checked against exact lines and circles in test_paths.py
    d1 = np.asarray(jax.vmap(lambda u: jax.jvp(curve.position, (u,), (1.0,))[1])(np.asarray(r.states.u)))
    tangent = d1 / np.linalg.norm(d1, axis=1, keepdims=True)
    late = r.t > 15.0
    down = np.arccos(np.clip(-R[late, :, 2] @ np.array([0.0, 0.0, 1.0]), -1, 1))
    along = np.arccos(np.clip(np.sum(R[late, :, 0] * tangent[late], axis=1), -1, 1))
    assert down.max() < 1e-6 and along.max() < 1e-6
    e_rot = np.asarray(r.signals.e_rot)
    assert e_rot[0] < 1e-9 and e_rot.max() > 1e-6 and e_rot[late].max() < 1e-6  # starts on R_d; the transient moves it
    assert np.max(np.abs(np.asarray(r.signals.e)[late])) < 1e-5 and np.max(np.abs(np.asarray(r.signals.e)[-1])) < 1e-6
