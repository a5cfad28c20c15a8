"""What an arm looks like, for a 3-D view: triangle meshes fixed in the arm's bodies. An arm from a
file shows the geometry MuJoCo's compiler reads from it (`file_meshes`: its meshes, decimated where
large, and its primitive shapes); the RTR capsules from its link lengths (`rtr_meshes`); any other
`TreeArm` (a DH table) capsules from each body to the next (`stick_meshes`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .._programs import mapped
from ._load import _mujoco, resolve_mesh
from ._rtr import RTR
from ._tree import TreeArm

#: meshes with more triangles than this are decimated to it (fast-simplification)
MAX_FACES = 1500
#: mesh formats MuJoCo's compiler reads
MESH_SUFFIXES = (".stl", ".obj", ".msh")


@dataclasses.dataclass(frozen=True)
class LinkMesh:
    """A triangle mesh fixed in body `body` of the arm (its index in `body_poses`; -1: the base):
    `vertices` (k, 3) in that body's frame [m], `faces` (m, 3) vertex indices."""

    name: str
    body: int
    vertices: np.ndarray
    faces: np.ndarray


def _sphere(radius: float, half: float = 0.0, rings: int = 8, sectors: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A UV sphere about z, its upper half moved up by `half` and its lower half down (a capsule
    of length 2 half between its centres; 0: a sphere)."""
    a = np.linspace(0, 2 * np.pi, sectors, endpoint=False)
    q = rings // 2
    bands = [(-np.pi / 2 + np.pi * i / rings, -half) for i in range(1, q + 1)] + [(np.pi * i / rings, half) for i in range(q)]
    ring = [np.c_[radius * np.cos(phi) * np.cos(a), radius * np.cos(phi) * np.sin(a), np.full(sectors, radius * np.sin(phi) + dz)]
            for phi, dz in bands]
    verts = np.concatenate([[[0.0, 0.0, -radius - half]], *ring, [[0.0, 0.0, radius + half]]])
    faces = [(0, 1 + (j + 1) % sectors, 1 + j) for j in range(sectors)]
    for i in range(len(bands) - 1):
        lo, hi = 1 + i * sectors, 1 + (i + 1) * sectors
        for j in range(sectors):
            k = (j + 1) % sectors
            faces += [(lo + j, lo + k, hi + k), (lo + j, hi + k, hi + j)]
    top, last = len(verts) - 1, 1 + (len(bands) - 1) * sectors
    faces += [(last + j, last + (j + 1) % sectors, top) for j in range(sectors)]
    return verts, np.array(faces)


def _cylinder(radius: float, half: float, sectors: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder about z from -half to half."""
    a = np.linspace(0, 2 * np.pi, sectors, endpoint=False)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], 1)
    verts = np.concatenate([np.c_[ring, np.full(sectors, -half)], np.c_[ring, np.full(sectors, half)],
                            [[0, 0, -half], [0, 0, half]]])
    faces = []
    for j in range(sectors):
        k = (j + 1) % sectors
        faces += [(j, k, sectors + k), (j, sectors + k, sectors + j), (2 * sectors, k, j),
                  (2 * sectors + 1, sectors + j, sectors + k)]
    return verts, np.array(faces)


def _box(half) -> tuple[np.ndarray, np.ndarray]:
    """A box with half-sizes `half` about the origin."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * np.asarray(half)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return corners, np.array([f for a, b, c, d in quads for f in ((a, b, c), (a, c, d))])


def capsule(start, end, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """A capsule of `radius` around the segment from `start` to `end` (vertices, faces)."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    d = end - start
    length = float(np.linalg.norm(d))
    verts, faces = _sphere(radius, length / 2)
    return verts @ _aligning(d).T + (start + end) / 2, faces


def _aligning(d) -> np.ndarray:
    """A rotation taking z to the direction of d (the identity for d = 0)."""
    n = np.linalg.norm(d)
    if n == 0:
        return np.eye(3)
    z = d / n
    x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], 1)


