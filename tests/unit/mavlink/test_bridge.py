"""The bridge against simulated vehicles: arming policy, dry run, link loss and return, exit policy, logs,
the geofence and separation, and planning exactly as the simulator."""

import os
from dataclasses import replace

import numpy as np
import pytest
from helpers import free_udp_base
from mavlink_kit import MISSION, Sim, watch_setpoints

from bmo3d.mavlink import Endpoint, Mode
from bmo3d.mavlink.bridge import BridgeCfg
from bmo3d.mavlink.flight import fly, make_bridge, mission_field

_PORT = [23000 + (os.getpid() % 40) * 100]  # away from the other MAVLink tests' ports


@pytest.fixture
def mission(tmp_path):
    from bmo3d.mission.load import load_mission

    path = tmp_path / "quad3.toml"
    path.write_text(MISSION)
    return load_mission(path)


@pytest.fixture
def sim(mission):
    s = Sim(mission)
    yield s
    s.close()


def test_nothing_armed_without_arm_and_dry_run_sends_no_setpoints(mission, sim):
    b = make_bridge(mission, sim.endpoints(), BridgeCfg(dry_run=True), field=mission_field(mission))
    out = fly(b, 2)
    assert out["status"] == "ok" and out["iterations"] == 2
    assert not sim.em.ap.armed.any() and all(len(t) == 0 for t in sim.em.sp_times)
    assert all(v["setpoints_sent"] == 0 for v in out["vehicles"])
    mission2 = replace(mission, mavlink=replace(mission.mavlink, takeoff_timeout_s=1.0))
    b = make_bridge(mission2, sim.endpoints(), BridgeCfg(arm=False), field=mission_field(mission))
    out = fly(b, 1)
    assert out["status"].startswith("error") and "--arm" in out["status"]
    assert not sim.em.ap.armed.any()


def test_flight_geofence_link_loss_return_and_tlog(mission, sim, tmp_path):
    from pymavlink import mavutil

    b = make_bridge(
        mission, sim.endpoints(), BridgeCfg(arm=True, log_dir=str(tmp_path / "logs")), field=mission_field(mission)
    )
    seen = {"lost": False, "back": False}

    def progress(it, br):
        assert b.fence.contains(br.targets_w[np.isfinite(br.targets_w).all(axis=1)]).all()
        if it == 0:
            sim.em.link_down[2] = True  # vehicle 3 goes silent
            br.pump(2.5)
            seen["lost"] = br.vehicles[2].lost and len(br.active()) == 2
        if it == 2:
            sim.em.link_down[2] = False
            br.pump(1.5, until=lambda: br.vehicles[2].retired)
            seen["back"] = br.vehicles[2].retired

    out = fly(b, 4, progress)
    assert out["status"] == "degraded: vehicle 3 lost", out  # finished, and says which vehicle it lost
    assert seen == {"lost": True, "back": True}
    assert sim.em.ap.mode[2] == Mode.HOLD  # told to hold when it came back, and not replanned
    assert (sim.em.ap.mode == Mode.HOLD).all()  # exit policy: hold
    assert (sim.world.positions()[:, 2] > 1.5).all()  # armed with --arm, flying at the mission altitude
    assert [s.keys() >= {"robots_within", "detected", "first_detection_s"} for s in out["sources"]] == [True]
    log = tmp_path / "logs" / "vehicle1.tlog"
    conn = mavutil.mavlink_connection(str(log))
    types = set()
    while (m := conn.recv_match(blocking=False)) is not None:
        types.add(m.get_type())
    assert {"HEARTBEAT", "LOCAL_POSITION_NED", "SET_POSITION_TARGET_LOCAL_NED", "COMMAND_LONG", "COMMAND_ACK"} <= types


def test_planner_error_holds_every_vehicle(mission, sim):
    class Broken:
        dim = 2

        def value(self, points, t):
            raise RuntimeError("sensor model exploded")

        def peaks(self, t=0.0):
            return None

    b = make_bridge(mission, sim.endpoints(), BridgeCfg(arm=True, dry_run=False), field=Broken())
    for v in b.vehicles:
        v.fit = float("nan")  # no published readings: the broken model is asked
    sim.em.field = None  # the vehicles publish nothing
    with pytest.raises(RuntimeError):
        fly(b, 2)
    assert (sim.em.ap.mode == Mode.HOLD).all()


