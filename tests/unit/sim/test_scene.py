"""Robot MJCFs and scene assembly."""

import mujoco
import numpy as np
import pytest

from bmo3d.sim import ArenaSpec, SourceMarker, build_scene, build_world, model_path


@pytest.mark.parametrize("kind", ["quadrotor", "waterbot", "bflybot"])
def test_each_mjcf_loads_alone(kind):
    model = mujoco.MjModel.from_xml_path(str(model_path(kind)))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, kind) == 1
    j = mujoco.mjtJoint
    # the Bflybot's root is planar (slides x, y, a hinge about z: the floor holds it), the others free
    root = [j.mjJNT_SLIDE, j.mjJNT_SLIDE, j.mjJNT_HINGE] if kind == "bflybot" else [j.mjJNT_FREE]
    assert list(model.jnt_type[: len(root)]) == root
    assert np.isfinite(data.qpos).all()


def test_quadrotor_constants_match_mjcf():
    from bmo3d.sim.quadrotor import QuadParams

    model = mujoco.MjModel.from_xml_path(str(model_path("quadrotor")))
    p = QuadParams()
    assert model.body_mass[1] == pytest.approx(p.mass)
    assert model.body_inertia[1] == pytest.approx(p.inertia)
    # the rotors sit at the centres of the "props" mesh's four disks (32 vertices each, in rotor order)
    spec = mujoco.MjSpec.from_file(str(model_path("quadrotor")))
    disks = np.array(spec.mesh("props").uservert).reshape(4, 32, 3)
    assert disks.mean(axis=1)[:, :2] == pytest.approx(np.asarray(p.rotor_xy), abs=1e-4)


def test_scene_of_n_robots_has_prefixed_names_and_markers():
    arena = ArenaSpec.paper(inner_centers=[(-0.5, 0.0), (0.5, 0.0)])
    n = 40
    pos = np.column_stack([np.arange(n) * 0.5, np.zeros(n), np.zeros(n)])
    scene = build_scene("bflybot", n, pos, np.zeros(n), arena, [SourceMarker((0, 0, 1)), SourceMarker((1, 0, 1))])
    m = scene.model
    names = [m.body(int(b)).name for b in scene.root_body_ids]
    assert names[0] == "g0/r0/bflybot" and names[-1] == f"g1/r{n - 1}/bflybot"
    assert len(set(names)) == n
    assert m.nu == n and m.nsensor == 3 * n  # the turret servo; the wheels' traction is bmo3d's
    assert m.actuator(m.nu - 1).name == f"g1/r{n - 1}/turret"
    assert len(scene.source_mocap_ids) == 2 and m.nmocap == 2
    circle_geoms = [i for i in range(m.ngeom) if m.geom(i).name.startswith("circle")]
    assert len(circle_geoms) == 3 * 64
    assert (m.geom_contype[circle_geoms] == 0).all() and (m.geom_conaffinity[circle_geoms] == 0).all()
    assert (scene.geom_robot[m.geom_bodyid == 0] == -1).all()


def test_water_arena_has_no_floor():
    world = build_world("waterbot", 2, [[0, 0, 0], [2, 0, 0]])
    m = world.model
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor") == -1
    water = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "water")
    assert water >= 0 and m.geom_contype[water] == 0


def test_source_markers_move():
    world = build_world("quadrotor", 1, [[0, 0, 0]], sources=[SourceMarker((0, 0, 1)), SourceMarker((1, 1, 1))])
    world.set_source_positions([[2, 0, 1], [3, 3, 0.5]])
    world.step(2)
    ids = world.scene.source_mocap_ids
    assert world.data.mocap_pos[ids] == pytest.approx(np.array([[2, 0, 1], [3, 3, 0.5]]))


def test_free_joint_velocity_matches_object_velocity_xbody():
    world = build_world("waterbot", 1, [[0, 0, 0]])
    world.data.qvel[:6] = [0.3, -0.2, 0.1, 0.4, -0.5, 0.6]
    world.data.qpos[3:7] = [np.cos(0.4), 0.1, 0.2, np.sin(0.4)]
    world.data.qpos[3:7] /= np.linalg.norm(world.data.qpos[3:7])
    mujoco.mj_forward(world.model, world.data)
    st = world.state()
    res = np.zeros(6)
    mujoco.mj_objectVelocity(world.model, world.data, mujoco.mjtObj.mjOBJ_XBODY, int(world.robot_body_ids[0]), res, 1)
    v_b = st.rot_wb[0].T @ st.vel_w[0]
    assert res[3:] == pytest.approx(v_b)  # linear, body frame
    assert res[:3] == pytest.approx(st.omega_b[0])  # angular, body frame


def test_same_inputs_same_run_bit_for_bit():
    def run():
        w = build_world("quadrotor", 3, [[0, 0, 0], [2, 0, 0], [0, 2, 0]])
        w.set_targets([[1, 1, 1], [1, 1, 1.5], [0, 2, 2]])
        w.step(300)
        return w.data.qpos.copy()

    assert np.array_equal(run(), run())


def test_arena_memory_grows_with_the_swarm_so_large_scenes_compile():
    from bmo3d.sim.scene import arena_bytes

    assert arena_bytes(5000) >= 32 * 5000**2  # MuJoCo's broad phase stack for 5 000 robots
    assert arena_bytes(4) < 32 * 2**20  # small scenes stay small


@pytest.mark.parametrize("kind", ["quadrotor", "waterbot"])
def test_free_bodies_without_the_passive_pass_move_bit_for_bit_the_same(kind):
    def run(keep_flags: bool):
        pos = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
        w = build_world(kind, 3, pos)
        if not keep_flags:
            w.model.opt.disableflags = 0
        w.set_targets(pos + 1.0)
        w.step(300)
        return w

    a, b = run(True), run(False)
    off = mujoco.mjtDisableBit.mjDSBL_SPRING | mujoco.mjtDisableBit.mjDSBL_DAMPER
    assert a.model.opt.disableflags & off == off  # the MJCF's flags reach the scene
    assert np.array_equal(a.data.qpos, b.data.qpos) and np.array_equal(a.data.qvel, b.data.qvel)
    assert not np.allclose(a.positions()[:, :2], [[0, 0], [2, 0], [0, 2]], atol=0.05)  # they moved