def _decimate(verts: np.ndarray, faces: np.ndarray, max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    if len(faces) <= max_faces:
        return verts, faces
    import fast_simplification

    v, f = fast_simplification.simplify(verts.astype(np.float32), faces.astype(np.int32), 1.0 - max_faces / len(faces))
    return np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)


def _primitive(mujoco, kind: int, size) -> tuple[np.ndarray, np.ndarray] | None:
    g = mujoco.mjtGeom
    if kind == g.mjGEOM_BOX:
        return _box(size)
    if kind == g.mjGEOM_SPHERE:
        return _sphere(size[0])
    if kind == g.mjGEOM_CAPSULE:
        return _sphere(size[0], size[1])
    if kind == g.mjGEOM_CYLINDER:
        return _cylinder(size[0], size[1])
    if kind == g.mjGEOM_ELLIPSOID:
        v, f = _sphere(1.0)
        return v * np.asarray(size), f
    return None  # planes, height fields, lines


def _geometry_model(path: Path):
    """The file compiled with its geometry kept: meshes MuJoCo cannot find or read, or that lie
    outside the arm's folder (`resolve_mesh`: never embedded in a page), removed with their geoms
    (the loader warns of missing ones and refuses outside ones), textures and materials dropped."""
    mujoco = _mujoco()
    spec = mujoco.MjSpec.from_file(str(path))
    spec.compiler.fusestatic = False
    spec.compiler.balanceinertia = True  # geometry only: an inertia that the arm's reading balanced need not be valid
    unreadable = set()
    for mesh in list(spec.meshes):
        found = resolve_mesh(path, mesh.file, spec.meshdir) if mesh.file else None
        if found is None or found.suffix.lower() not in MESH_SUFFIXES:
            unreadable.add(mesh.name)
            spec.delete(mesh)
        else:
            mesh.file = str(found)
    for geom in list(spec.geoms):
        if geom.meshname in unreadable and geom.type in (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_SDF):
            spec.delete(geom)
        else:
            geom.material = ""
    for group in (spec.skins, spec.hfields, spec.materials, spec.textures):
        for item in list(group):
            spec.delete(item)
    for item in list(spec.sites) + list(spec.tendons):
        item.material = ""
    return spec.compile()


def file_meshes(path, arm: TreeArm, locked: Mapping[str, float] | None = None,
                max_faces: int = MAX_FACES) -> list[LinkMesh]:
    """The geometry of the arm file `path` (that `arm` was read from) as meshes in the arm's body
    frames: the visual geoms (those that collide with nothing) where the file has any, else every
    geom (a URDF as MuJoCo reads it: its collision geometry, since MuJoCo's URDF parser keeps no
    visual elements); meshes above `max_faces` triangles decimated to it. Joints off the arm's
    chain are placed at `locked` (default 0), as in the arm."""
    mujoco = _mujoco()
    path = Path(path)
    model = _geometry_model(path)
    data = mujoco.MjData(model)
    locked = dict(locked or {})
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or "" for j in range(model.njnt)]
    home = np.asarray(arm.home, dtype=float)
    for j, name in enumerate(names):
        if name in arm.joint_names:
            data.qpos[model.jnt_qposadr[j]] = home[arm.joint_names.index(name)]
        elif int(model.jnt_type[j]) in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            data.qpos[model.jnt_qposadr[j]] = locked.get(name, 0.0)
    mujoco.mj_kinematics(model, data)
    R_body, p_body = (np.asarray(x)[0] for x in mapped(arm, "body_poses", np.asarray(arm.home, dtype=float)[None]))
    segment = {name: i for i, name in enumerate(arm.body_names)}  # a body with two joints: its last
    bodies = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or "" for b in range(model.nbody)]

    def moving_with(b: int) -> int:
        while b > 0 and bodies[b] not in segment:
            b = int(model.body_parentid[b])
        return segment.get(bodies[b], -1) if b > 0 else -1

    visual = (model.geom_contype == 0) & (model.geom_conaffinity == 0)
    shown = np.flatnonzero(visual) if visual.any() else np.arange(model.ngeom)
    out = []
    for g in shown:
        kind_g = int(model.geom_type[g])
        if kind_g == mujoco.mjtGeom.mjGEOM_MESH:
            m = int(model.geom_dataid[g])
            v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
            f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
            shape = _decimate(np.array(model.mesh_vert[v0:v0 + nv], dtype=float), np.array(model.mesh_face[f0:f0 + nf]),
                              max_faces)
        else:
            shape = _primitive(mujoco, kind_g, np.array(model.geom_size[g], dtype=float))
        if shape is None or len(shape[1]) == 0:
            continue
        world = np.asarray(data.geom_xpos[g]) + shape[0] @ np.asarray(data.geom_xmat[g]).reshape(3, 3).T
        i = moving_with(int(model.geom_bodyid[g]))
        local = world if i < 0 else (world - p_body[i]) @ R_body[i]
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or bodies[int(model.geom_bodyid[g])]
        out.append(LinkMesh(name=name, body=i, vertices=local, faces=np.asarray(shape[1], dtype=np.int64)))
    return out


