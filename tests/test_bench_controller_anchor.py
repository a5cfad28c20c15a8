"""The Pinocchio anchors of bench/controller_step.py (issue 26): the controller's step written by
hand with Pinocchio from Python gives our step's torque, sample by sample along a closed-loop run,
for the Panda (joint-limit null space, fingers locked, tool point between them) and the UR5 (tool0,
posture null space) - the bench refuses to time an anchor that does not compute the same law."""

import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench"
sys.path.insert(0, str(BENCH))

import controller_step  # noqa: E402


@pytest.mark.parametrize("name", sorted(controller_step.ANCHORS))
def test_anchor_gives_the_steps_torque(name):
    lat, (alat, delta), ctrl = controller_step.drive(name, 40, anchor=name)
    assert len(alat) == 40
    assert delta <= controller_step.AGREE, f"{name}: the anchor's torque is {delta:.1e} N m off ours"


def test_anchor_refuses_another_law():
    with pytest.raises(ValueError, match="posture"):
        controller_step.ANCHORS["ur5-circle"] = "panda"  # the Panda's anchor writes the joint-limit null space
        try:
            controller_step.anchor_loop("ur5-circle")
        finally:
            controller_step.ANCHORS["ur5-circle"] = "ur5"