@pytest.mark.parametrize("kind, autopilot", [("waterbot", "ardupilot"), ("bflybot", "px4")])
def test_ground_and_water_robots_in_mujoco_follow_the_bridge(tmp_path, kind, autopilot):
    from bmo3d.mission.load import load_mission

    text = (
        MISSION.replace('type = "quadrotor"', f'type = "{kind}"')
        .replace("step_size = 0.6", "step_size = 0.3")
        .replace("move_timeout_s = 3.0", "move_timeout_s = 6.0")
    )
    if kind == "bflybot":
        text = text.replace("step_size = 0.3", "step_size = 0.1").replace(
            "detection_radius = 1.5", "detection_radius = 0.3"
        )
    path = tmp_path / f"{kind}.toml"
    path.write_text(text)
    mission = load_mission(path, [f'mavlink.autopilot="{autopilot}"'])
    s = Sim(mission)
    try:
        start = s.world.positions().copy()
        b = make_bridge(mission, s.endpoints(), BridgeCfg(arm=True), field=mission_field(mission))
        out = fly(b, 3)
        assert out["status"] == "ok", out
        moved = np.linalg.norm(s.world.positions()[:, :2] - start[:, :2], axis=1)
        assert moved.max() > 0.5 * mission.bmo.step_size  # the MuJoCo robots drove the setpoints
        assert np.isfinite(s.world.positions()).all()
        if kind == "waterbot":  # still afloat near its waterline
            assert np.abs(s.world.positions()[:, 2] - start[:, 2]).max() < 0.05
    finally:
        s.close()


def test_a_dry_run_commands_nothing_even_to_a_vehicle_that_comes_back(mission, sim, tmp_path):
    from pymavlink import mavutil

    b = make_bridge(
        mission,
        sim.endpoints(),
        BridgeCfg(dry_run=True, log_dir=str(tmp_path / "logs")),
        field=mission_field(mission),
    )

    def progress(it, br):
        if it == 0:
            sim.em.link_down[2] = True
            br.pump(2.5)
        if it == 1:
            sim.em.link_down[2] = False
            br.pump(1.5, until=lambda: br.vehicles[2].retired)

    out = fly(b, 3, progress)
    assert out["status"] == "degraded: vehicle 3 lost", out
    conn = mavutil.mavlink_connection(str(tmp_path / "logs" / "vehicle3.tlog"))
    sent, requests = [], 0
    while (m := conn.recv_match(blocking=False)) is not None:
        if m.get_srcSystem() != 255:
            continue
        if m.get_type() in ("COMMAND_LONG", "COMMAND_INT") and m.command in (511, 512):
            requests += 1  # stream rates and message requests: allowed in a dry run
        elif m.get_type() in ("COMMAND_LONG", "COMMAND_INT", "SET_MODE", "SET_POSITION_TARGET_LOCAL_NED"):
            sent.append((m.get_type(), getattr(m, "command", None)))
    assert sent == [] and requests > 0
    assert not sim.em.ap.armed.any()


@pytest.mark.parametrize(
    "fence, needle",
    [
        ("geofence = { min = [5.0, 5.0], max = [1.0, 1.0] }", "mavlink.geofence"),
        ('geofence = { shape = "cylinder", radius = 3.0, margin = 4.0 }', "mavlink.geofence.margin"),
    ],
)
def test_a_fence_with_no_room_is_refused(tmp_path, fence, needle):
    from bmo3d.core.errors import BmoInputError
    from bmo3d.mavlink.flight import resolve_fence
    from bmo3d.mission.load import load_mission

    path = tmp_path / "bad_fence.toml"
    path.write_text(
        MISSION.replace("geofence = { floor = 1.0, ceiling = 3.0, min = [0.5, 0.5], max = [5.0, 5.0] }", fence)
    )
    m = load_mission(path)
    with pytest.raises(BmoInputError, match=needle):
        resolve_fence(m, m.mavlink)


def test_an_endpoint_without_a_host_listens_on_loopback_only():
    assert Endpoint.parse("udpin:14540").host == "127.0.0.1"
    assert Endpoint.parse("udpin:0.0.0.0:14540").host == "0.0.0.0"


CROWD = (
    MISSION.replace("count = 3", "count = 6")
    .replace(
        "positions = [[1.0, 1.0], [3.0, 1.0], [1.0, 3.0]]",
        "positions = [[2.0, 2.0], [5.0, 2.0], [8.0, 2.0], [2.0, 5.0], [5.0, 5.0], [8.0, 5.0]]",
    )
    .replace("size = [6.0, 6.0]", "size = [10.0, 8.0]")
    .replace(
        "geofence = { floor = 1.0, ceiling = 3.0, min = [0.5, 0.5], max = [5.0, 5.0] }",
        "geofence = { floor = 1.0, ceiling = 3.0, min = [1.0, 1.0], max = [9.0, 7.0] }",
    )
)


