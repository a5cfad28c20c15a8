"""A `TreeArm` from a URDF or MJCF file, read by MuJoCo's own parser and compiler.

How a file is read (`mujoco_model`): MuJoCo parses it into an `mujoco.MjSpec`; before compiling,
every geom is deleted that the dynamics do not need (URDF: all of them, since URDF inertia is the
`<inertial>` element only; MJCF: those of bodies whose inertia is explicit, unless the compiler
computes inertia from geoms), and with them every mesh, texture, material, skin and height field
asset, so a missing mesh file is no error for the dynamics; fixed joints are kept as bodies
(`fusestatic` off: a URDF's tool links such as tool0 stay). A mesh that the inertia is computed
from (MJCF without an `<inertial>`) stays, and must load. Meshes are read only from the arm
file's folder or its ROS package's (`mesh_root`), a `package://` URI from its package's folder
(`resolve_mesh`): one outside is an `ArmFileError`, needed or not, so that no page made from the
arm (view.html) embeds a file from elsewhere. Before MuJoCo reads a file, it must be one MuJoCo
decodes (*.urdf, *.xml; a xacro file must be expanded first); MuJoCo's compile errors that a file
can cause (links without mass, inertias against the triangle inequality: `balance_inertia`) are
said in the file's terms. `TreeArm` is then built from the
compiled model's arrays (`from_mjmodel`): the joints on the chain from the base to the end
effector, in the file's order, are the arm's; every other joint is locked (`locked`, default 0)
and its bodies' inertia added to the moving body they hang from; bodies fixed to the base, or to
no part of the arm (a free object), do not enter.

Velocity limits come from a URDF's `<limit velocity>` (MuJoCo keeps none; inf for MJCF); effort
limits from MuJoCo's `actuatorfrcrange` (a URDF's `<limit effort>`; effort="0": none, inf) and from force-limited joint
actuators; damping, friction loss and gravity compensation are not part of M, C, D and are
left out."""

from __future__ import annotations

import dataclasses
import math
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

import defusedxml
import defusedxml.ElementTree as SafeET
import numpy as np

from .._errors import PathfollowError
from .._jax import device_array
from .._limits import MAX_JOINTS, MAX_LOCKED, regular_file
from ._arm import ArmSource
from ._tree import TreeArm

INSTALL_HINT = "pip install pathfollow[robots]"


class MissingMeshWarning(UserWarning):
    """A mesh that an arm file names and that cannot be found: the dynamics do not need it (URDF
    inertia is explicit), a 3-D view cannot show it. One line naming the file, the mesh and where
    it was looked for."""


class ArmFileError(PathfollowError, ValueError):
    """An arm file (or DH table) that cannot be read as a fixed-base arm: one line naming the
    file, the element and what is wrong (with the valid names where there are any)."""

    def __init__(self, file, element: str, message: str):
        self.file, self.element = str(file), str(element)
        self.key = self.element
        self.message = " ".join(str(message).split())
        super().__init__(f"{self.file}: {self.element}: {self.message}")


def _mujoco():
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(f"reading URDF or MJCF arms needs MuJoCo: {INSTALL_HINT}") from exc
    return mujoco


_ELEMENT_PATTERNS = (
    re.compile(r"Element name '([^']*)'(?:, id \d+)?(?:, line (\d+))?"),
    re.compile(r"Element '([^']*)'(?:, line (\d+))?"),
    re.compile(r"Line number=(\d+): XMLElement name=(\S+)"),
    re.compile(r"Error opening file '([^']*)'()"),
)


def _mujoco_error(file, exc: Exception) -> ArmFileError:
    """MuJoCo's message as one line, the element it names taken out of it."""
    text = str(exc).strip()
    element = "model"
    for k, pattern in enumerate(_ELEMENT_PATTERNS):
        m = pattern.search(text)
        if m:
            if k == 2:
                element = f"<{m.group(2)}> at line {m.group(1)}"
            elif k == 3:
                element = f"asset file '{m.group(1)}'"
            else:
                element = m.group(1) or "element"
                if m.group(2):
                    element += f" (line {m.group(2)})"
            if k < 2:
                text = text[: m.start()] + text[m.end():]
            break
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    message = "; ".join(lines).replace(":; ", ": ") or "MuJoCo could not read it"
    message = re.sub(r"^(Error: |XML Error: |ParseXML: )", "", message)
    return ArmFileError(file, element, message)


