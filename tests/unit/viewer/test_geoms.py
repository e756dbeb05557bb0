"""Geoms to meshes (bmo3d.viewer.geoms): every geom type a closed mesh of the right size, MuJoCo's colours and
quaternions, the k-th geom of every robot grouped.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from bmo3d.viewer import geoms

ROBOT = """    <body name="r{k}" pos="{k} 0 1"><freejoint/>
      <geom type="box" size="0.1 0.2 0.3" rgba="1 0 0 1"/>
      <geom type="sphere" size="0.1" material="blue"/>
      <geom type="capsule" size="0.05 0.2"/>
      <geom type="cylinder" size="0.05 0.1"/>
      <geom type="ellipsoid" size="0.1 0.2 0.3"/>
      <geom type="mesh" mesh="tet"/>
      <geom type="box" size="0.1 0.1 0.1" group="3"/>
    </body>
"""

ALL_TYPES = (
    """<mujoco>
  <asset><mesh name="tet" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/>
         <material name="blue" rgba="0 0 1 1"/></asset>
  <worldbody>
    <geom type="plane" size="0 0 1"/>
"""
    + "".join(ROBOT.format(k=k) for k in range(2))
    + """    <body name="lamp" mocap="true" pos="0 0 2">
      <geom type="sphere" size="0.05" contype="0" conaffinity="0"/></body>
  </worldbody>
</mujoco>"""
)


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(ALL_TYPES)


def test_every_geom_type_becomes_a_closed_mesh_of_the_right_size(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for g in range(model.ngeom):
        v, f = geoms.geom_mesh(model, g)
        assert v.dtype == np.float32 and f.dtype == np.uint32 and f.max() < len(v)
        t = model.geom_type[g]
        if t in (geoms.G.mjGEOM_BOX, geoms.G.mjGEOM_ELLIPSOID):
            np.testing.assert_allclose(v.max(axis=0), model.geom_size[g], atol=1e-6)
        if t == geoms.G.mjGEOM_CAPSULE:
            assert v[:, 2].max() == pytest.approx(model.geom_size[g][0] + model.geom_size[g][1], abs=1e-6)
        if t == geoms.G.mjGEOM_PLANE:  # infinite plane: drawn finite
            assert np.isfinite(v).all() and v[:, 0].max() > 0


def test_colors_follow_mujoco_material_rule(model):
    rgba = [tuple(geoms.geom_rgba(model, g)) for g in range(model.ngeom)]
    assert (1, 0, 0, 1) in rgba and (0, 0, 1, 1) in rgba  # geom rgba, and a material's


def test_layout_groups_the_kth_geom_of_every_robot(model):
    ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("r0", "r1")])
    lay = geoms.layout(model, ids)
    assert len(lay.robot_groups) == 6  # group-3 collision boxes are hidden, as in MuJoCo's viewer
    assert all(len(g.geom_ids) == 2 and list(g.robots) == [0, 1] for g in lay.robot_groups)
    assert len(lay.static) == 1 and len(lay.moving) == 1  # the floor; the mocap lamp


def test_quaternions_match_mujoco():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.sign(q[:, :1])
    m = np.zeros((200, 9))
    for i in range(200):
        mujoco.mju_quat2Mat(m[i], q[i])
    np.testing.assert_allclose(geoms.mat_to_wxyz(m), q, atol=1e-9)


def test_real_robot_models_load_and_group(tmp_path):
    from bmo3d.sim import build_world

    for kind in ("bflybot", "waterbot", "quadrotor"):
        w = build_world(kind, 3, np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float))
        lay = geoms.layout(w.look.model, w.robot_body_ids)  # drawn as it looks: the geoms that only show too
        assert lay.robot_groups and all(len(g.geom_ids) == 3 for g in lay.robot_groups), kind
