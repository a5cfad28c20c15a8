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
    "tiago": "tiago_description/robots/tiago.urdf",
}


def bundled_file(name: str) -> Path:
    """The URDF that the bundled arm `name` ("panda", "ur5", "xarm7", "tiago") is read from (TIAGo:
    example-robot-data's file; the arm is read from `tiago_file`, a corrected copy)."""
    return example_robot_data_file(BUNDLED_FILES[name])


def tiago_file() -> Path:
    """example-robot-data's tiago.urdf with the two antenna links' inertias (1e-6 kg bodies whose
    printed inertia is not positive definite, which MuJoCo refuses) replaced by 1e-9 kg m^2 on the
    diagonal; written once into pathfollow's cache folder (PATHFOLLOW_CACHE_DIR's parent or the
    user cache), atomically. Its meshes stay in example-robot-data (a view of the copy lacks them)."""
    import os
    import re

    import platformdirs

    source = example_robot_data_file(BUNDLED_FILES["tiago"])
    text = source.read_text(encoding="utf-8")
    fixed = re.sub(r'<link name="base_antenna_(left|right)_link">.*?</link>',
                   lambda m: re.sub(r"<inertia [^>]*/>", '<inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/>',
                                    m.group(0)), text, flags=re.S)
    env = os.environ.get("PATHFOLLOW_CACHE_DIR")
    folder = (Path(env).parent if env else Path(platformdirs.user_cache_dir("pathfollow"))) / "robots"
    target = folder / f"tiago-{importlib.metadata.version('example-robot-data')}.urdf"
    if not (target.is_file() and target.read_text(encoding="utf-8") == fixed):
        folder.mkdir(parents=True, exist_ok=True)
        part = target.with_suffix(f".{os.getpid()}.part")
        part.write_text(fixed, encoding="utf-8")
        os.replace(part, target)
    return target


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


#: TIAGo's torso in the middle of its 0.35 m, the tool 0.58 m ahead of the axle at table height, clear of the limits
TIAGO_HOME = (0.175, 1.0, -0.5, -1.5, 1.8, 0.0, 0.0, 0.0)


def tiago() -> TreeArm:
    """PAL Robotics' TIAGo: the prismatic torso (torso_lift_joint) and the 7-joint arm
    (arm_1..7_joint), 8 joints; head, hand and wheels locked at 0 (their links' inertia kept on
    the torso, the arm's last link, the fixed base). Tool point: arm_tool_link. The base frame is
    base_footprint, on the floor under the wheels' axle: put it on its wheels with `[robot] base =
    "differential-drive"` (wheel radius, track and the base's inertia then read from the URDF,
    `robots.platform_from_urdf`). Home: `TIAGO_HOME`."""
    import warnings

    from ._load import MissingMeshWarning

    with warnings.catch_warnings():  # the copy's package:// meshes: not needed for the dynamics
        warnings.simplefilter("ignore", MissingMeshWarning)
        return from_urdf(tiago_file(), "arm_tool_link", home=TIAGO_HOME)


def xarm7() -> TreeArm:
    """UFACTORY xArm7, 7 revolute joints (joint1..7). Tool point: the flange, the URDF's last
    link link_eef (link7's frame). Home: (0, -0.4, 0, 1.0, 0, 1.4, 0) rad - the SRDF's "home"
    state (all zeros) is the arm stretched straight up, a singular posture; this one bends the
    shoulder, elbow and wrist away from it and from the limits."""
    path = bundled_file("xarm7")
    return from_urdf(path, "link_eef", home=XARM7_HOME)