def _file_kind(path: Path, kind: str | None) -> str:
    if kind is not None:
        if kind not in ("urdf", "mjcf"):
            raise ValueError(f"kind must be 'urdf' or 'mjcf', got {kind!r}")
        return kind
    return "urdf" if path.suffix.lower() == ".urdf" else "mjcf"


def _inertia_from_geoms(spec, body, urdf: bool) -> bool:
    """Whether MuJoCo's compiler computes `body`'s inertia from its geoms (never for a URDF)."""
    mujoco = _mujoco()
    from_geoms = spec.compiler.inertiafromgeom
    return not urdf and body.name != "world" and (
        from_geoms == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE
        or (from_geoms == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_AUTO and not body.explicitinertial)
    )


def _needed_meshes(spec, urdf: bool) -> dict[str, str]:
    """{mesh name: body name} of the meshes the dynamics need: those of the geoms of bodies whose
    inertia the compiler computes from their geoms (MJCF only: a URDF's inertia is explicit)."""
    mujoco = _mujoco()
    out: dict[str, str] = {}
    for body in spec.bodies:
        if _inertia_from_geoms(spec, body, urdf):
            for geom in body.geoms:
                if geom.type in (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_SDF) and geom.meshname:
                    out.setdefault(geom.meshname, body.name)
    return out


def _strip_for_dynamics(spec, urdf: bool) -> None:
    """Delete the geometry that M, C, D do not depend on, and every asset that reads a file."""
    mujoco = _mujoco()
    for body in spec.bodies:
        needs = _inertia_from_geoms(spec, body, urdf)
        for geom in list(body.geoms):
            if needs and geom.type != mujoco.mjtGeom.mjGEOM_HFIELD:
                geom.material = ""
            else:
                spec.delete(geom)
    used_meshes = {g.meshname for g in spec.geoms if g.type in (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_SDF)}
    for item in list(spec.sites) + list(spec.tendons):
        item.material = ""
    for mesh in list(spec.meshes):
        if mesh.name not in used_meshes:
            spec.delete(mesh)
    for group in (spec.skins, spec.hfields, spec.materials, spec.textures):
        for item in list(group):
            spec.delete(item)


#: the file that makes a folder a ROS package (its meshes' root; example-robot-data's share folder has one)
PACKAGE_FILE = "package.xml"


def mesh_root(model_file) -> Path:
    """The folder an arm file's meshes must lie in (relative, absolute and file:// paths alike):
    the nearest folder holding the file that is a ROS package (a `package.xml` in it: a URDF in
    <package>/urdf/ may name ../meshes/), else the file's own folder."""
    folder = Path(model_file).resolve().parent
    for candidate in (folder, *folder.parents):
        if (candidate / PACKAGE_FILE).is_file():
            return candidate
    return folder


def _inside(path: Path, root: Path) -> bool:
    return path.resolve().is_relative_to(root.resolve())  # links followed: one out of the folder is outside


def _locate_mesh(model_file, filename: str, meshdir: str = "") -> tuple[Path | None, Path | None]:
    """(the mesh file, or None where it does not exist; the folder it must lie in where it lies
    outside it, else None). See `resolve_mesh`."""
    model_file = Path(model_file).resolve()
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://"):].partition("/")
        for folder in model_file.parents:
            if folder.name == package:
                root = folder  # a package that holds the file
            elif (folder / package / PACKAGE_FILE).is_file():
                root = folder / package  # a ROS package beside one that holds it
            else:
                continue
            candidate = root / rest
            if candidate.is_file():
                return (candidate, None) if _inside(candidate, root) else (None, root)
        return None, None
    if filename.startswith("file://"):
        candidate = Path(filename[len("file://"):])
    else:
        candidate = model_file.parent / meshdir / filename  # an absolute meshdir or filename replaces the rest
    root = mesh_root(model_file)
    if not _inside(candidate, root):
        return None, root
    return (candidate, None) if candidate.is_file() else (None, None)


