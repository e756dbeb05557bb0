"""MAVLink end to end: bmo3d sim and bmo3d bridge as processes on loopback, and the bridge flying a built-in
mission."""

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
from helpers import ROOT, free_udp_base
from mavlink_kit import MISSION as QUAD3
from mavlink_kit import Sim, watch_setpoints

from bmo3d.mavlink import Endpoint, Link
from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.bridge import BridgeCfg
from bmo3d.mavlink.flight import fly, make_bridge, mission_field

_PORTS = [26000 + (os.getpid() % 40) * 100]  # away from the unit tests' ports


def _port(n=1):
    return free_udp_base(_PORTS, n, 10)


@pytest.mark.slow
def test_two_processes_sim_and_bridge_fly_the_swarm(tmp_path):
    path = tmp_path / "quad3.toml"
    path.write_text(QUAD3)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    port = _port(3)  # the mission's three vehicles
    cmd = [sys.executable, "-m", "bmo3d"]
    sim = subprocess.Popen(
        cmd + ["sim", str(path), "--mavlink", "--base-port", str(port), "--duration", "80"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        bridge = subprocess.run(
            cmd
            + [
                "bridge",
                str(path),
                "--base-port",
                str(port),
                "--arm",
                "--json",
                "--iterations",
                "4",
                "--log",
                str(tmp_path / "logs"),
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=70,
        )
        assert bridge.returncode == 0, bridge.stderr[-2000:]
        out = json.loads(bridge.stdout)
        assert out["status"] == "ok" and out["iterations"] == 4
        assert all(v["setpoints_sent"] > 40 and not v["lost"] for v in out["vehicles"])
        assert all(1.5 < v["final_position"][2] < 3.0 for v in out["vehicles"])
        assert (
            len(out["sources"]) == 1 and {"robots_within", "detected", "first_detection_s"} <= out["sources"][0].keys()
        )
        assert len(list((tmp_path / "logs").glob("*.tlog"))) == 3
    finally:
        sim.send_signal(signal.SIGINT)
        try:
            sim.wait(10)
        except subprocess.TimeoutExpired:
            sim.kill()


@pytest.mark.slow
def test_the_bridge_flies_quadrotor_sources_apart_and_inside_the_fence():
    """The built-in mission's twelve PX4 quadrotors, simulated in MuJoCo with no avoidance of their
    own, flown by the bridge: never closer than min_separation (3 m) in their own reports, no
    setpoint outside the fence once armed."""
    from bmo3d.mission.load import load_mission

    mission = load_mission("quadrotor_sources", ["bmo.move_timeout_s=4.0"])
    s = Sim(mission)
    try:
        b = make_bridge(mission, s.endpoints(), BridgeCfg(arm=True), field=mission_field(mission))
        outside = watch_setpoints(b, b.fence)
        out = fly(b, 3)
        assert out["status"] == "ok", out["status"]
        assert not outside
        assert out["min_separation_m"] >= 3.0, out["min_separation_m"]
        assert (s.world.positions()[:, 2] > 8.0).all()  # at the survey altitude
    finally:
        s.close()


# --- the command line: bmo3d sim survives, bmo3d bridge refuses a taken port ------------------
QUAD2 = """
name = "quad2"
iterations = 2
seed = 1
[vehicles]
type = "quadrotor"
count = 2
placement = "explicit"
positions = [[1.0, 1.0], [3.0, 1.0]]
altitude = 2.0
[arena]
size = [6.0, 6.0]
[field]
type = "gaussian"
[[field.sources]]
position = [4.5, 4.5]
width = 3.0
"""


# PYTHONFAULTHANDLER: a child that will not stop is made to print where it hangs (SIGABRT below).
_ENV = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONFAULTHANDLER="1")


def _stop(proc, seconds=20.0):
    """SIGTERM ``proc`` and return its stderr; one that has not exited within ``seconds`` fails the
    test with the Python stacks of its threads (faulthandler, on SIGABRT)."""
    proc.terminate()
    try:
        return proc.communicate(timeout=seconds)[1]
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)
        try:
            err = proc.communicate(timeout=10)[1]
        except subprocess.TimeoutExpired:
            proc.kill()
            err = proc.communicate()[1]
        pytest.fail(f"{proc.args[3:5]} did not stop within {seconds} s of SIGTERM; its stacks:\n{err}")


def _bmo3d(*args):
    return [sys.executable, "-m", "bmo3d", *map(str, args)]


@pytest.mark.slow
def test_bmo3d_sim_answers_nan_commands_and_keeps_running(tmp_path):
    path = tmp_path / "quad2.toml"
    path.write_text(QUAD2)
    port = _port(2)
    gcs = [Link.open(Endpoint("udpin", "127.0.0.1", port + k), 255, 190) for k in range(2)]
    sim = subprocess.Popen(
        _bmo3d("sim", path, "--mavlink", "--base-port", port, "--duration", 60),
        env=_ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )

    def wait(link, what, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            for m in link.receive():
                if what(m):
                    return m
            time.sleep(0.005)
        return None

    try:
        assert wait(gcs[0], lambda m: m.get_type() == "HEARTBEAT", 30.0), "bmo3d sim sent no heartbeat"
        link = gcs[0]
        for cmd in (176, 400, 410, 511, 512, 520, 22):
            for v in (math.nan, math.inf):
                link.send(link.mav.command_long_encode(1, 1, cmd, 0, v, v, v, v, v, v, v))
                ack = wait(link, lambda m, cmd=cmd: m.get_type() == "COMMAND_ACK" and m.command == cmd, 3.0)
                assert ack is not None and ack.result in (M.MAV_RESULT_DENIED, M.MAV_RESULT_ACCEPTED), (cmd, v)
        assert sim.poll() is None  # still running...
        assert wait(gcs[1], lambda m: m.get_type() == "HEARTBEAT", 3.0)  # ...for every vehicle
        link.send(link.mav.command_long_encode(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
        ack = wait(link, lambda m: m.get_type() == "COMMAND_ACK" and m.command == 400, 3.0)
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    finally:
        err = _stop(sim)
        for g in gcs:
            g.close()
    assert "Traceback" not in err


def test_bmo3d_bridge_on_a_taken_port_is_one_line(tmp_path):
    path = tmp_path / "quad2.toml"
    path.write_text(QUAD2)
    port = _port(2)
    holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # a process that binds asking to share
    holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    holder.bind(("127.0.0.1", port + 1))
    try:
        out = subprocess.run(
            _bmo3d("bridge", path, "--base-port", port, "--dry-run", "--iterations", 1),
            env=_ENV,
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        holder.close()
    assert out.returncode == 2 and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and str(port + 1) in lines[0] and "in use" in lines[0], out.stderr


@pytest.mark.parametrize(
    "sets,expect",
    [
        (["mavlink.vehicle_fence.GF_MAX_HOR_DIST=-5"], "mavlink.vehicle_fence.GF_MAX_HOR_DIST: expected a number in"),
        (
            ["mavlink.vehicle_fence.GF_MAX_HOR_DIST=50", "mavlink.autopilot=ardupilot"],
            "mavlink.vehicle_fence.GF_MAX_HOR_DIST: a px4 parameter, but the vehicles run ardupilot",
        ),
    ],
)
def test_bmo3d_sim_vehicle_fence_errors_are_one_line(tmp_path, sets, expect):
    path = tmp_path / "quad2.toml"
    path.write_text(QUAD2)
    args = [a for s in sets for a in ("--set", s)]
    out = subprocess.run(
        _bmo3d("sim", path, "--mavlink", "--base-port", _port(2), "--duration", 0.1, *args),
        env=_ENV,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1 and expect in out.stderr, out.stderr


def test_the_bridge_says_what_it_waits_for_and_times_out_in_one_line(tmp_path):
    path = tmp_path / "quad3.toml"
    path.write_text(QUAD3)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    port = free_udp_base(_PORTS, 3, 10)  # nobody sends there
    out = subprocess.run(
        [sys.executable, "-m", "bmo3d", "bridge", str(path), "--base-port", str(port), "--dry-run"]
        + ["--set", "mavlink.connect_timeout_s=2"],
        env=env,
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert out.returncode == 1 and out.stdout == "" and "Traceback" not in out.stderr, out.stderr
    lines = out.stderr.strip().splitlines()
    assert any(
        f"waiting for heartbeats: 0/3 vehicles heard, listening on udpin:127.0.0.1:{port}..{port + 2}" in x
        for x in lines
    )
    assert lines[-1].startswith("bmo3d bridge: no heartbeat from 3 of 3 vehicles") and "within 2 s" in lines[-1]
