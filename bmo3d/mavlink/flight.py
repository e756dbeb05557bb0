"""Missions over MAVLink: the world a mission's vehicles live in, and a whole bridge flight with its summary.

:func:`mission_world` builds the MuJoCo world of a mission (placement as the simulator does it);
:func:`fly` connects a :class:`~bmo3d.mavlink.bridge.Bridge`, engages, runs the BMO iterations
and always ends with the exit policy (hold, land or return), on success, Ctrl-C or a planner
error alike. Its summary has the ``sources`` metrics of ``bmo3d run``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from bmo3d.algorithm import scoring
from bmo3d.core.errors import BmoInputError
from bmo3d.mavlink.bridge import Bridge, BridgeCfg, BridgeError
from bmo3d.mission.mavlink_cfg import MavlinkCfg
from bmo3d.mission.world import initial_positions, run_streams, safety_radius
from bmo3d.safety.layer import Fence
from bmo3d.sim.kinds import kind_spec


def mission_field(mission):
    from bmo3d.mission.fields import build_field

    return build_field(mission)


def start_positions(mission) -> np.ndarray:
    """(N, 3) initial ENU positions of the mission's vehicles on the ground (z = 0): the same
    placement as ``bmo3d run`` with the mission's seed."""
    start = initial_positions(mission, run_streams(mission.seed).placement)
    start[:, 2] = 0.0
    return start


def mission_world(mission):
    """The MuJoCo world of the mission's vehicles (quadrotors start on the ground), feeling the
    mission's ``[physics]`` effects (its batteries are reported in BATTERY_STATUS)."""
    from bmo3d.sim import ArenaSpec, build_world

    a = mission.arena
    spec = ArenaSpec(size=float(max(a.size)) + 2 * float(max(np.abs(a.origin))) + 1.0)
    # no safety layer in the vehicles: an autopilot in offboard mode flies straight at its setpoint,
    # so keeping clear is the bridge's job, as it is on real vehicles
    return build_world(
        mission.vehicles.type,
        mission.vehicles.count,
        start_positions(mission),
        arena=spec,
        min_separation=mission.vehicles.min_separation,
        safety=False,
        physics=mission.physics,
        seed=mission.seed,
        payload=mission.vehicles.payload,
    )


def resolve_fence(mission, cfg: MavlinkCfg) -> Fence:
    """The geofence: the ``[mavlink.geofence]`` table, unset parts from the arena."""
    g, a = cfg.geofence, mission.arena
    lo = np.asarray(g.min if g.min is not None else a.origin, dtype=float)
    hi = np.asarray(g.max if g.max is not None else np.add(a.origin, a.size), dtype=float)
    center = np.asarray(g.center if g.center is not None else (lo + hi) / 2, dtype=float)
    radius = g.radius if g.radius is not None else float(np.min(hi - lo) / 2)
    ceiling = g.ceiling if g.ceiling is not None else float(getattr(a, "ceiling", 120.0))
    m = g.margin
    if g.shape == "cylinder":
        if radius - m <= 0:
            raise BmoInputError(f"mavlink.geofence.margin: {m} m leaves no room in a fence of radius {radius} m")
    elif np.any(hi - lo - 2 * m <= 0):
        raise BmoInputError(
            f"mavlink.geofence: expected max > min with room for the margin {m} m, "
            f"got min {lo.tolist()} and max {hi.tolist()}"
        )
    if ceiling <= g.floor:
        raise BmoInputError(f"mavlink.geofence.ceiling: expected a height above the floor {g.floor} m, got {ceiling}")
    if g.shape == "cylinder":
        return Fence.cylinder(center, radius - m, g.floor, ceiling)
    return Fence.box(lo + m, hi - m, g.floor, ceiling)


def make_bridge(mission, endpoints, options: BridgeCfg, field=None) -> Bridge:
    cfg = mission.mavlink
    v = mission.vehicles
    alt = cfg.altitude if cfg.altitude is not None else v.altitude
    fence = resolve_fence(mission, cfg)
    if kind_spec(v.type).flies:
        alt = min(max(alt, fence.floor), fence.ceiling)
    sep = cfg.min_separation if cfg.min_separation is not None else safety_radius(mission)
    return Bridge(mission, cfg, endpoints, options, fence, field=field, altitude=alt, min_separation=sep)