def resolve_mesh(model_file, filename: str, meshdir: str = "") -> Path | None:
    """The file a mesh reference of `model_file` names, or None where it does not exist or lies
    outside the folders an arm file may read meshes from. `package://<package>/<rest>` is looked
    up in a package folder: an ancestor of the model file named <package> (example-robot-data's
    share/<package>), or a ROS package <package> (a folder with a package.xml) beside one of its
    ancestors; `file://` paths are absolute; other paths are relative to the model file's folder
    and the compiler's `meshdir`. Every mesh must lie in its package folder (package://) or under
    `mesh_root(model_file)` (the others), links followed: an arm file cannot make a 3-D view, a
    page sent to others, embed a file from elsewhere."""
    return _locate_mesh(model_file, filename, meshdir)[0]


def _check_includes(path: Path, root) -> None:
    """An MJCF's `<include file=...>` reads another file into it: only one under the arm file's
    folder (`mesh_root`, as for meshes), or it is an `ArmFileError` naming it."""
    allowed = mesh_root(path)
    for element in root.iter("include"):
        name = element.get("file") or ""
        target = Path(name[len("file://"):] if name.startswith("file://") else name)
        target = target if target.is_absolute() else path.resolve().parent / target
        if not _inside(target, allowed):
            raise ArmFileError(path, "include", f"{name} lies outside {allowed}: an arm file reads included files only "
                               "under its own folder (or its ROS package's); copy the file there")


def _check_meshes(path: Path, spec, urdf: bool) -> None:
    """Every mesh the file names: one outside its folder (`resolve_mesh`) is an `ArmFileError`; a
    missing one that the inertia is computed from too; another missing one is one
    `MissingMeshWarning`. The meshes the dynamics need are then read from the paths checked here."""
    needed = _needed_meshes(spec, urdf)
    for mesh in spec.meshes:
        if not mesh.file:
            continue
        found, outside = _locate_mesh(path, mesh.file, spec.meshdir)
        if outside is not None:
            raise ArmFileError(path, f"mesh '{mesh.name}'", f"{mesh.file} lies outside {outside}: an arm file reads "
                               "meshes only under its own folder (or its ROS package's, the folder with package.xml; "
                               "package:// from the package's folder); copy the mesh there")
        if found is None and mesh.name in needed:
            raise ArmFileError(path, f"mesh '{mesh.name}'", f"{mesh.file} not found, and the inertia of body "
                               f"'{needed[mesh.name]}' is computed from it (the body has no <inertial>): add the "
                               "mesh, or give the body an <inertial>")
        if found is None:
            warnings.warn(MissingMeshWarning(f"{path}: mesh {mesh.name!r}: {mesh.file} not found; the dynamics do not "
                                             "need it, a 3-D view will not show it"), stacklevel=3)
        elif mesh.name in needed:
            mesh.file = str(found)


#: the suffixes MuJoCo's parser decodes (it refuses any other: "could not find decoder")
MUJOCO_SUFFIXES = (".urdf", ".xml")
#: how much of an arm file is looked at for what it is (XML at all, unexpanded xacro)
_SNIFF = 1 << 16


def _check_readable(path: Path, urdf: bool) -> None:
    """An arm file MuJoCo can decode, or an `ArmFileError` saying what to do: a xacro file
    (its suffix, or xacro elements in it) must be expanded into a URDF first; a file that is no
    XML is named as such (its text is never quoted); another suffix than .urdf or .xml renamed."""
    with open(path, "rb") as f:
        head = f.read(_SNIFF)
    text = head.decode("utf-8", errors="replace").lstrip("\ufeff \t\r\n")
    name = path.name
    stem = name[: -len(".xacro")] if name.lower().endswith(".xacro") else path.stem
    if name.lower().endswith(".xacro") or "<xacro:" in text:  # an expanded file may keep xmlns:xacro
        urdf_name = stem if stem.lower().endswith(".urdf") else f"{Path(stem).stem}.urdf"
        raise ArmFileError(path, "file", f"a xacro file must be expanded into a URDF first: xacro {name} > {urdf_name} "
                           "(ROS's xacro, or `pip install xacro`), then name the .urdf")
    if not text.startswith("<"):
        raise ArmFileError(path, "file", "is not an XML file (a URDF or an MJCF)")
    if path.suffix not in MUJOCO_SUFFIXES:
        wanted = f"{path.stem}{'.urdf' if urdf else '.xml'}"
        raise ArmFileError(path, "file", f"MuJoCo reads arm files named *.urdf (URDF) or *.xml (MJCF), this one is "
                           f"{path.suffix or 'without a suffix'}: rename it, e.g. to {wanted}")


