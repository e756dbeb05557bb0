"""Print the Crazyflie's two visual meshes (models/crazyflie.xml) as MJCF ``<mesh>`` elements.

MuJoCo's kinematics pays per geom: board and arms become one mesh ("frame"), three of the four
rotor disks another ("props"); the front-left disk stays a red cylinder marking the front.

    python scripts/crazyflie_meshes.py
"""

from __future__ import annotations

import numpy as np

ROTOR = 0.02807  # rotor centres at (+-ROTOR, +-ROTOR, 0.008), cf2x.urdf
PROP_R, PROP_HALF = 0.0231, 0.001


def box(half, yaw=0.0, at=(0.0, 0.0, 0.0)):
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * half
    c, s = np.cos(yaw), np.sin(yaw)
    verts = corners @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + at
    faces = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
             [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]  # fmt: skip
    return verts, np.array(faces)


def disk(at, sides=16):
    a = 2 * np.pi * np.arange(sides) / sides
    ring = np.c_[PROP_R * np.cos(a), PROP_R * np.sin(a)]
    verts = np.r_[np.c_[ring, np.full(sides, -PROP_HALF)], np.c_[ring, np.full(sides, PROP_HALF)]] + at
    k, k1 = np.arange(sides), (np.arange(sides) + 1) % sides
    sides_f = np.r_[np.c_[k, k1, k1 + sides], np.c_[k, k1 + sides, k + sides]]
    fan = np.arange(1, sides - 1)
    bottom = np.c_[np.zeros(sides - 2, int), fan + 1, fan]
    top = np.c_[np.full(sides - 2, sides), fan + sides, fan + 1 + sides]
    caps = np.r_[bottom, top]
    return verts, np.r_[sides_f, caps]


def join(parts):
    verts, faces, base = [], [], 0
    for v, f in parts:
        verts.append(v)
        faces.append(f + base)
        base += len(v)
    return np.concatenate(verts), np.concatenate(faces)


def mesh_xml(name, parts) -> str:
    v, f = join(parts)
    vs = " ".join(f"{x:.5g}" for x in v.ravel())
    fs = " ".join(str(i) for i in f.ravel())
    return f'<mesh name="{name}" vertex="{vs}"\n          face="{fs}"/>'


def main() -> None:
    frame = [box((0.016, 0.016, 0.004)), box((0.032, 0.003, 0.002), np.pi / 4), box((0.032, 0.003, 0.002), -np.pi / 4)]
    props = [disk((ROTOR, -ROTOR, 0.008)), disk((-ROTOR, ROTOR, 0.008)), disk((-ROTOR, -ROTOR, 0.008))]
    print(mesh_xml("frame", frame))
    print(mesh_xml("props", props))


if __name__ == "__main__":
    main()
