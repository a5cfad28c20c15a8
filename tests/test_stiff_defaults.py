"""Issue 21: K_d against the arm's inertia. An arm from a file with no [controller] kd gets about
10/s times M's diagonal at its home posture (the bundled scenarios' rule), written in the resolved
scenario; a max_steps stop names a stiff K_d, the joint and its inertia, and the K_d to try."""

import tomllib

import numpy as np
import pytest

from pathfollow.control import KD_RATE, STIFF_RATE, damping_gains, stiffness
from pathfollow.robots import RTR, from_dh
from pathfollow.scenario import BUNDLED, build, load_scenario, resolve, to_toml
from pathfollow.simulation import code_of, describe

GENERIC = "the ODE solver took more than max_steps = 100 steps (a discontinuity or stiffness?)"


def _without_kd(tmp_path, name: str):
    text = "\n".join(line for line in (BUNDLED / f"{name}.toml").read_text().splitlines()
                     if not line.startswith("kd ="))
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return load_scenario(str(path))


def test_a_file_arm_without_kd_gets_10_per_second_times_m_at_home(tmp_path):
    scenario, label = _without_kd(tmp_path, "ur5-circle")
    assert scenario.controller.kd is None
    built = build(scenario, label)
    arm = built.loop.controller.model
    diagonal = np.diag(np.asarray(arm.mass_matrix(arm.home)))  # the arm's own M, at its home posture
    kd = built.scenario.controller.kd
    assert len(kd) == arm.n_joints == 6
    np.testing.assert_allclose(kd, KD_RATE * diagonal, rtol=0.05)  # two significant digits
    assert kd == [float(f"{KD_RATE * m:.2g}") for m in diagonal] == damping_gains(arm)
    np.testing.assert_allclose(np.asarray(built.loop.controller.kd), kd)
    # the bundled scenario's own K_d is the same rule, rounded by hand
    bundled, _ = load_scenario("ur5-circle")
    np.testing.assert_allclose(bundled.controller.kd, kd, rtol=0.2)
    # written in the resolved scenario.toml, which gives the same run again
    assert tomllib.loads(to_toml(built.scenario))["controller"]["kd"] == kd
    # and resolve alone (a sweep's report) derives the same numbers from [robot]
    assert resolve(scenario, 6, label).controller.kd == kd
    assert stiffness(arm, kd).rate < 2 * KD_RATE * arm.n_joints and not stiffness(arm, kd).stiff


def test_the_rtr_keeps_the_papers_kd():
    scenario, label = load_scenario("paper-linear", ["controller.kd=[50.0]"])
    default = scenario.model_copy(update={"controller": scenario.controller.model_copy(update={"kd": None})})
    assert resolve(default, 3, label).controller.kd == [50.0] * 3 == resolve(scenario, 3, label).controller.kd


def test_max_steps_names_a_stiff_kd_and_the_value_to_try():
    """The paper's K_d = 50 on a 3-joint arm with a light last link (M_33 about 1e-3): the message
    names K_d, the joint, its inertia and the K_d to try; a K_d that is not stiff keeps the old words."""
    link = {"type": "revolute", "inertia": [1e-4, 1e-4, 1e-4], "theta": 0.0}
    rows = [{**link, "a": 0.0, "alpha": np.pi / 2, "d": 0.3, "mass": 5.0, "com": [0, 0, 0]},
            {**link, "a": 0.4, "alpha": 0.0, "d": 0.0, "mass": 3.0, "com": [-0.2, 0, 0]},
            {**link, "a": 0.05, "alpha": 0.0, "d": 0.0, "mass": 0.2, "com": [-0.025, 0, 0]}]
    arm = from_dh(rows)
    m = np.asarray(arm.mass_matrix(arm.home))
    found = stiffness(arm, [50.0])
    assert found.joint == 3 and found.kd == 50.0 and found.inertia == pytest.approx(m[2, 2])
    assert found.smallest == pytest.approx(np.min(np.diag(m))) and found.rate > STIFF_RATE
    assert found.rate == pytest.approx(np.max(np.real(np.linalg.eigvals(np.linalg.solve(m, 50.0 * np.eye(3))))))
    assert found.suggested == damping_gains(arm)
    code = code_of("max_steps")
    message = describe(code, {"max_steps": 100, "stiffness": lambda: found})
    assert message.startswith("the ODE solver took more than max_steps = 100 steps; the likely cause: K_d = 50 on joint 3")
    assert f"M_33 = {m[2, 2]:.2g}" in message and f"try controller.kd = {damping_gains(arm)}" in message
    # not stiff (the default K_d, the RTR's 50), no stiffness given (a sweep's rows), or a failing one
    assert describe(code, {"max_steps": 100, "stiffness": stiffness(arm, damping_gains(arm))}) == GENERIC
    assert describe(code, {"max_steps": 100, "stiffness": stiffness(RTR(), [50.0] * 3)}) == GENERIC
    assert describe(code, {"max_steps": 100}) == GENERIC
    assert describe(code, {"max_steps": 100, "stiffness": lambda: 1 / 0}) == GENERIC


def test_a_loop_gives_its_stiffness_to_the_message():
    built = build(*load_scenario("paper-linear", ["controller.kd=[50, 50, 1e6]"]))
    values = built.loop.limit_values()
    assert values["stiffness"]().joint == 3 and values["stiffness"]().stiff
    assert "controller.kd" in describe(code_of("max_steps"), {**values, "max_steps": 10})