def mujoco_spec(source, kind: str | None = None, *, balance_inertia: bool = False):
    """The `mujoco.MjSpec` of an arm file, or of its XML text (a string starting with "<"),
    parsed by MuJoCo with the geometry the dynamics do not need deleted (see the module's
    docstring) and static bodies kept; `mujoco_model` compiles it, `plants.MuJoCoPlant` edits it
    first. kind: "urdf" or "mjcf"; by default from the suffix (.urdf, else MJCF), for text from
    its root element (<robot>: URDF). balance_inertia: MuJoCo's compiler option balanceinertia,
    for files whose inertias violate the triangle inequality (A + B >= C of the principal
    moments): the moments are made to satisfy it."""
    mujoco = _mujoco()
    text = isinstance(source, str) and source.lstrip().startswith("<")
    label = "<XML text>" if text else Path(source)
    if text:
        urdf = (kind or ("urdf" if source.lstrip().split(None, 1)[0].startswith("<robot") else "mjcf")) == "urdf"
    else:
        path = Path(source)
        problem = regular_file(path)
        if problem is not None:
            raise ArmFileError(path, "file", problem)
        urdf = _file_kind(path, kind) == "urdf"
        _check_readable(path, urdf)
    root = parse_xml(source if text else path, label)  # no DTD, no entity: refused before MuJoCo reads it
    if not text and root is not None:
        _check_includes(path, root)
    try:
        spec = mujoco.MjSpec.from_string(source) if text else mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # MuJoCo raises ValueError with its parser's message
        raise _mujoco_error(label, exc) from None
    spec.compiler.fusestatic = False
    spec.compiler.balanceinertia = bool(balance_inertia)
    if not text:
        _check_meshes(path, spec, urdf)
    _strip_for_dynamics(spec, urdf)
    return spec


def _massless_bodies(spec) -> list[str]:
    """The bodies with a joint that, with the bodies fixed to them, have no mass (URDF links
    without <inertial>): what MuJoCo's "larger than mjMINVAL" is about."""
    children: dict[str, list] = {}
    for body in spec.bodies:
        if body.name != "world" and body.parent is not None:
            children.setdefault(body.parent.name, []).append(body)

    def welded_mass(body) -> float:
        fixed = [c for c in children.get(body.name, []) if not c.joints]
        return float(body.mass) + (1.0 if list(body.geoms) else 0.0) + sum(welded_mass(c) for c in fixed)

    return [b.name for b in spec.bodies if b.name != "world" and b.joints and not welded_mass(b) > 0]


def _compile_error(path, kind, urdf: bool, exc: Exception) -> ArmFileError:
    """MuJoCo's compile error, said in the file's terms where it is one of the known ones."""
    err = _mujoco_error(path, exc)
    if "mjMINVAL" in err.message:
        with warnings.catch_warnings():  # a spec whose compile failed keeps failing: read it again
            warnings.simplefilter("ignore", MissingMeshWarning)
            massless = _massless_bodies(mujoco_spec(Path(path), kind))
        if massless:
            what = "links without mass (no <inertial>)" if urdf else "bodies without mass (no <inertial>, no geoms)"
            return ArmFileError(path, f"{'link' if urdf else 'body'} '{massless[0]}'",
                                f"{what}: {', '.join(massless)}; a body a joint moves needs a positive mass and "
                                "inertia: give each an <inertial> (mass, inertia)")
    if "positive eigenvalues" in err.message:  # e.g. TIAGo's antenna links
        return ArmFileError(path, err.element, "its <inertia> is not positive definite (no rigid body's is; its "
                            "eigenvalues must be > 0): correct ixx .. izz in the file")
    if "balanceinertia" in err.message:
        return ArmFileError(path, err.element, "its inertia violates the triangle inequality (A + B >= C of the "
                            "principal moments, as no rigid body can): correct the file, or set balance_inertia = true "
                            "([robot] balance_inertia = true in a scenario: MuJoCo's compiler option balanceinertia "
                            "makes the moments satisfy it)")
    return err