def stick_meshes(arm: TreeArm, radius: float | None = None) -> list[LinkMesh]:
    """Capsules from each body's origin to its children's (at theta = 0) and from the last body's
    to the tool point: the look of an arm without geometry (a DH table)."""
    pos = np.asarray(arm.body_pos)
    tool = np.asarray(arm.tool_pos) + np.asarray(arm.tool_rot) @ np.asarray(arm.tool_offset)
    reach = float(np.sum(np.linalg.norm(pos, axis=1)) + np.linalg.norm(tool)) or 1.0
    radius = radius or 0.03 * reach
    out = [LinkMesh("base", -1, *_cylinder(1.5 * radius, 0.5 * radius))]
    for i, parent in enumerate(arm.parents):
        if parent >= 0:
            out.append(LinkMesh(f"{arm.body_names[parent]}-{arm.body_names[i]}", parent, *capsule(np.zeros(3), pos[i], radius)))
    out.append(LinkMesh(f"{arm.body_names[-1]}-tool", arm.n_joints - 1, *capsule(np.zeros(3), tool, 0.8 * radius)))
    return out


def tool_meshes(radius: float = 0.02) -> list[LinkMesh]:
    """A ball at the tool point: the look of an arm that knows no more of its bodies than its
    end effector (`AbstractArm.body_poses`' default: one body, the tool)."""
    return [LinkMesh("tool", 0, *capsule(np.zeros(3), np.zeros(3), radius))]


def rtr_meshes(arm: RTR, column: tuple[float, float] = (-0.5, 1.5)) -> list[LinkMesh]:
    """The RTR as capsules: the column (the vertical axis from column[0] to column[1] m, turned by
    theta1), link 2 (length l2, from the slider on the column to the elbow) and link 3 (length
    l3, from the elbow to the end effector), in the frames of `RTR.body_poses`."""
    l2, l3 = float(arm.l2), float(arm.l3)
    r = 0.03 * (l2 + l3)
    lo, hi = column
    return [
        LinkMesh("base", -1, *_cylinder(3 * r, 0.5 * r)),
        LinkMesh("column", 0, *capsule([0.0, 0.0, lo], [0.0, 0.0, hi], 1.2 * r)),
        LinkMesh("slider", 1, *_box([1.8 * r, 1.8 * r, 1.8 * r])),
        LinkMesh("link2", 1, *capsule([0.0, 0.0, 0.0], [l2, 0.0, 0.0], r)),
        LinkMesh("link3", 2, *capsule([0.0, 0.0, 0.0], [l3, 0.0, 0.0], 0.8 * r)),
    ]
