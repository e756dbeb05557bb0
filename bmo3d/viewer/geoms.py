"""MuJoCo geoms as triangle meshes, and which of them move with which robot.

Pure functions of an ``MjModel`` / ``MjData``: nothing here knows about viser. A geom's mesh is in
the geom's own frame, so its world pose is ``data.geom_xpos[g]`` and ``data.geom_xmat[g]`` (for mesh
geoms MuJoCo has already moved the geom frame onto the mesh frame, so ``mesh_vert`` is used as is).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

G = mujoco.mjtGeom

#: MuJoCo's default geom colour: a geom with a material and this rgba takes the material's colour.
DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], dtype=np.float32)

#: Geom types drawn (SDF, flex and skin geoms are not).
DRAWN_TYPES = {
    int(t)
    for t in (
        G.mjGEOM_PLANE,
        G.mjGEOM_HFIELD,
        G.mjGEOM_SPHERE,
        G.mjGEOM_CAPSULE,
        G.mjGEOM_ELLIPSOID,
        G.mjGEOM_CYLINDER,
        G.mjGEOM_BOX,
        G.mjGEOM_MESH,
    )
}

#: Geom groups drawn by default (MuJoCo's own viewer shows groups 0-2; 3+ are usually collision).
VISIBLE_GROUPS = (0, 1, 2)


# ---------------------------------------------------------------------------------------------
# Primitive meshes (vertices (V, 3) float32, faces (F, 3) uint32), counter-clockwise outward.


def _uv_sphere(rx: float, ry: float, rz: float, n_lat: int = 10, n_lon: int = 16) -> tuple[np.ndarray, np.ndarray]:
    lat = np.linspace(0.0, np.pi, n_lat + 1)  # (n_lat + 1,)
    lon = np.linspace(0.0, 2 * np.pi, n_lon, endpoint=False)  # (n_lon,)
    st, ct = np.sin(lat)[:, None], np.cos(lat)[:, None]
    v = np.stack([rx * st * np.cos(lon), ry * st * np.sin(lon), rz * ct * np.ones_like(lon)], axis=-1).reshape(-1, 3)
    faces = []
    for i in range(n_lat):
        for j in range(n_lon):
            a, b = i * n_lon + j, i * n_lon + (j + 1) % n_lon
            c, d = a + n_lon, b + n_lon
            faces += [(a, c, b), (b, c, d)]
    return v.astype(np.float32), np.asarray(faces, dtype=np.uint32)


def _capsule(r: float, half: float, n_lat: int = 8, n_lon: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A sphere of radius r split at its equator and pulled apart to +-half along z."""
    v, f = _uv_sphere(r, r, r, 2 * (n_lat // 2), n_lon)
    v = v.copy()
    v[:, 2] += np.where(v[:, 2] >= 0.0, half, -half)
    return v, f


def _cylinder(r: float, half: float, n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)  # (n, 2)
    top = np.column_stack([ring, np.full(n, half)])
    bot = np.column_stack([ring, np.full(n, -half)])
    v = np.vstack([top, bot, [[0, 0, half], [0, 0, -half]]])
    ct, cb = 2 * n, 2 * n + 1
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, n + i, j), (j, n + i, n + j), (ct, i, j), (cb, n + j, n + i)]
    return v.astype(np.float32), np.asarray(faces, dtype=np.uint32)


def _box(hx: float, hy: float, hz: float) -> tuple[np.ndarray, np.ndarray]:
    s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float32)
    v = s * np.array([hx, hy, hz], dtype=np.float32)
    # Vertex index = 4*(x>0) + 2*(y>0) + (z>0).
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return v, np.asarray(faces, dtype=np.uint32)


def _plane(hx: float, hy: float) -> tuple[np.ndarray, np.ndarray]:
    v = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]], dtype=np.float32)
    return v, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)


def _hfield(model: mujoco.MjModel, hid: int) -> tuple[np.ndarray, np.ndarray]:
    nr, nc = int(model.hfield_nrow[hid]), int(model.hfield_ncol[hid])
    sx, sy, sz, _base = model.hfield_size[hid]
    z = model.hfield_data[model.hfield_adr[hid] : model.hfield_adr[hid] + nr * nc].reshape(nr, nc) * sz
    x, y = np.meshgrid(np.linspace(-sx, sx, nc), np.linspace(-sy, sy, nr))
    v = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    idx = np.arange(nr * nc).reshape(nr, nc)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    f = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    return v.astype(np.float32), f.astype(np.uint32)