def mujoco_model(path, kind: str | None = None, *, balance_inertia: bool = False):
    """The `mujoco.MjModel` that `from_urdf` / `from_mjcf` read: `mujoco_spec` compiled.
    kind: "urdf" or "mjcf"; by default from the suffix (.urdf, else MJCF). A compile error is an
    `ArmFileError`; links without mass are named, an inertia that violates the triangle
    inequality names `balance_inertia`."""
    spec = mujoco_spec(Path(path), kind, balance_inertia=balance_inertia)
    try:
        return spec.compile()
    except Exception as exc:
        raise _compile_error(path, kind, _file_kind(Path(path), kind) == "urdf", exc) from None


def parse_xml(source, label=None):
    """The XML of an arm file (a path) or text, parsed with DTDs and entities refused (defusedxml:
    an external entity would read another file, an entity expansion grow without bound): an
    ArmFileError naming the file. Malformed XML is left to MuJoCo's message (None returned)."""
    label = source if label is None else label
    try:
        if isinstance(source, str):
            return SafeET.fromstring(source, forbid_dtd=True)
        return SafeET.parse(source, forbid_dtd=True).getroot()
    except defusedxml.DTDForbidden:
        raise ArmFileError(label, "<!DOCTYPE>", "a DTD is not allowed in an arm file (it may declare entities that "
                           "read other files or expand without bound); remove the <!DOCTYPE ...> declaration") from None
    except (defusedxml.EntitiesForbidden, defusedxml.ExternalReferenceForbidden):
        raise ArmFileError(label, "<!ENTITY>", "entities are not allowed in an arm file; remove them") from None
    except (ET.ParseError, OSError):
        return None


# -- from the compiled model -------------------------------------------------------------------


def _quat_to_mat(q) -> np.ndarray:
    mujoco = _mujoco()
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, dtype=float))
    return R.reshape(3, 3)


def _rodrigues(axis, angle) -> np.ndarray:
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _joint_motion(revolute: bool, axis, anchor, q) -> tuple[np.ndarray, np.ndarray]:
    """(R, p) of a joint displaced by q: a rotation about axis through anchor, or a slide."""
    if revolute:
        R = _rodrigues(axis, q)
        return R, anchor - R @ anchor
    return np.eye(3), axis * q


def _compose(a, b):
    return a[0] @ b[0], a[1] + a[0] @ b[1]


def _names(model, obj, count) -> list[str]:
    mujoco = _mujoco()
    return [mujoco.mj_id2name(model, obj, i) or "" for i in range(count)]


