"""The live viewer without a browser (bmo3d.viewer.live, scene): scene sync, pause, step and reset, frames paced
by their CPU cost, markers of close approaches, the fire grid, the camera."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from bmo3d.viewer._server import make_server, stop_server
from bmo3d.viewer.scene import SceneSync
from bmo3d.viewer.testing import StandInMissionRun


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