def geom_mesh(
    model: mujoco.MjModel, g: int, plane_extent: float = 10.0, segments: int = 16
) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of geom ``g`` in its own frame; ValueError for a type not drawn (see DRAWN_TYPES).

    An infinite plane (size 0) is drawn as a square of half-side ``plane_extent``. Round shapes
    have ``segments`` around their axis (fewer for big swarms: see :func:`segments_for`).
    """
    t, s = int(model.geom_type[g]), model.geom_size[g]
    lat = max(3, segments * 5 // 8)
    if t == G.mjGEOM_PLANE:
        return _plane(s[0] if s[0] > 0 else plane_extent, s[1] if s[1] > 0 else plane_extent)
    if t == G.mjGEOM_SPHERE:
        return _uv_sphere(s[0], s[0], s[0], lat, segments)
    if t == G.mjGEOM_ELLIPSOID:
        return _uv_sphere(s[0], s[1], s[2], lat, segments)
    if t == G.mjGEOM_CAPSULE:
        return _capsule(s[0], s[1], max(2, segments // 2), segments)
    if t == G.mjGEOM_CYLINDER:
        return _cylinder(s[0], s[1], segments * 3 // 2)
    if t == G.mjGEOM_BOX:
        return _box(s[0], s[1], s[2])
    if t == G.mjGEOM_MESH:
        m = int(model.geom_dataid[g])
        va, vn = model.mesh_vertadr[m], model.mesh_vertnum[m]
        fa, fn = model.mesh_faceadr[m], model.mesh_facenum[m]
        return model.mesh_vert[va : va + vn].astype(np.float32), model.mesh_face[fa : fa + fn].astype(np.uint32)
    if t == G.mjGEOM_HFIELD:
        return _hfield(model, int(model.geom_dataid[g]))
    raise ValueError(f"geom {g}: type {t} is not drawn")


def segments_for(robots: int) -> int:
    """Segments around round robot geoms: 16 up to 100 robots, then fewer (at least 6), so a big
    swarm costs a software-rendering browser about as many triangles as 100 robots at full detail."""
    return int(np.clip(round(16 * np.sqrt(100 / max(robots, 1))), 6, 16))


def geom_rgba(model: mujoco.MjModel, g: int) -> np.ndarray:
    """The colour MuJoCo draws geom ``g`` with: its rgba, or its material's when rgba is the default."""
    rgba = model.geom_rgba[g].astype(np.float32)
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, DEFAULT_RGBA):
        rgba = model.mat_rgba[mat].astype(np.float32)
    return rgba


def is_visible(model: mujoco.MjModel, g: int) -> bool:
    return int(model.geom_group[g]) in VISIBLE_GROUPS and float(geom_rgba(model, g)[3]) > 0.0


def mat_to_wxyz(mats: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(K, 9)`` (row-major, MuJoCo's ``xmat``) to unit quaternions ``(K, 4)`` wxyz.

    The branch-free "copysign" form: each component's magnitude from the diagonal, its sign from
    the off-diagonal; accurate to ~1e-8, which is plenty for drawing, and a few times faster than
    the branching form on thousands of rows.
    """
    m = np.asarray(mats, dtype=np.float64).reshape(-1, 9)
    m00, m11, m22 = m[:, 0], m[:, 4], m[:, 8]
    q = np.empty((m.shape[0], 4))
    q[:, 0] = 1 + m00 + m11 + m22
    q[:, 1] = 1 + m00 - m11 - m22
    q[:, 2] = 1 - m00 + m11 - m22
    q[:, 3] = 1 - m00 - m11 + m22
    np.maximum(q, 0.0, out=q)
    np.sqrt(q, out=q)
    q *= 0.5
    q[:, 1] = np.copysign(q[:, 1], m[:, 7] - m[:, 5])
    q[:, 2] = np.copysign(q[:, 2], m[:, 2] - m[:, 6])
    q[:, 3] = np.copysign(q[:, 3], m[:, 3] - m[:, 1])
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q


# ---------------------------------------------------------------------------------------------
# Which geoms belong to which robot.


@dataclass
class RobotGroup:
    """One geom of the robot design, repeated across robots: drawn as one batched node.

    ``geom_ids`` (R,) holds that geom's id in each of the R robots, in robot order.
    """

    index: int  # geom index k within one robot
    geom_ids: np.ndarray  # (R,) int
    robots: np.ndarray  # (R,) int, which robots have it (all of them for identical robots)


@dataclass
class GeomLayout:
    """The geoms of a model split into robot groups, other moving geoms and static geoms."""

    robot_groups: list[RobotGroup] = field(default_factory=list)
    moving: list[int] = field(default_factory=list)  # visible non-robot geoms that can move
    static: list[int] = field(default_factory=list)  # visible geoms welded to the world


def _signature(model: mujoco.MjModel, g: int) -> tuple:
    return (
        int(model.geom_type[g]),
        tuple(np.round(model.geom_size[g], 6)),
        int(model.geom_dataid[g]),
        tuple(np.round(geom_rgba(model, g), 4)),
    )


def robot_of_body(model: mujoco.MjModel, robot_body_ids: np.ndarray) -> np.ndarray:
    """``(nbody,)`` index of the robot each body belongs to (its root or a descendant), else -1."""
    owner = np.full(model.nbody, -1, dtype=int)
    owner[np.asarray(robot_body_ids, dtype=int)] = np.arange(len(robot_body_ids))
    for b in range(1, model.nbody):  # parents come before children in MuJoCo's body order
        if owner[b] < 0:
            owner[b] = owner[model.body_parentid[b]]
    return owner


def layout(model: mujoco.MjModel, robot_body_ids: np.ndarray) -> GeomLayout:
    """Group the visible geoms: the k-th geom of every robot together (when the robots are alike)."""
    owner = robot_of_body(model, robot_body_ids)
    out = GeomLayout()
    per_robot: dict[int, list[int]] = {}
    for g in range(model.ngeom):
        if int(model.geom_type[g]) not in DRAWN_TYPES or not is_visible(model, g):
            continue
        b = int(model.geom_bodyid[g])
        r = int(owner[b])
        if r >= 0:
            per_robot.setdefault(r, []).append(g)
        elif model.body_weldid[b] == 0 and model.body_mocapid[b] < 0:
            out.static.append(g)
        else:
            out.moving.append(g)
    # Key each robot geom by (its index within the robot, its shape): alike robots share every key.
    groups: dict[tuple, tuple[list[int], list[int]]] = {}
    for r in sorted(per_robot):
        for k, g in enumerate(per_robot[r]):
            ids, robots = groups.setdefault((k, _signature(model, g)), ([], []))
            ids.append(g)
            robots.append(r)
    for (k, _sig), (ids, robots) in groups.items():
        out.robot_groups.append(RobotGroup(k, np.asarray(ids, dtype=int), np.asarray(robots, dtype=int)))
    return out