def from_mjmodel(
    model,
    end_effector: str,
    tool_offset: Sequence[float] = (0.0, 0.0, 0.0),
    locked: Mapping[str, float] | None = None,
    *,
    file: str = "<MjModel>",
    velocity_limits: Mapping[str, float] | None = None,
    home: Sequence[float] | None = None,
) -> TreeArm:
    """A `TreeArm` from a compiled `mujoco.MjModel` (`from_urdf` / `from_mjcf` call this).

    end_effector: a body name, or a site name (a body wins a tie); the tool frame is that body's
    or site's frame with `tool_offset` (m, along its axes) added. The arm's joints are the hinge
    and slide joints on the chain from the world to that body, in the model's order (Pinocchio's
    and MuJoCo's), less those named in `locked`; every other joint is locked at
    `locked.get(name, 0.0)` (a joint position as in the file: MuJoCo's qpos). A free or ball
    joint on the chain, a chain joint in an active equality constraint (a URDF mimic joint), or a
    moving body of non-positive mass or inertia is an `ArmFileError` naming it. The home posture
    is `home`, else the keyframe named "home", else each joint's reference position (qpos0)
    moved into its limits. Gravity is `opt.gravity` (zero when the gravity flag is disabled)."""
    mujoco = _mujoco()
    locked = dict(locked or {})
    velocity_limits = dict(velocity_limits or {})
    bodies = _names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody)
    joints = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    sites = _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite)
    unknown = sorted(set(locked) - set(joints))
    if unknown:
        raise ArmFileError(file, f"locked joint '{unknown[0]}'", f"no such joint; valid: {', '.join(j for j in joints if j)}")

    if end_effector not in bodies[1:] and end_effector not in sites and end_effector in joints:
        end_effector = bodies[int(model.jnt_bodyid[joints.index(end_effector)])]  # a joint: the body it moves
    if end_effector in bodies[1:]:
        ee_body = bodies.index(end_effector, 1)
        ee_frame = (np.eye(3), np.zeros(3))
    elif end_effector in sites:
        s = sites.index(end_effector)
        ee_body = int(model.site_bodyid[s])
        ee_frame = (_quat_to_mat(model.site_quat[s]), np.array(model.site_pos[s], dtype=float))
    else:
        valid = [b for b in bodies[1:] if b] + [s for s in sites if s]
        names = f"valid: {', '.join(valid)} (or a joint: its child)" if valid else "the file has no bodies or sites"
        raise ArmFileError(file, f"end_effector '{end_effector}'", f"no such body, site or joint; {names}")
    chain = set()
    b = ee_body
    while b != 0:
        chain.add(b)
        b = int(model.body_parentid[b])

    HINGE, SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
    FREE, BALL = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)
    constrained = _constrained_joints(model)

    seg_of, pose_of, detached = {0: -1}, {0: (np.eye(3), np.zeros(3))}, set()
    segs: list[dict] = []  # one per arm joint
    last_seg_of_body: dict[int, int] = {}
    for b in range(1, model.nbody):
        parent = int(model.body_parentid[b])
        if parent in detached:
            detached.add(b)
            continue
        seg = seg_of[parent]
        pose = _compose(pose_of[parent], (_quat_to_mat(model.body_quat[b]), np.array(model.body_pos[b], dtype=float)))
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            jt, name = int(model.jnt_type[j]), joints[j]
            if jt in (FREE, BALL):
                if seg == -1 and b not in chain:  # an object of its own, not part of the arm
                    detached.add(b)
                    break
                what = "a floating base (free joint)" if jt == FREE else "a ball joint"
                message = f"{what} is not supported: a fixed-base arm has revolute (hinge) and prismatic (slide) joints only"
                raise ArmFileError(file, f"joint '{name}'", message)
            if jt not in (HINGE, SLIDE):  # pragma: no cover - MuJoCo has no other joint type
                raise ArmFileError(file, f"joint '{name}'", f"unsupported joint type {int(jt)}")
            revolute = jt == HINGE
            axis = np.array(model.jnt_axis[j], dtype=float)
            anchor = np.array(model.jnt_pos[j], dtype=float)
            q0 = float(model.qpos0[model.jnt_qposadr[j]])
            lo, hi = (float(x) for x in model.jnt_range[j])
            if not lo <= hi:  # MuJoCo marks such a joint unlimited: an arm without its limits
                raise ArmFileError(file, f"joint '{name}'", f"lower limit {lo!r} is above upper limit {hi!r}")
            if name in locked:
                value = float(locked[name])
                if model.jnt_limited[j] and not lo <= value <= hi:
                    raise ArmFileError(file, f"locked joint '{name}'", f"{value!r} is outside its limits [{lo!r}, {hi!r}]")
                if not abs(value) <= MAX_LOCKED:
                    raise ArmFileError(file, f"locked joint '{name}'", f"|{value!r}| is above the limit of {MAX_LOCKED:g} "
                                       "rad or m (MAX_LOCKED)")
            if b in chain and name not in locked:
                if name in constrained:
                    raise ArmFileError(
                        file, f"joint '{name}'",
                        f"on the chain to '{end_effector}' but coupled by an equality constraint ({constrained[name]}); "
                        f"lock it (locked={{'{name}': value}}) or choose another end effector",
                    )
                placement = _compose(pose, _joint_motion(revolute, axis, anchor, -q0))  # theta = 0 is the placement
                segs.append(dict(joint=j, name=name, body=bodies[b], parent=seg, pose=placement, axis=axis, anchor=anchor,
                                 revolute=revolute, mass=0.0, first=np.zeros(3), second=np.zeros((3, 3))))
                seg, pose = len(segs) - 1, (np.eye(3), np.zeros(3))
                last_seg_of_body[b] = seg
            else:
                pose = _compose(pose, _joint_motion(revolute, axis, anchor, float(locked.get(name, 0.0)) - q0))
        if b in detached:
            continue
        seg_of[b], pose_of[b] = seg, pose
        if seg >= 0:  # the body's inertia, in the moving body's frame, about its origin
            m = float(model.body_mass[b])
            R = pose[0] @ _quat_to_mat(model.body_iquat[b])
            c = pose[1] + pose[0] @ np.array(model.body_ipos[b], dtype=float)
            I = R @ np.diag(model.body_inertia[b]) @ R.T
            s = segs[seg]
            s["mass"] += m
            s["first"] = s["first"] + m * c
            s["second"] = s["second"] + I + m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))

    if not segs:
        raise ArmFileError(file, f"end_effector '{end_effector}'", "no unlocked hinge or slide joint between it and the base")
    if len(segs) > MAX_JOINTS:
        raise ArmFileError(file, f"end_effector '{end_effector}'", f"{len(segs)} joints between it and the base, more "
                           f"than the limit of {MAX_JOINTS} (MAX_JOINTS)")
    tool = _compose(pose_of[ee_body], ee_frame)  # in the last joint's body: the chain's deepest

    mass, com, inertia = [], [], []
    for k, s in enumerate(segs):
        m = s["mass"]
        c = s["first"] / m if m > 0 else np.zeros(3)
        I = s["second"] - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        I = 0.5 * (I + I.T)
        if k in last_seg_of_body.values() and (m <= 0 or np.linalg.eigvalsh(I).min() <= 0):
            message = f"a moving link needs a positive mass and a positive-definite inertia, got mass {m!r}"
            raise ArmFileError(file, f"body '{s['body']}'", message)
        mass.append(m)
        com.append(c)
        inertia.append(I)

    ids = [s["joint"] for s in segs]
    limited = np.array([bool(model.jnt_limited[j]) for j in ids])
    rng = np.array([model.jnt_range[j] for j in ids], dtype=float)
    lower = np.where(limited, rng[:, 0], -np.inf)
    upper = np.where(limited, rng[:, 1], np.inf)
    if home is None:
        key = _names(model, mujoco.mjtObj.mjOBJ_KEY, model.nkey)
        qpos = model.key_qpos[key.index("home")] if "home" in key else model.qpos0
        home = np.clip([qpos[model.jnt_qposadr[j]] for j in ids], lower, upper)
    home = np.asarray(home, dtype=float)
    if home.shape != (len(segs),):
        raise ValueError(f"home needs {len(segs)} joint positions, got shape {home.shape}")
    gravity = np.array(model.opt.gravity, dtype=float)
    if int(model.opt.disableflags) & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY):
        gravity = np.zeros(3)

    f64 = lambda x: device_array(x, float)  # noqa: E731
    return TreeArm(
        joint_names=tuple(s["name"] for s in segs),
        joint_types=tuple("revolute" if s["revolute"] else "prismatic" for s in segs),
        parents=tuple(s["parent"] for s in segs),
        body_names=tuple(s["body"] for s in segs),
        tool_body=end_effector,
        body_pos=f64([s["pose"][1] for s in segs]),
        body_rot=f64([s["pose"][0] for s in segs]),
        joint_axis=f64([s["axis"] for s in segs]),
        joint_anchor=f64([s["anchor"] for s in segs]),
        mass=f64(mass),
        com=f64(com),
        inertia=f64(inertia),
        armature=f64([model.dof_armature[model.jnt_dofadr[j]] for j in ids]),
        tool_pos=f64(tool[1]),
        tool_rot=f64(tool[0]),
        tool_offset=f64(np.broadcast_to(np.asarray(tool_offset, dtype=float), (3,))),
        gravity_vector=f64(gravity),
        lower=f64(lower),
        upper=f64(upper),
        velocity_limits=f64([velocity_limits.get(s["name"], np.inf) for s in segs]),
        effort_limits=f64(_effort_limits(model, ids)),
        home=f64(home),
        damping=f64([model.dof_damping[model.jnt_dofadr[j]] for j in ids]),
    )


