"""Recordings that replay in a browser with no Python: ``.viser`` files and self-contained ``.html``.

:func:`record_run` steps the simulation, draws every ``every``-th iteration into the scene of a
private viser server (bound to 127.0.0.1 on a free port, no browser needed) and records the scene
messages with viser's scene serializer, one ``insert_sleep`` per frame. A ``.viser`` file plays in
viser's client (``index.html?playbackPath=run.viser``, see :mod:`bmo3d.viewer.web`); the ``.html``
file embeds the client and the recording and plays straight from disk.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bmo3d.core.errors import BmoInputError
from bmo3d.viewer._server import make_server, stop_server
from bmo3d.viewer.camera import frame_camera
from bmo3d.viewer.protocol import SimulationView
from bmo3d.viewer.scene import SceneSync, SceneViewCfg

#: Recording trails costs N x trail length segments a frame: they are on only for small swarms.
TRAILS_UP_TO = 100


def record_run(
    sim: SimulationView[Any],
    iterations: int,
    path_viser: str | Path | None = None,
    path_html: str | Path | None = None,
    *,
    every: int = 1,
    frame_s: float | None = 0.1,
    speed: float = 1.0,
    view_cfg: SceneViewCfg | None = None,
    dark_mode: bool = False,
) -> dict:
    """Run ``iterations`` iterations of ``sim`` and save what the viewer shows.

    Args:
        sim: a simulation (:class:`~bmo3d.viewer.protocol.SimulationView`); it is stepped from its current state.
        iterations: how many iterations to run (fewer if ``sim.done`` comes first).
        path_viser: where to write the ``.viser`` recording, or None.
        path_html: where to write the self-contained ``.html`` replay, or None.
        every: record one frame every this many iterations (smaller files for long runs).
        frame_s: how long each frame lasts in the replay (s); None replays in simulated time
            divided by ``speed`` (an iteration of ground robots can last several seconds).
        view_cfg: which overlays to draw; by default trails only for swarms of up to 100.

    Returns:
        ``{"frames": F, "iterations": I, "viser": path or None, "html": path or None,
        "bytes_viser": int, "bytes_html": int}``.
    """
    if path_viser is None and path_html is None:
        raise BmoInputError("record: give a .viser path, an .html path, or both")
    if int(iterations) < 1 or int(every) < 1:
        raise BmoInputError(f"record: iterations and every must be >= 1, got {iterations} and {every}")
    if speed <= 0 or (frame_s is not None and frame_s <= 0):
        raise BmoInputError(f"record: speed and frame_s must be > 0, got {speed} and {frame_s}")
    paths = {k: Path(p) for k, p in (("viser", path_viser), ("html", path_html)) if p is not None}
    for p in paths.values():
        if not p.parent.exists():
            raise BmoInputError(f"record: the folder of {p} does not exist")
    if view_cfg is None:
        view_cfg = SceneViewCfg(trails=sim.world.n <= TRAILS_UP_TO)

    server = make_server("127.0.0.1", 0)
    try:
        scene = SceneSync(server.scene, sim, view_cfg)
        frame_camera(server, sim, scene.robot_size)  # camera messages are part of the recording
        record = None
        with server.atomic():
            scene.update(record)
        serializers = {k: server.get_scene_serializer() for k in paths}
        frames, done, last_t = 0, 0, float(sim.time)
        while done < iterations and not sim.done:
            record = sim.step_iteration()
            done += 1
            if done % every and done < iterations:
                continue
            with server.atomic():
                scene.update(record)
            t = float(sim.time)
            for s in serializers.values():
                s.insert_sleep(frame_s if frame_s is not None else max(1 / 60, (t - last_t) / speed))
            last_t = t
            frames += 1
        out = {"frames": frames, "iterations": done, "viser": None, "html": None, "bytes_viser": 0, "bytes_html": 0}
        if "viser" in serializers:
            data = serializers["viser"].serialize()
            paths["viser"].write_bytes(data)
            out["viser"], out["bytes_viser"] = str(paths["viser"]), len(data)
        if "html" in serializers:
            html = serializers["html"].as_html(dark_mode=dark_mode)
            paths["html"].write_text(html, encoding="utf-8")
            out["html"], out["bytes_html"] = str(paths["html"]), len(html.encode())
        return out
    finally:
        stop_server(server)
