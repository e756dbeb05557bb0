"""The viewer without a browser: geoms to meshes, grouping, scene sync, recordings, the web page, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from bmo3d.viewer import geoms
from bmo3d.viewer._server import make_server, stop_server
from bmo3d.viewer.scene import SceneSync
from bmo3d.viewer.testing import StandInMissionRun

ALL_TYPES = """<mujoco>
  <asset><mesh name="tet" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/>
         <material name="blue" rgba="0 0 1 1"/></asset>
  <worldbody>
    <geom type="plane" size="0 0 1"/>
    <body name="r0" pos="0 0 1"><freejoint/>
      <geom type="box" size="0.1 0.2 0.3" rgba="1 0 0 1"/>
      <geom type="sphere" size="0.1" material="blue"/>
      <geom type="capsule" size="0.05 0.2"/>
      <geom type="cylinder" size="0.05 0.1"/>
      <geom type="ellipsoid" size="0.1 0.2 0.3"/>
      <geom type="mesh" mesh="tet"/>
      <geom type="box" size="0.1 0.1 0.1" group="3"/>
    </body>
    <body name="r1" pos="1 0 1"><freejoint/>
      <geom type="box" size="0.1 0.2 0.3" rgba="1 0 0 1"/>
      <geom type="sphere" size="0.1" material="blue"/>
      <geom type="capsule" size="0.05 0.2"/>
      <geom type="cylinder" size="0.05 0.1"/>
      <geom type="ellipsoid" size="0.1 0.2 0.3"/>
      <geom type="mesh" mesh="tet"/>
      <geom type="box" size="0.1 0.1 0.1" group="3"/>
    </body>
    <body name="lamp" mocap="true" pos="0 0 2"><geom type="sphere" size="0.05" contype="0" conaffinity="0"/></body>
  </worldbody>
