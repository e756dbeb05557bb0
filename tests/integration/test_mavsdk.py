"""A real, independent MAVLink stack (the native MAVSDK library) flies a simulated PX4 vehicle."""

import threading
import time

import numpy as np
import pytest

pytestmark = [pytest.mark.slow, pytest.mark.mavsdk]
mavsdk = pytest.importorskip("mavsdk")

from bmo3d.mavlink import Emulator, EmulatorCfg, Mode, WorldBackend  # noqa: E402


def _wait(cond, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.05)
    return False


def _started(off) -> bool:
    from mavsdk.plugins.offboard import OffboardError

    try:
        off.start()
        return True
    except OffboardError:  # COMMAND_DENIED: TEMPORARILY_REJECTED, try again
        return False


def test_mavsdk_arms_takes_off_and_flies_offboard():
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.offboard import Offboard, PositionNedYaw
    from mavsdk.plugins.telemetry import Telemetry

    from bmo3d.sim import build_world

    port = 18540
    world = build_world("quadrotor", 1, np.zeros((1, 3)))
    em = Emulator(WorldBackend(world), EmulatorCfg(autopilot="px4", base_port=port))
    stop = threading.Event()
    th = threading.Thread(target=em.run, kwargs={"stop": stop, "duration": 90.0}, daemon=True)
    th.start()
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = sdk.first_autopilot(10.0)
        assert system is not None
        tel, act, off = Telemetry(system), Action(system), Offboard(system)
        assert _wait(lambda: tel.position().absolute_altitude_m > 400, 10.0)  # GLOBAL_POSITION_INT arrived
        act.arm()
        assert _wait(lambda: tel.armed(), 5.0)
        act.takeoff()
        assert _wait(lambda: -tel.position_velocity_ned().position.down_m > 2.0, 15.0)
        assert world.positions()[0, 2] > 2.0  # the MuJoCo vehicle really climbed
        off.set_position_ned(PositionNedYaw(3.0, 1.0, -3.0, 0.0))  # 3 m north, 1 m east, 3 m up (streamed)
        assert _wait(lambda: _started(off), 5.0)  # PX4 refuses OFFBOARD until the stream has lasted 1 s
        assert _wait(lambda: np.allclose(world.positions()[0], [1.0, 3.0, 3.0 + 0.12], atol=0.3), 20.0)
        mode = em.profile.decode(em.profile.custom_mode(Mode(int(em.ap.mode[0]))))
        assert mode is not None and mode.name == "OFFBOARD"
        p = tel.position_velocity_ned().position
        assert abs(p.north_m - 3.0) < 0.4 and abs(p.east_m - 1.0) < 0.4
        off.stop()
    finally:
        stop.set()
        th.join(5.0)
        sdk.destroy()
        em.close()