def _constrained_joints(model) -> dict[str, str]:
    """Joints in an active joint or tendon equality constraint -> the constraint in words."""
    mujoco = _mujoco()
    joints = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    out: dict[str, str] = {}
    for e in range(model.neq):
        if not model.eq_active0[e]:
            continue
        kind = int(model.eq_type[e])
        if kind == int(mujoco.mjtEq.mjEQ_JOINT):
            a, b = int(model.eq_obj1id[e]), int(model.eq_obj2id[e])
            if a >= 0:
                out[joints[a]] = f"joint '{joints[a]}' follows '{joints[b]}'" if b >= 0 else f"joint '{joints[a]}' held fixed"
            if b >= 0:
                out[joints[b]] = f"joint '{joints[a]}' follows '{joints[b]}'"
        elif kind == int(mujoco.mjtEq.mjEQ_TENDON):
            for t in (int(model.eq_obj1id[e]), int(model.eq_obj2id[e])):
                if t < 0:
                    continue
                for w in range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t]):
                    if int(model.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_JOINT):
                        out[joints[model.wrap_objid[w]]] = "a tendon equality"
    return out


def _effort_limits(model, ids) -> np.ndarray:
    """The largest |force| each joint's actuation may apply: min over its actuatorfrcrange and the
    force ranges (times gear) of force-limited actuators on it; inf where none."""
    mujoco = _mujoco()
    out = []
    for j in ids:
        limit = np.inf
        if model.jnt_actfrclimited[j]:
            limit = float(np.max(np.abs(model.jnt_actfrcrange[j])))
        for a in range(model.nu):
            on_joint = int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT) and model.actuator_trnid[a, 0] == j
            if on_joint and model.actuator_forcelimited[a]:
                limit = min(limit, abs(float(model.actuator_gear[a, 0])) * float(np.max(np.abs(model.actuator_forcerange[a]))))
        out.append(limit)
    return np.array(out)


