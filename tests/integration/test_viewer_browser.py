"""The viewer in a real browser: headless Chromium (Debian's ``chromium``) driven by playwright.

Scenes are checked on screenshots (the fire grid's colours, a marker per drone in a 600 m arena);
robots are read back from the browser's own scene: ``window.__viserMutable.nodeRefFromName[name]``
is the three.js object of a scene node, and a batched node ``/robots/geom_k`` holds an
``InstancedMesh2`` with one instance per robot (``instancesCount``, ``getPositionAt(i)``).
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT

from bmo3d.bench.viewer import CHROMIUM
from bmo3d.bench.viewer import CHROMIUM_ARGS as ARGS

pytestmark = [
    pytest.mark.slow,
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"no Chromium at {CHROMIUM} (apt-get install chromium)"),
]

INSTANCES_JS = """(name) => {
  const root = window.__viserMutable && window.__viserMutable.nodeRefFromName[name];
  if (!root) return null;
  let mesh = null;
  root.traverse((o) => { if (mesh === null && o.instancesCount !== undefined) mesh = o; });
  if (mesh === null) return null;
  const out = [];
  for (let i = 0; i < mesh.instancesCount; i++) { const p = mesh.getPositionAt(i); out.push([p.x, p.y, p.z]); }
  return out;
}"""


@pytest.fixture(scope="module")
def context(tmp_path_factory):
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")),
            executable_path=CHROMIUM,
            args=ARGS,
            headless=True,
            viewport={"width": 960, "height": 640},
        )
        yield ctx
        ctx.close()


def positions(page, name="/robots/geom_0"):
    p = page.evaluate(INSTANCES_JS, name)
    return None if p is None else np.asarray(p)


def wait_for(predicate, timeout=30.0, every=0.1):
    """Poll ``predicate`` until it gives a value; a page still navigating counts as not yet."""
    from playwright.sync_api import Error as PlaywrightError

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            value = predicate()
        except PlaywrightError:  # e.g. "Execution context was destroyed" while a frame loads
            value = None
        if value is not None and value is not False:
            return value
        time.sleep(every)
    raise AssertionError("timed out waiting")


def pixel_std(page) -> float:
    return float(screenshot(page).mean(axis=-1).std())


def test_live_viewer(context):
    from bmo3d.viewer.live import LiveViewer
    from bmo3d.viewer.testing import StandInMissionRun

    n = 12
    sim = StandInMissionRun(count=n, step_size=0.02, seed=3)
    start = sim.world.positions()
    viewer = LiveViewer(sim, port=0, fps=20, seed=3).start()
    try:
        page = context.new_page()
        page.goto(viewer.url)
        names = [name for name, _ in viewer.scene.robot_nodes]
        assert len(names) == 3  # box, sphere, cylinder: one batched node each, whatever n is
        for name in names:  # a node per robot geom, with one instance per robot
            got = wait_for(lambda name=name: p if (p := positions(page, name)) is not None and len(p) == n else None)
            assert got.shape == (n, 3)
        assert pixel_std(page) > 5.0  # not a blank page

        page.get_by_role("button", name="Pause").click()
        wait_for(lambda: not viewer.playing)
        assert viewer.error is None, viewer.error
        time.sleep(0.5)  # let the last iteration land in the browser
        a = positions(page)
        time.sleep(0.5)  # ~10 frames at 20 Hz
        b = positions(page)
        assert a is not None and b is not None
        assert np.array_equal(a, b), "robots moved while paused"
        np.testing.assert_allclose(a, sim.world.positions(), atol=1e-4)  # the browser shows the sim
        assert np.abs(a - start).max() > 1e-3  # and they had moved before the pause

        page.get_by_role("button", name="Reset").click()
        back = wait_for(lambda: (lambda p: p if np.abs(p - start).max() < 1e-4 else None)(positions(page)))
        np.testing.assert_allclose(back, start, atol=1e-4)
        assert sim.iteration == 0 and not viewer.playing
        page.close()
    finally:
        viewer.stop()
    assert viewer.error is None


def test_recorded_html_replays_from_disk(context, tmp_path):
    from bmo3d.viewer.record import record_run
    from bmo3d.viewer.testing import StandInMissionRun

    n = 8
    out = record_run(StandInMissionRun(count=n, seed=1), 20, path_html=tmp_path / "run.html")
    assert out["frames"] == 20
    page = context.new_page()
    page.goto((tmp_path / "run.html").as_uri())
    got = wait_for(lambda: (lambda p: p if p is not None and len(p) == n else None)(positions(page)))
    assert got.shape == (n, 3)
    assert pixel_std(page) > 5.0
    page.close()


def test_web_page_plays_a_listed_run(context, tmp_path):
    import http.server
    import threading
    from functools import partial

    from bmo3d.viewer.record import record_run
    from bmo3d.viewer.testing import StandInMissionRun
    from bmo3d.viewer.web import add_run, prepare_web

    web = tmp_path / "web"
    shutil.copytree(ROOT / "web", web, ignore=shutil.ignore_patterns("viser"))
    (web / "runs").mkdir(exist_ok=True)
    record_run(StandInMissionRun(count=5, seed=2), 10, path_viser=web / "runs" / "tiny.viser")
    add_run(web, web / "runs" / "tiny.viser", title="tiny", agents=5)
    prepare_web(web)
    handler = partial(http.server.SimpleHTTPRequestHandler, directory=str(web))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    try:
        page = context.new_page()
        page.goto(f"http://127.0.0.1:{httpd.server_address[1]}/index.html")
        # the list comes from runs.json after the page loads: wait for it (is_visible() does not wait)
        page.get_by_text("tiny").first.wait_for(state="visible", timeout=30_000)
        frame = wait_for(lambda: page.main_frame.child_frames and page.main_frame.child_frames[0])
        assert "playbackPath=" in page.url  # the page names the run it plays
        got = wait_for(lambda: (lambda p: p if p is not None and len(p) == 5 else None)(positions(frame)))
        assert got.shape == (5, 3)
        page.close()
    finally:
        httpd.shutdown()


def screenshot(page) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"), dtype=int)


def settled_screenshot(page, ok=lambda img: True, timeout=30.0):
    """A screenshot that satisfies ``ok`` and equals the one before it: the scene has finished
    arriving and drawing (a static scene; a frame caught mid-update would count as the picture)."""
    last = None

    def take():
        nonlocal last
        img = screenshot(page)
        same = last is not None and np.array_equal(img, last)
        last = img
        return img if same and ok(img) else None

    return wait_for(take, timeout=timeout, every=0.2)


def pixels_of(img: np.ndarray, rgb, tol: int = 12) -> int:
    return int((np.abs(img - np.asarray(rgb)).max(axis=-1) <= tol).sum())


def test_forest_fire_shows_the_fire_grid_and_every_drone(context):
    """600 m x 600 m: the fire grid is on the ground, and 20 drones far below a pixel each are seen."""
    from scipy import ndimage

    from bmo3d.fields.fire import BURNING, FUEL, NO_FUEL
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import MissionRun
    from bmo3d.viewer.firegrid import FIRE_RGB
    from bmo3d.viewer.live import LiveViewer

    sim = MissionRun(load_mission("quadrotor_forest_fire"))
    viewer = LiveViewer(sim, port=0, fps=10)
    viewer.playing = False  # the scene as it is at launch
    viewer.start()
    try:
        page = context.new_page()
        page.goto(viewer.url)
        img = settled_screenshot(page, lambda s: pixels_of(s, FIRE_RGB[FUEL]) > 10_000)
        for state in (FUEL, BURNING, NO_FUEL):  # unburnt forest, the two fires, the road and the river
            assert pixels_of(img, FIRE_RGB[state]) > 200, state
        viewer.scene.overlay.uv.visible = False
        bare = settled_screenshot(page, lambda s: not np.array_equal(s, img))
        # scipy's stubs type label() as int | tuple; with no output array given it returns (labels, count)
        blobs = ndimage.label(np.abs(img - bare).max(axis=-1) > 40)[1]  # type: ignore[index]
        assert blobs >= 15, blobs  # one marker per drone (a few may hide behind another or the panel)
        assert viewer.scene.robot_size < 1.0  # the true-scale drones alone would be under a pixel
        page.close()
    finally:
        viewer.stop()
    assert viewer.error is None
