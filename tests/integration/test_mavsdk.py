"""A real, independent MAVLink stack (the native MAVSDK library, from PyPI) flies simulated PX4 vehicles.

One simulator for the module (MuJoCo quadrotors, PX4 personality, twice real time); each test has a
vehicle of its own, so none depends on what another left behind.
"""

import numpy as np
import pytest
from helpers import free_udp_base
from mavlink_kit import running, wait_until

pytestmark = [pytest.mark.slow, pytest.mark.mavsdk]
mavsdk = pytest.importorskip("mavsdk")

from bmo3d.mavlink import Emulator, EmulatorCfg, WorldBackend, frames  # noqa: E402
from bmo3d.mavlink.profiles import Mode  # noqa: E402

ORIGIN = (47.397742, 8.545594, 488.0)
N = 3
_PORT = [28000]


@pytest.fixture(scope="module")
def sim():
    from bmo3d.sim import build_world

    world = build_world("quadrotor", N, np.array([[5.0 * i, 0.0, 0.0] for i in range(N)]))
    em = Emulator(
        WorldBackend(world),
        EmulatorCfg(autopilot="px4", base_port=free_udp_base(_PORT, N, 10), origin=ORIGIN, realtime=2.0),
    )
    with running(em, duration=300.0):
        yield em


class Drone:
    """MAVSDK connected, as a ground station, to vehicle ``k`` of the simulator."""

    def __init__(self, sim, k):
        from mavsdk import ComponentType, Configuration, Mavsdk

        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        self.sdk.add_any_connection(f"udpin://127.0.0.1:{sim.cfg.base_port + k}")
        self.system = self.sdk.first_autopilot(10.0)
        assert self.system is not None

    def close(self):
        self.sdk.destroy()


def _geo(e, n):
    lat, lon, _ = frames.ned_to_geodetic(np.array([[n, e, 0.0]]), ORIGIN)
    return float(lat[0]), float(lon[0])


def test_mavsdk_canonical_offboard_example_starts_at_once(sim):
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.offboard import Offboard, PositionNedYaw
    from mavsdk.plugins.telemetry import Telemetry

    k = 0
    d = Drone(sim, k)
    try:
        tel, act, off = Telemetry(d.system), Action(d.system), Offboard(d.system)
        assert wait_until(lambda: tel.health().is_global_position_ok and tel.health().is_home_position_ok, 10.0)
        act.arm()
        off.set_position_ned(PositionNedYaw(0.0, 0.0, 0.0, 0.0))  # MAVSDK's example: one setpoint...
        off.start()  # ...then start at once (PX4 accepts: the setpoint is younger than COM_OF_LOSS_T)
        assert sim.ap.mode[k] == Mode.OFFBOARD
        off.set_position_ned(PositionNedYaw(2.0, 1.0, -3.0, 0.0))  # the plugin streams it at 20 Hz
        want = sim.ap.home_w[k] + (1.0, 2.0, 3.0)
        assert wait_until(lambda: np.allclose(sim.backend.positions()[k], want + (0, 0, 0.12), atol=0.35), 15.0)
        ned = lambda: tel.position_velocity_ned().position  # noqa: E731  LOCAL_POSITION_NED, 1 Hz on PX4's GCS link
        assert wait_until(lambda: abs(ned().north_m - 2.0) < 0.5 and abs(ned().east_m - 1.0) < 0.5, 3.0)
        off.stop()
        act.land()
        assert wait_until(lambda: not sim.ap.armed[k], 20.0)
    finally:
        d.close()