# -- the files ---------------------------------------------------------------------------------


def from_mjcf(path, end_effector: str, tool_offset=(0.0, 0.0, 0.0), locked=None, *, home=None,
              balance_inertia: bool = False) -> TreeArm:
    """A `TreeArm` from an MJCF (MuJoCo XML) file; see `from_mjmodel` for the arguments and
    `mujoco_model` for how the file is read (`balance_inertia`). No velocity limits (MJCF has
    none: inf)."""
    model = mujoco_model(path, "mjcf", balance_inertia=balance_inertia)
    arm = from_mjmodel(model, end_effector, tool_offset, locked, file=str(path), home=home)
    return dataclasses.replace(arm, source=ArmSource(str(path), "mjcf", tuple(sorted((locked or {}).items())),
                                                     bool(balance_inertia)))


def _urdf_velocity_limits(path: Path) -> dict[str, float]:
    """{joint: <limit velocity>} of the URDF's joints (the one number MuJoCo does not keep)."""
    out = {}
    root = parse_xml(path)
    for joint in [] if root is None else root.findall("joint"):
        limit = joint.find("limit")
        if limit is not None and limit.get("velocity") is not None and joint.get("name"):
            try:
                value = float(limit.get("velocity"))
            except ValueError:
                value = math.nan
            if not value >= 0:  # NaN too
                message = f"velocity limit {limit.get('velocity')!r} must be a number >= 0 (rad/s or m/s)"
                raise ArmFileError(path, f"joint '{joint.get('name')}'", message) from None
            out[joint.get("name")] = value
    return out


def _urdf_joint_child(path: Path, name: str) -> str:
    """The child link of the URDF joint `name` where it is a joint's and no link's name, else `name`."""
    root = ET.parse(path).getroot()
    if any(link.get("name") == name for link in root.findall("link")):
        return name
    for joint in root.findall("joint"):
        child = joint.find("child")
        if joint.get("name") == name and child is not None and child.get("link"):
            return child.get("link")
    return name


def from_urdf(path, end_effector: str, tool_offset=(0.0, 0.0, 0.0), locked=None, *, home=None,
              balance_inertia: bool = False) -> TreeArm:
    """A `TreeArm` from a URDF file; end_effector is a link name, or a joint's (a fixed joint
    such as ee_fixed_joint: its child link). Fixed joints are merged into their parent link
    (their mass and inertia kept, their frames available as end effectors); joints off the chain
    to the end effector (a gripper's fingers, mimic joints among them) are locked at
    `locked.get(name, 0.0)`. See `from_mjmodel`; `mujoco_model` for how it is read (visual and
    collision geometry dropped, so `package://` meshes need not exist; `balance_inertia`)."""
    model = mujoco_model(path, "urdf", balance_inertia=balance_inertia)
    arm = from_mjmodel(model, _urdf_joint_child(Path(path), end_effector), tool_offset, locked, file=str(path),
                       velocity_limits=_urdf_velocity_limits(Path(path)), home=home)
    return dataclasses.replace(arm, source=ArmSource(str(path), "urdf", tuple(sorted((locked or {}).items())),
                                                     bool(balance_inertia)))
