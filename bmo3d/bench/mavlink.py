"""``bench_mavlink``: one bridge process streaming setpoints to N simulated vehicles, measured.

The vehicles run in a child process (point-mass backend, PX4 personality, full telemetry), so the
CPU figure is the bridge's alone: ``time.process_time`` over the streaming window.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np


def _serve(n: int, port: int, seconds: float) -> None:
    """Child: N kinematic vehicles; prints their setpoint statistics as JSON at the end."""
    from bmo3d.mavlink.backend import KinematicBackend
    from bmo3d.mavlink.emulator import Emulator, EmulatorCfg

    pos = np.column_stack([np.arange(n) * 2.0, np.zeros(n), np.zeros(n)])
    em = Emulator(KinematicBackend("quadrotor", pos, dt=0.01), EmulatorCfg(base_port=port))
    em.run(duration=seconds)
    print(json.dumps(em.setpoint_stats()), flush=True)
    em.close()


def bench_mavlink(n: int = 50, rate_hz: float = 20.0, seconds: float = 10.0, base_port: int = 24540) -> dict:
    """Stream position setpoints to ``n`` vehicles at ``rate_hz`` each for ``seconds``; returns the figures."""
    from bmo3d.mavlink.bridge import Bridge, BridgeCfg
    from bmo3d.mavlink.link import Endpoint
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.mavlink_cfg import MavlinkCfg
    from bmo3d.safety.layer import Fence

    child = subprocess.Popen(
        [sys.executable, "-c", f"from bmo3d.bench.mavlink import _serve; _serve({n}, {base_port}, {seconds + 8.0})"],
        stdout=subprocess.PIPE,
        text=True,
    )
    mission = load_mission("quadrotor_sources", [f"vehicles.count={n}", "vehicles.placement=random"])
    cfg = MavlinkCfg(setpoint_rate_hz=rate_hz)
    fence = Fence.box([-1e3, -1e3], [1e3, 1e3], 0.0, 1e3)
    endpoints = [Endpoint("udpin", "127.0.0.1", base_port + i) for i in range(n)]
    b = Bridge(mission, cfg, endpoints, BridgeCfg(), fence, altitude=2.0, min_separation=0.5)
    try:
        b.connect(timeout=15.0)
        b.hold_here()
        t0, c0 = time.monotonic(), time.process_time()
        b.pump(seconds)
        wall, cpu = time.monotonic() - t0, time.process_time() - c0
        sent = [v.setpoints_sent for v in b.vehicles]
    finally:
        b.close()
    out, _ = child.communicate(timeout=seconds + 30)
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
    ]
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{w}}  {v}" for k, v in rows)
