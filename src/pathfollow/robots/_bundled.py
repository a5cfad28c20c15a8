"""Three well-known arms as `TreeArm`s, from the URDFs of the example-robot-data package."""

from __future__ import annotations

import importlib.metadata
import math
from pathlib import Path

from ._load import INSTALL_HINT, from_urdf
from ._tree import TreeArm

ROBOTS = "share/example-robot-data/robots"


def example_robot_data_file(relative: str) -> Path:
    """The path of a file of the example-robot-data package (`relative` under its robots/ folder,
    e.g. "panda_description/urdf/panda.urdf"), found through the installed distribution's file
    list (it lives under cmeel.prefix/share/example-robot-data/robots/)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise ImportError(f"the bundled arms need the example-robot-data package: {INSTALL_HINT}") from None
    suffix = f"{ROBOTS}/{relative}"
    for f in dist.files or ():
        if str(f).replace("\\", "/").endswith(suffix):
            return Path(dist.locate_file(f))
    raise FileNotFoundError(f"example-robot-data {dist.version} has no {suffix}; reinstall it ({INSTALL_HINT})")


#: the file of each bundled arm, under example-robot-data's robots/ folder
BUNDLED_FILES = {
    "panda": "panda_description/urdf/panda.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "xarm7": "xarm_description/urdf/xarm7.urdf",
}


def bundled_file(name: str) -> Path:
    """The URDF that the bundled arm `name` ("panda", "ur5", "xarm7") is read from."""
    return example_robot_data_file(BUNDLED_FILES[name])


PANDA_HOME = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)
UR5_HOME = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)
XARM7_HOME = (0.0, -0.4, 0.0, 1.0, 0.0, 1.4, 0.0)


def panda() -> TreeArm:
    """Franka Emika Panda, 7 revolute joints (panda_joint1..7). Tool point: the centre between
    the fingertips, 0.1034 m along panda_hand's z (end_effector "panda_hand", tool_offset
    (0, 0, 0.1034); the URDF's panda_hand_tcp frame). The two finger joints (one a mimic joint)
    are locked closed (0 m), the fingers' and hand's inertia carried by link 7. Home: the SRDF's
    "default" state, (0, -pi/4, 0, -3 pi/4, 0, pi/2, pi/4)."""
    path = bundled_file("panda")
    return from_urdf(path, "panda_hand", tool_offset=(0.0, 0.0, 0.1034), home=PANDA_HOME)


def ur5() -> TreeArm:
    """Universal Robots UR5, 6 revolute joints (shoulder_pan ... wrist_3). Tool point: the flange,
    the URDF's tool0 frame (0.0823 m beyond wrist_3_link, z out of the flange). Home (the SRDF
    has none): (0, -pi/2, pi/2, -pi/2, -pi/2, 0) - upper arm vertical, forearm horizontal, the
    tool pointing down, clear of the shoulder, elbow and wrist singularities and of the limits."""
    path = bundled_file("ur5")
    return from_urdf(path, "tool0", home=UR5_HOME)


def xarm7() -> TreeArm:
    """UFACTORY xArm7, 7 revolute joints (joint1..7). Tool point: the flange, the URDF's last
    link link_eef (link7's frame). Home: (0, -0.4, 0, 1.0, 0, 1.4, 0) rad - the SRDF's "home"
    state (all zeros) is the arm stretched straight up, a singular posture; this one bends the
    shoulder, elbow and wrist away from it and from the limits."""
    path = bundled_file("xarm7")
    return from_urdf(path, "link_eef", home=XARM7_HOME)