def warm_up(bridge: Bridge) -> None:
    """Compile (or load from numba's disk cache) the planner's and the safety layer's kernels on
    throwaway inputs before any link is watched: a cold cache costs seconds, in which the vehicles'
    heartbeats would go unread and the links look lost. Nothing of the bridge's state is touched."""
    from bmo3d.mission.world import mission_planner
    from bmo3d.safety.layer import barrier_filter

    m = bridge.mission
    rng = np.random.default_rng(0)
    pts = initial_positions(m, rng)  # (count, 3), as the bridge's planner sees them
    mission_planner(m, np.random.default_rng(0), len(pts)).plan(pts, rng.uniform(0.0, 1.0, len(pts)))
    r = bridge.barrier.radius
    pair = np.array([[0.0, 0.0, 0.0], [0.9 * r, 0.0, 0.0]])  # too close, closing: the slow path too
    barrier_filter(pair, np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]), bridge.barrier, None)


def fly(bridge: Bridge, iterations: int, progress=None) -> dict:
    """Connect, engage and run ``iterations`` BMO iterations; always ends with the exit policy."""
    m = bridge.mission
    cfg = bridge.cfg
    tol = cfg.arrive_tol if cfg.arrive_tol is not None else max(0.05, 0.3 * m.bmo.step_size)
    frames_t, frames_p = [], []
    status = "ok"
    warm_up(bridge)
    t0 = time.monotonic()
    try:
        bridge.connect()
        bridge.engage()
        t0 = time.monotonic()
        for it in range(iterations):
            bridge.iterate(time.monotonic() - t0)
            if bridge.opt.dry_run:  # nothing moves: one iteration per second of listening
                bridge.pump(1.0)
            else:
                bridge.pump(m.bmo.move_timeout_s, until=lambda: bridge.arrived(tol))
                bridge.pump(0.1)
            frames_t.append(time.monotonic() - t0)
            frames_p.append(bridge.positions_w())
            if progress:
                progress(it, bridge)
    except KeyboardInterrupt:
        status = "interrupted"
        bridge.stop()
        raise
    except BridgeError as exc:
        status = f"error: {exc}"
        bridge.stop()
    except Exception:
        status = "planner error"
        bridge.stop()
        raise
    else:
        bridge.stop()
    finally:
        bridge.close()
    return summary(bridge, frames_t, frames_p, status)


def summary(bridge: Bridge, times, positions, status: str) -> dict:
    m = bridge.mission
    radius = m.success.detection_radius
    if status == "ok":  # finished, but not with every vehicle
        gone = [
            f"vehicle {v.k + 1} {'lost' if v.lost or v.retired else v.excluded}"
            for v in bridge.vehicles
            if v.lost or v.retired or v.excluded
        ]
        status = "degraded: " + "; ".join(gone) if gone else status
    out = {
        "mission": m.name,
        "status": status,
        "dry_run": bridge.opt.dry_run,
        "iterations": len(times),
        "elapsed_s": round(times[-1], 3) if times else 0.0,
        "min_separation_m": round(bridge.min_distance, 4) if math.isfinite(bridge.min_distance) else None,
        "min_separation_required_m": bridge.min_separation,
        "vehicles": [],
        "sources": [],
        "events": [{"t": round(t, 3), "vehicle": k + 1, "event": e} for t, k, e in bridge.events],
    }
    for v in bridge.vehicles:
        p = positions[-1][v.k] if positions else [math.nan] * 3
        out["vehicles"].append(
            {
                "index": v.k,
                "system_id": v.sysid,
                "lost": v.lost,
                "retired": v.retired,
                "excluded": v.excluded,
                "setpoints_sent": v.setpoints_sent,
                "setpoints_outside_fence": v.setpoints_outside,
                "final_position": [round(float(x), 3) if math.isfinite(x) else None for x in p],
            }
        )
    field = bridge.field
    peaks = field.peaks(times[-1] if times else 0.0) if field is not None else None
    if field is not None and peaks is not None and positions:
        # scored as `bmo3d run` scores: the ground distance to each source, vehicles not heard from left out
        heard = [p[np.isfinite(p).all(axis=1)] for p in positions]
        seen = [
            scoring.score_frame(p, field.peaks(t), radius, distance=scoring.horizontal)
            for t, p in zip(times, heard, strict=True)
        ]
        first = scoring.first_capture([round(t, 3) for t in times], [s.detected for s in seen])
        within = scoring.score_frame(heard[-1], np.asarray(peaks), radius, distance=scoring.horizontal).robots_within
        for j in range(len(peaks)):
            out["sources"].append(
                {
                    "position": [round(float(x), 3) for x in peaks[j]],
                    "robots_within": int(within[j]),
                    "detected": bool(within[j] > 0),
                    "first_detection_s": first.get(j),
                }
            )
    out["detected"] = sum(s["detected"] for s in out["sources"])
    return out