def test_mavsdk_action_flies_and_telemetry_follows(sim):
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry

    k = 1
    d = Drone(sim, k)
    seen = {"mode": set(), "landed": [], "battery": [], "alt": []}
    try:
        tel, act = Telemetry(d.system), Action(d.system)
        tel.subscribe_flight_mode(lambda m, _u=None: seen["mode"].add(m))
        tel.subscribe_landed_state(lambda s, _u=None: seen["landed"].append(s))
        tel.subscribe_battery(lambda b, _u=None: seen["battery"].append(b.voltage_v))
        tel.subscribe_position(lambda p, _u=None: seen["alt"].append(p.relative_altitude_m))
        assert wait_until(lambda: tel.health().is_armable, 10.0)
        act.set_takeoff_altitude(3.0)  # PARAM_SET MIS_TAKEOFF_ALT, a REAL32 on PX4
        assert sim.ap.params[k]["MIS_TAKEOFF_ALT"] == pytest.approx(3.0)
        act.arm()
        act.takeoff()
        assert wait_until(lambda: sim.ap.mode[k] == Mode.HOLD and tel.in_air(), 15.0)  # AUTO.TAKEOFF ends in HOLD
        assert sim.backend.positions()[k, 2] == pytest.approx(3.12, abs=0.3)
        lat, lon = _geo(sim.ap.home_w[k, 0] + 4.0, sim.ap.home_w[k, 1] + 3.0)
        act.goto_location(lat, lon, ORIGIN[2] + 4.0, 0.0)  # DO_REPOSITION, altitude AMSL
        goal = sim.ap.home_w[k] + (4.0, 3.0, 4.0)
        assert wait_until(lambda: np.linalg.norm(sim.backend.positions()[k] - goal - (0, 0, 0.12)) < 0.5, 15.0)
        act.land()
        assert wait_until(lambda: not sim.ap.armed[k] and not tel.armed(), 20.0)
        assert wait_until(lambda: tel.landed_state() == LandedState.ON_GROUND, 3.0)
    finally:
        d.close()
    assert {FlightMode.TAKEOFF, FlightMode.HOLD, FlightMode.LAND} <= seen["mode"]
    assert LandedState.IN_AIR in seen["landed"] and max(seen["alt"]) > 3.5
    assert seen["battery"] and 13.0 < seen["battery"][-1] < seen["battery"][0] <= 16.81  # it drained in the air


def test_mavsdk_uploads_a_geofence_and_flies_a_mission(sim):
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.geofence import Circle, FenceType, Geofence, GeofenceData, Point, Polygon
    from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
    from mavsdk.plugins.telemetry import Telemetry

    k = 2
    d = Drone(sim, k)
    home = sim.ap.home_w[k]
    try:
        tel, act, mis, fence = Telemetry(d.system), Action(d.system), Mission(d.system), Geofence(d.system)
        corners = [_geo(home[0] + dx, home[1] + dy) for dx, dy in ((-8, -8), (8, -8), (8, 8), (-8, 8))]
        poly = Polygon([Point(la, lo) for la, lo in corners], FenceType.INCLUSION)
        keep_out = Circle(Point(*_geo(home[0] - 6.0, home[1] + 6.0)), 1.5, FenceType.EXCLUSION)
        fence.upload_geofence(GeofenceData([poly], [keep_out]))
        assert sim.ap.fences[k] is not None and len(sim.missions.stores[k][1]) == 5
        assert not sim.ap.inside_fence(home + (9.0, 0.0, 2.0), k)  # outside the polygon
        assert not sim.ap.inside_fence(home + (-6.0, 6.0, 2.0), k)  # inside the keep-out circle

        def item(dx, dy, alt):
            lat, lon = _geo(home[0] + dx, home[1] + dy)
            return MissionItem(lat, lon, alt, 3.0, True, acceptance_radius_m=1.0)

        mis.upload_mission(MissionPlan([item(0, 0, 3.0), item(5, 0, 3.0), item(5, 5, 4.0)]))
        assert len(sim.missions.mission(k)) >= 3
        assert wait_until(lambda: tel.health().is_armable, 10.0)
        act.arm()
        mis.start_mission()  # MAVSDK sets PX4's AUTO.MISSION
        assert wait_until(lambda: sim.ap.mode[k] == Mode.AUTO, 5.0)
        assert wait_until(lambda: mis.is_mission_finished(), 40.0), sim.missions.current[k]
        assert np.linalg.norm(sim.backend.positions()[k] - home - (5.0, 5.0, 4.12)) < 1.2
        act.land()
        assert wait_until(lambda: not sim.ap.armed[k], 20.0)
    finally:
        d.close()