</mujoco>"""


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
        lay = geoms.layout(w.model, w.robot_body_ids)
        assert lay.robot_groups and all(len(g.geom_ids) == 3 for g in lay.robot_groups), kind


def test_scene_sync_draws_a_batched_node_per_robot_geom_and_follows_the_sim():
    sim = StandInMissionRun(count=7, seed=1)
    server = make_server("127.0.0.1", 0)
    try:
        scene = SceneSync(server.scene, sim)
        assert [n for n, _ in scene.robot_nodes] == ["/robots/geom_0", "/robots/geom_1", "/robots/geom_2"]
        rec = None
        for _ in range(3):
            rec = sim.step_iteration()
            with server.atomic():
                scene.update(rec)
        h = scene.robot_nodes[0][1]
        assert h.batched_positions.shape == (7, 3)
        np.testing.assert_allclose(h.batched_positions, sim.world.positions(), atol=1e-6)
        assert scene.overlay.uv.colors.shape == (7, 2, 3)  # a screen-space marker per robot, coloured by UV
        assert scene.field is not None and scene.field.node is not None  # a 2-D field: the heat map
    finally:
        stop_server(server)


def test_live_viewer_pause_step_reset_without_a_browser():
    import time

    from bmo3d.viewer.live import LiveViewer

    sim = StandInMissionRun(count=5, seed=2)
    start = sim.world.positions()
    v = LiveViewer(sim, port=0, seed=2).start()
    try:
        deadline = time.monotonic() + 20
        while sim.iteration < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        v.pause()
        time.sleep(0.2)
        it = sim.iteration
        time.sleep(0.2)
        assert sim.iteration == it  # paused
        v.step()
        while sim.iteration == it and time.monotonic() < deadline:
            time.sleep(0.01)
        assert sim.iteration == it + 1
        v.reset(seed=2, count=6)
        while sim.world.n != 6 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert sim.iteration == 0 and sim.world.n == 6
        v.reset(seed=2, count=5)
        while sim.world.n != 5 and time.monotonic() < deadline:
            time.sleep(0.01)
        np.testing.assert_allclose(sim.world.positions(), start)
    finally:
        v.stop()
    assert v.error is None


def test_frames_are_spaced_by_the_cpu_they_cost_the_simulation():
    import threading
    import time

    from bmo3d.viewer.live import DRAW_SHARE, MAX_GAP_S, LiveViewer, _Clocks

    v = LiveViewer(StandInMissionRun(count=5), port=0, fps=30)
    try:
        loop = [t for t in v._io_threads if t.is_alive()]  # viser's event loop, which encodes and sends
        assert loop and all(t is not threading.current_thread() for t in loop)
        t0 = _Clocks(wall=0.0, sim_thread=0.0, drawn_in_sim=0.0, drawn=0.0, io=0.0, frames=0)
        # 1 s: the sim thread ran 0.5 s, 0.1 s of it drawing; 10 frames cost 0.1 s + 0.02 s in viser
        t1 = _Clocks(wall=1.0, sim_thread=0.5, drawn_in_sim=0.1, drawn=0.1, io=0.02, frames=10)
        v._clocks = lambda: t1
        v._budget(t0)
        assert v.rates["serve_share"] == pytest.approx(0.12 / 0.4)
        assert v._gap == pytest.approx(0.012 / (DRAW_SHARE * 0.4))  # 0.6 s: serving takes 5% of 0.4 s/s
        cheap = t1._replace(drawn=0.001, drawn_in_sim=0.001, io=0.0, sim_thread=0.401)
        v._clocks = lambda: cheap
        v._budget(t0)
        assert v._gap == pytest.approx(1 / 30)  # never above the fps cap
        dear = t1._replace(io=5.0)
        v._clocks = lambda: dear
        v._budget(t0)
        assert v._gap == MAX_GAP_S  # and never below one frame a second
        v._last_push = time.monotonic() - 0.1
        assert not v._frame_due()
        v.playing = False
        assert v._frame_due()  # paused, nothing to slow down: the fps cap alone
    finally:
        v.stop()


def test_live_viewer_keeps_serving_within_its_share_of_the_cpu():
    import time

    from bmo3d.viewer.live import DRAW_SHARE, LiveViewer

    v = LiveViewer(StandInMissionRun(count=1000, step_size=0.01), port=0, push_without_clients=True).start()
    try:
        deadline = time.monotonic() + 60
        while v._frames < 10 and time.monotonic() < deadline:  # the first windows set the gap
            time.sleep(0.1)
        f0, shares = v._frames, []
        while len(shares) < 4 and time.monotonic() < deadline:
            time.sleep(1.05)
            shares.append(v.rates["serve_share"])
        assert v._frames > f0  # the view still updates
        assert np.median(shares) <= 2 * DRAW_SHARE, shares
    finally:
        v.stop()
    assert v.error is None


def test_record_run_writes_viser_and_html(tmp_path):
    out = record_run_small(tmp_path)
    assert out["frames"] == 5 and Path(out["viser"]).stat().st_size > 1000
    html = Path(out["html"]).read_text()
    assert "__VISER_EMBED_DATA__" in html and html.lstrip().lower().startswith("<!doctype html")


def record_run_small(tmp_path):
    from bmo3d.viewer.record import record_run

    return record_run(StandInMissionRun(count=4), 5, tmp_path / "r.viser", tmp_path / "r.html")


def test_record_run_rejects_bad_input(tmp_path):
    from bmo3d.core.errors import BmoInputError
    from bmo3d.viewer.record import record_run

    with pytest.raises(BmoInputError):
        record_run(StandInMissionRun(count=2), 5)
    with pytest.raises(BmoInputError):
        record_run(StandInMissionRun(count=2), 5, tmp_path / "missing" / "r.viser")


def test_prepare_web_and_add_run(tmp_path):
    from bmo3d.core.errors import BmoInputError
    from bmo3d.viewer.web import add_run, prepare_web

    client = prepare_web(tmp_path)
    assert (client / "index.html").exists()
    rec = tmp_path / "runs" / "a.viser"
    rec.parent.mkdir()
    rec.write_bytes(b"x" * 10)
    entry = add_run(tmp_path, rec, title="A", agents=3)
    assert entry["path"] == "runs/a.viser"
    add_run(tmp_path, rec, title="A again")
    runs = json.loads((tmp_path / "runs.json").read_text())["runs"]
    assert [r["title"] for r in runs] == ["A again"]
    with pytest.raises(BmoInputError):
        add_run(tmp_path / "runs", tmp_path / "elsewhere.viser")


def test_view_command_is_registered_and_checks_its_flags():
    from bmo3d.cli.app import build_parser, main

    args = build_parser().parse_args(["view", "bflybot_one_lamp", "--port", "0", "--set", "bmo.step_size=0.05"])
    assert args.func.__name__ == "view" and args.host == "127.0.0.1" and args.overrides == ["bmo.step_size=0.05"]
    with pytest.raises(SystemExit) as exc:  # argparse's own refusal: one line, exit status 2
        main(["view", "bflybot_one_lamp", "--port", "70000"])
    assert exc.value.code == 2


def test_close_approaches_and_contacts_are_marked(monkeypatch):
    from types import SimpleNamespace
    from typing import cast

    from bmo3d.sim import build_world
    from bmo3d.viewer import swarmviz
    from bmo3d.viewer.protocol import SimulationView

    monkeypatch.setattr(swarmviz, "CLOSE_PERIOD_S", 0.0)  # search on every frame
    sim = StandInMissionRun(count=3, seed=0)
    sim.world.place(np.array([[0.0, 0.0], [0.05, 0.0], [2.0, 2.0]]), np.zeros(3))  # 0.05 m < 0.12 m apart
    server = make_server("127.0.0.1", 0)
    try:
        scene = SceneSync(server.scene, sim)
        with server.atomic():
            scene.update(None)
        assert scene.overlay.close_pairs.tolist() == [[0, 1]] and scene.overlay.collisions == 0
        assert scene.overlay.close.visible
        sim.world.place(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 2.0]]), np.zeros(3))
        with server.atomic():
            scene.update(None)
        assert len(scene.overlay.close_pairs) == 0 and not scene.overlay.close.visible

        # Two Bflybots placed into each other: MuJoCo's contact marks the pair red.
        world = build_world("bflybot", 3, np.array([[0, 0, 0], [0.05, 0, 0], [2, 2, 0]], float), safety=False)
        mujoco.mj_forward(world.model, world.data)
        still = cast(SimulationView, SimpleNamespace(world=world, field=None, iteration=0))  # no field: no more read
        touching = SceneSync(server.scene, still)
        with server.atomic():
            touching.update(None)
        assert touching.overlay.close_pairs.tolist() == [[0, 1]] and touching.overlay.collisions == 1
    finally:
        stop_server(server)


def test_fire_grid_texture_follows_the_spreading_fire():
    from bmo3d.fields.fire import BURNING, FUEL, NO_FUEL, Landscape, Wildfire
    from bmo3d.viewer.firegrid import FIRE_RGB, FireGround, fire_image

    fuel = np.ones((20, 30), bool)
    fuel[:, 15] = False  # a firebreak
    fire = Wildfire(Landscape(np.zeros((20, 30)), 10.0, fuel=fuel), [[55.0, 105.0]], wind_speed=3.0, seed=1)
    img = fire_image(fire.state(0.0))
    k = img.shape[0] // 20
    assert img.shape == (20 * k, 30 * k, 3) and k > 1  # whole-cell blocks, sharp in the browser
    assert (img[10 * k, 5 * k] == FIRE_RGB[BURNING]).all()  # the ignition at (55, 105) m: row 10, column 5
    assert (img[0, 15 * k] == FIRE_RGB[NO_FUEL]).all() and (img[0, 0] == FIRE_RGB[FUEL]).all()
    server = make_server("127.0.0.1", 0)
    try:
        ground = FireGround(server.scene, fire, np.array([150.0, 100.0, 0.0]), 0.01, 0.0, True)
        assert ground.node.position[:2].tolist() == [0.0, 0.0]  # centred like the MuJoCo world
        first = ground.node.image.copy()
        ground.update(30.0)  # within the same CA step: not re-sent
        assert np.array_equal(ground.node.image, first)
        ground.update(5 * 60.0)
        assert (ground.node.image == FIRE_RGB[BURNING]).all(-1).sum() > (first == FIRE_RGB[BURNING]).all(-1).sum()
    finally:
        stop_server(server)


def test_camera_fits_the_swarm_and_sources():
    from bmo3d.viewer.camera import fit_camera

    rng = np.random.default_rng(0)
    for span in (1.8, 600.0, 12_000.0):
        pts = rng.uniform(0, span, (50, 3)) * [1, 1, 0.1]
        fov = np.radians(75.0)
        pos, look, near, far = fit_camera(pts, fov, 0.1)
        axis = (look - pos) / np.linalg.norm(look - pos)
        rays = (pts - pos) / np.linalg.norm(pts - pos, axis=1, keepdims=True)
        assert np.degrees(np.arccos(np.clip(rays @ axis, -1, 1))).max() < 37.5  # every point in view
        dist = np.linalg.norm(pts - pos, axis=1)
        assert near < dist.min() and far > dist.max() and pos[2] > look[2]  # from above