@pytest.mark.slow
def test_a_crowd_sent_to_one_corner_and_a_swap_keep_apart_inside_the_fence(tmp_path):
    """Six PX4 quadrotors in MuJoCo (no avoidance of their own) are all sent to one corner of a tight
    fence, then two of them swap places: from their own position reports, no two are ever closer than
    the mission's min_separation, and no setpoint (hold, climb, carrot) leaves the fence."""
    from bmo3d.mission.load import load_mission

    path = tmp_path / "crowd.toml"
    path.write_text(CROWD)
    mission = load_mission(path, ["vehicles.min_separation=1.5"])
    s = Sim(mission)
    try:
        b = make_bridge(mission, s.endpoints(), BridgeCfg(arm=True), field=mission_field(mission))
        outside = watch_setpoints(b, b.fence)
        b.connect()
        b.engage()
        b.goals_w[:, :2] = [1.0, 1.0]  # everyone to the corner
        b.pump(8.0)
        corner = b.positions_w()
        a, c = 0, 5
        b.goals_w[a, :2], b.goals_w[c, :2] = corner[c, :2], corner[a, :2]  # two swap places
        b.pump(10.0)
        b.stop()
        assert not outside
        assert b.min_distance >= 1.5, b.min_distance
        assert np.linalg.norm(b.positions_w()[a, :2] - corner[c, :2]) < 2.5  # the swap did happen
        assert np.isfinite(b.positions_w()).all() and len(b.active()) == 6
    finally:
        b.close()
        s.close()


def test_a_vehicle_outside_the_fence_is_refused(mission, tmp_path):
    from bmo3d.mission.load import load_mission

    path = tmp_path / "out.toml"
    path.write_text(MISSION.replace("[0.5, 0.5], max = [5.0, 5.0]", "[2.0, 0.5], max = [5.0, 5.0]"))
    m = load_mission(path)
    s = Sim(m)
    try:
        out = fly(make_bridge(m, s.endpoints(), BridgeCfg(arm=True), field=mission_field(m)), 1)
        assert out["status"].startswith("error: vehicle 1") and "outside the geofence" in out["status"]
        assert not s.em.ap.armed.any()
    finally:
        s.close()


def test_the_bridge_plans_exactly_as_the_simulator(tmp_path, monkeypatch):
    """The same state fed to the simulator's planner and to the bridge's gives the same goals, with the
    adaptive step, a radio range and message loss on."""
    from bmo3d.mavlink.bridge import Bridge
    from bmo3d.mavlink.flight import resolve_fence
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import MissionRun

    m = load_mission(
        "bflybot_two_lamps",
        [
            "bmo.adaptive_step=true",
            "comms.range=0.9",
            "comms.loss=0.3",
            "sensing.position=truth",
            "bmo.sense_time_s=0",
            "iterations=4",
        ],
    )
    sim = MissionRun(m)
    inputs, goals = [], []
    original = sim.planner.plan

    def spy(est, fitness, alive, true):
        inputs.append((est.copy(), fitness.copy(), alive.copy(), true.copy()))
        return original(est, fitness, alive, true)

    monkeypatch.setattr(sim.planner, "plan", spy)
    while not sim.done:
        sim.step_iteration()
        assert sim.goals is not None
        goals.append(sim.goals.copy())
    cfg = m.mavlink
    b = Bridge(
        m,
        cfg,
        [Endpoint("udpin", "127.0.0.1", 0) for _ in range(m.vehicles.count)],
        BridgeCfg(dry_run=True),
        resolve_fence(m, cfg),
    )
    try:
        for (est, f, alive, true), want in zip(inputs, goals, strict=True):
            assert np.array_equal(est, true)  # no odometry and no sensing pause: estimates are the truth
            assert np.array_equal(b.plan(true, f, alive), want)
    finally:
        b.close()
    assert len(goals) == 4 and sim.channel.delivered < sim.channel.sent  # messages were lost
    assert not np.all(sim.planner.state.steps == m.bmo.step_size)  # the adaptive step acted


def test_a_flight_that_never_started_still_counts_the_missions_sources(mission):
    from bmo3d.mavlink.flight import summary
    from bmo3d.mavlink.link import Endpoint as Ep

    port = free_udp_base(_PORT, 3, 10)
    bridge = make_bridge(
        mission, [Ep("udpin", "127.0.0.1", port + k) for k in range(3)], BridgeCfg(), mission_field(mission)
    )
    try:
        out = summary(bridge, [], [], "error: refused OFFBOARD")
    finally:
        bridge.close()
    assert len(out["sources"]) == 1 and out["detected"] == 0 and out["sources"][0]["position"][:2] == [4.5, 4.5]
