"""``bench_mavlink``: one bridge process streaming setpoints to N simulated vehicles, measured.

The vehicles run in a child process (point-mass backend, PX4 personality, its whole default telemetry
on a GCS link plus what the bridge asks for), so the bridge's CPU figure is its own:
``time.process_time`` over the streaming window. The child reports its own CPU and the rate of every
message it sent, so the simulator's side is measured too.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import numpy as np

from bmo3d.mavlink._pymavlink import mavlink as M


def _serve(n: int, port: int) -> None:
    """Child: N kinematic vehicles until its stdin closes; the window it measures opens on a line
    "start" on stdin. Prints the setpoint statistics, its CPU and its telemetry rates as JSON."""
    import sys
    import threading

    from bmo3d.mavlink.backend import KinematicBackend
    from bmo3d.mavlink.emulator import Emulator, EmulatorCfg
    from bmo3d.mavlink.streams import TELEMETRY

    pos = np.column_stack([np.arange(n) * 2.0, np.zeros(n), np.zeros(n)])
    em = Emulator(KinematicBackend("quadrotor", pos, dt=0.01), EmulatorCfg(base_port=port))
    stop, window = threading.Event(), {}

    def listen():
        for line in sys.stdin:
            if line.strip() == "start":
                window["t0"], window["c0"] = time.monotonic(), time.process_time()
                em.sent[:] = 0
                for times in em.sp_times:
                    times.clear()
        window["t1"], window["c1"] = time.monotonic(), time.process_time()
        stop.set()

    threading.Thread(target=listen, daemon=True).start()
    em.run(stop=stop)
    wall = window["t1"] - window.get("t0", window["t1"] - 1e-9)
    cpu = window["c1"] - window.get("c0", window["c1"])
    out = em.setpoint_stats()
    names = {m: M.mavlink_map[m].msgname for m in TELEMETRY}
    sent = em.sent.sum(axis=0) / (n * wall)  # (M,) mean Hz per vehicle
    out["telemetry_hz"] = {names[m]: round(float(hz), 2) for m, hz in zip(TELEMETRY, sent, strict=True) if hz > 0}
    out["sim_cpu_cores"] = cpu / wall
    print(json.dumps(out), flush=True)
    em.close()


def setpoint_cost_us(n: int = 100, rounds: int = 20, repeats: int = 5) -> float:
    """The simulator's CPU per position setpoint it takes (us, best of ``repeats``): the per-message work
    of SET_POSITION_TARGET_LOCAL_NED on ``n`` PX4 vehicles, without the sockets (a ratio that holds on a
    loaded machine better than the end-to-end figures)."""
    from bmo3d.mavlink import frames
    from bmo3d.mavlink.profiles import Profile
    from bmo3d.mavlink.vehicles import SwarmAutopilot

    start = np.column_stack([np.arange(n) * 2.0, np.zeros(n), np.zeros(n)])
    ap = SwarmAutopilot(Profile("px4", "quadrotor"), start, (47.0, 8.0, 400.0))
    mav = M.MAVLink(None, 255, 190)
    frame, mask = M.MAV_FRAME_LOCAL_NED, frames.POSITION_ONLY
    msgs = [
        mav.set_position_target_local_ned_encode(0, i + 1, 1, frame, mask, 1.0, 2.0, -3.0, *(0,) * 8) for i in range(n)
    ]
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        for k in range(rounds):
            for i, m in enumerate(msgs):
                ap.setpoint_local(i, m, 1.0 + k)
        best = min(best, (time.perf_counter() - t) / (rounds * n))
    return best * 1e6


def bench_mavlink(n: int = 100, rate_hz: float = 20.0, seconds: float = 10.0, base_port: int = 24540) -> dict:
    """Stream position setpoints to ``n`` vehicles at ``rate_hz`` each for ``seconds``; returns the figures."""
    from bmo3d.mavlink.bridge import Bridge, BridgeCfg
    from bmo3d.mavlink.link import Endpoint
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.mavlink_cfg import MavlinkCfg
    from bmo3d.safety.layer import Fence

    child = subprocess.Popen(
        [sys.executable, "-c", f"from bmo3d.bench.mavlink import _serve; _serve({n}, {base_port})"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert child.stdin is not None
    mission = load_mission("quadrotor_sources", [f"vehicles.count={n}", "vehicles.placement=random"])
    cfg = MavlinkCfg(setpoint_rate_hz=rate_hz)
    fence = Fence.box([-1e3, -1e3], [1e3, 1e3], 0.0, 1e3)
    endpoints = [Endpoint("udpin", "127.0.0.1", base_port + i) for i in range(n)]
    b = Bridge(mission, cfg, endpoints, BridgeCfg(), fence, altitude=2.0, min_separation=0.5)
    try:
        b.connect(timeout=30.0)
        b.hold_here()
        b.pump(1.0)  # the streams settle
        child.stdin.write("start\n")
        child.stdin.flush()
        for v in b.vehicles:
            v.setpoints_sent = 0
        t0, c0 = time.monotonic(), time.process_time()
        b.pump(seconds)
        wall, cpu = time.monotonic() - t0, time.process_time() - c0
        sent = [v.setpoints_sent for v in b.vehicles]
    finally:
        b.close()
    out, _ = child.communicate(timeout=60)
    stats = json.loads(out.strip().splitlines()[-1])
    rates = np.asarray(stats["rate_hz"])
    return {
        "vehicles": n,
        "rate_hz": rate_hz,
        "seconds": round(wall, 2),
        "sent_per_vehicle_hz": float(np.mean(sent) / wall),
        "received_hz_min": float(rates.min()),
        "received_hz_mean": float(rates.mean()),
        "received_hz_max": float(rates.max()),
        "jitter_ms_mean": 1e3 * float(np.mean(stats["jitter_s"])),
        "max_gap_ms": 1e3 * float(np.max(stats["max_gap_s"])),
        "bridge_cpu_cores": cpu / wall,
        "within_10pct": bool(np.all(np.abs(rates - rate_hz) <= 0.1 * rate_hz)),
        "sim_cpu_cores": float(stats["sim_cpu_cores"]),
        "telemetry_hz": stats["telemetry_hz"],
        "telemetry_msgs_per_s": round(float(sum(stats["telemetry_hz"].values())) * n, 1),
        "sim_setpoint_us": round(setpoint_cost_us(n), 1),
    }


def format_bench(r: dict) -> str:
    rows = [
        ("vehicles", f"{r['vehicles']}"),
        ("target rate", f"{r['rate_hz']:.0f} Hz per vehicle"),
        (
            "received rate",
            f"{r['received_hz_min']:.2f} / {r['received_hz_mean']:.2f} / {r['received_hz_max']:.2f} Hz (min/mean/max)",
        ),
        ("jitter", f"{r['jitter_ms_mean']:.2f} ms std of gaps (mean), worst gap {r['max_gap_ms']:.1f} ms"),
        ("bridge CPU", f"{r['bridge_cpu_cores']:.2f} cores"),
        ("every vehicle within 10%", "yes" if r["within_10pct"] else "NO"),
        ("simulator CPU", f"{r['sim_cpu_cores']:.2f} cores, {r['telemetry_msgs_per_s']:.0f} telemetry messages/s"),
        ("simulator per setpoint", f"{r['sim_setpoint_us']:.1f} us of CPU (SET_POSITION_TARGET_LOCAL_NED, no sockets)"),
        ("telemetry per vehicle", ", ".join(f"{k} {v:g}" for k, v in r["telemetry_hz"].items()) + " Hz"),
    ]
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{w}}  {v}" for k, v in rows)
