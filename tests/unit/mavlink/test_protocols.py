"""Hostile and careless messages in the protocols a ground station speaks beyond COMMAND_LONG: the mission
protocol (missions, fences, rally points), parameters, REQUEST_DATA_STREAM and SET_MODE. Each is answered
with the MAVLink result the autopilot sends, and the simulated vehicles keep running (hypothesis).

Real pymavlink peers on 127.0.0.1, the point-mass backend (no MuJoCo: these tests are about the protocol).
"""

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_vehicles import Gcs, _emulator

from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.mission_rules import GLOBAL_FRAMES
from bmo3d.mavlink.params import TYPES, to_wire
from bmo3d.mavlink.streams import COLUMN
from bmo3d.mavlink.vehicles import PARAMS

_EXAMPLES = int(os.environ.get("BMO3D_FUZZ_EXAMPLES", "300")) // 5  # per test and autopilot; longer: 5000
_SETTINGS = settings(
    max_examples=_EXAMPLES,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
_FLOAT = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -1.0, 1.0, 3.0, 5.0, 47.4, 1e30, -1e30]),
    st.floats(width=32),
)
_INT32 = st.one_of(st.sampled_from([0, 473977420, 85455940, 900_000_001, -(2**31)]), st.integers(-(2**31), 2**31 - 1))
_MISSION_RESULTS = {
    getattr(M, name) for name in dir(M) if name.startswith("MAV_MISSION_") and not name.startswith("MAV_MISSION_TYPE")
}


@pytest.fixture(params=["px4", "ardupilot"])
def gcs(request):
    g = Gcs(_emulator(request.param))
    g.pump(0.2, until=lambda: g.last(0, "HEARTBEAT"))
    yield g
    # still alive after everything: a heartbeat comes, positions are finite
    n = g.count(0, "HEARTBEAT")
    assert g.pump(2.5, until=lambda: g.count(0, "HEARTBEAT") > n)
    assert np.isfinite(g.em.ap.goal_w).all() and np.isfinite(g.em.backend.positions()).all()
    g.close()


def _reply(gcs, types, seconds=1.0):
    gcs.got.clear()
    gcs.pump(seconds, until=lambda: any(m.get_type() in types for _, m in gcs.got))
    return next((m for _, m in gcs.got if m.get_type() in types), None)


def _answer(gcs, types, seconds=1.0):
    """The first answer of one of ``types``; failing the test when none comes."""
    m = _reply(gcs, types, seconds)
    assert m is not None, f"no {types}"
    return m


def _item(mav, seq, frame, command, p, x, y, z, mtype, as_int=True):
    if as_int:
        return mav.mission_item_int_encode(1, 1, seq, frame, command, 0, 1, *p, x, y, z, mtype)
    return mav.mission_item_encode(1, 1, seq, frame, command, 0, 1, *p, x / 1e7, y / 1e7, z, mtype)


def _upload(gcs, mtype, items, as_int=True):
    """Upload ``items`` ((frame, command, p, x, y, z) each); the MISSION_ACK's result (None: no ACK)."""
    mav = gcs.links[0].mav
    gcs.send(0, mav.mission_count_encode(1, 1, len(items), mtype))
    for seq, (frame, command, p, x, y, z) in enumerate(items):
        got = _reply(gcs, {"MISSION_REQUEST_INT", "MISSION_ACK"})
        if got is None or got.get_type() == "MISSION_ACK":
            return None if got is None else got.type
        assert got.seq == seq
        gcs.send(0, _item(mav, seq, frame, command, p, x, y, z, mtype, as_int))
    got = _reply(gcs, {"MISSION_ACK", "MISSION_REQUEST_INT"})
    return None if got is None or got.get_type() != "MISSION_ACK" else got.type


_REL, _INT, _MIS = M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_MISSION
_HOME = (_INT, 16, (0, 0, 0, 0), 473977420, 85455940, 0.0)  # ArduPilot's item 0
_WP = (_INT, 16, (0, 0, 0, math.nan), 473977420, 85455940, 10.0)
_NAN4 = (math.nan,) * 4
_ERR, _OK = M.MAV_MISSION_ERROR, M.MAV_MISSION_ACCEPTED
#: (what, mission type, items after ArduPilot's home, float items?, PX4's answer, ArduPilot's answer), each answer
#: read from the firmware (PX4 mavlink_mission.cpp; ArduPilot AP_Mission, MissionItemProtocol_*, AC_PolyFence_loader).
_FIRMWARE_ANSWERS = [
    ("a waypoint", 0, [_WP], False, _OK, _OK),
    (
        "unknown command",
        0,
        [(_INT, 4242, (0,) * 4, 1, 1, 5.0)],
        False,
        M.MAV_MISSION_UNSUPPORTED,
        M.MAV_MISSION_UNSUPPORTED,
    ),
    ("command 0", 0, [(_INT, 0, (0,) * 4, 1, 1, 5.0)], False, M.MAV_MISSION_UNSUPPORTED, M.MAV_MISSION_INVALID),
    (
        "local frame",
        0,
        [(M.MAV_FRAME_LOCAL_NED, 16, (0,) * 4, 1, 1, 5.0)],
        False,
        M.MAV_MISSION_UNSUPPORTED_FRAME,
        M.MAV_MISSION_UNSUPPORTED_FRAME,
    ),
    (
        "terrain frame",
        0,
        [(M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, 16, (0,) * 4, 473977420, 85455940, 5.0)],
        False,
        M.MAV_MISSION_UNSUPPORTED_FRAME,
        _OK,
    ),
    (
        "NaN hold time",
        0,
        [(_INT, 16, (math.nan, 0, 0, 0), 473977420, 85455940, 5.0)],
        False,
        _OK,
        M.MAV_MISSION_INVALID_PARAM1,
    ),
    (
        "inf param 3",
        0,
        [(_INT, 16, (0, 0, math.inf, 0), 473977420, 85455940, 5.0)],
        False,
        _OK,
        M.MAV_MISSION_INVALID_PARAM3,
    ),
    (
        "NaN altitude",
        0,
        [(_INT, 16, (0,) * 4, 473977420, 85455940, math.nan)],
        False,
        _OK,
        M.MAV_MISSION_INVALID_PARAM7,
    ),
    ("latitude 91", 0, [(_INT, 16, (0,) * 4, 910000000, 85455940, 5.0)], False, _OK, M.MAV_MISSION_INVALID_PARAM5_X),
    (
        "longitude 181",
        0,
        [(_INT, 16, (0,) * 4, 473977420, 1810000000, 5.0)],
        False,
        _OK,
        M.MAV_MISSION_INVALID_PARAM6_Y,
    ),
    (
        "float latitude NaN",
        0,
        [(_REL, 16, (0,) * 4, math.nan, 85455940, 5.0)],
        True,
        _OK,
        M.MAV_MISSION_INVALID_PARAM5_X,
    ),
    ("altitude 10^6 m", 0, [(_INT, 16, (0,) * 4, 473977420, 85455940, 1e6)], False, _OK, M.MAV_MISSION_INVALID_PARAM7),
    ("global-frame RTL", 0, [(_INT, 20, (0,) * 4, 0, 0, 0.0)], False, M.MAV_MISSION_UNSUPPORTED, _OK),
    ("mission-frame RTL", 0, [(_MIS, 20, (0,) * 4, 0, 0, 0.0)], False, _OK, _OK),
    ("DO_CHANGE_SPEED", 0, [(_MIS, 178, (1, 3, -1, 0), 0, 0, 0.0)], False, _OK, _OK),
    (
        "DO_CHANGE_SPEED, global frame",
        0,
        [(_INT, 178, (1, 3, -1, 0), 0, 0, 0.0)],
        False,
        M.MAV_MISSION_UNSUPPORTED,
        _OK,
    ),
    ("CONDITION_YAW", 0, [(_MIS, 115, (90, 0, 1, 0), 0, 0, 0.0)], False, M.MAV_MISSION_UNSUPPORTED, _OK),
    ("DO_JUMP to 0", 0, [_WP, (_MIS, 177, (0, 2, 0, 0), 0, 0, 0.0)], False, _OK, _ERR),
    ("DO_JUMP past the end", 0, [_WP, (_MIS, 177, (9, 2, 0, 0), 0, 0, 0.0)], False, _OK, _ERR),
    (
        "a fence vertex in a mission",
        0,
        [(_INT, 5001, (4, 0, 0, 0), 473977420, 85455940, 0.0)],
        False,
        _ERR,
        M.MAV_MISSION_UNSUPPORTED,
    ),
    ("NaN in a waypoint's yaw", 0, [(_INT, 16, (0, 0, 0, math.nan), 473977420, 85455940, 5.0)], False, _OK, _OK),
    (
        "NaN everywhere, DO_SET_SERVO",
        0,
        [(_MIS, 183, _NAN4, 0, 0, math.nan)],
        False,
        M.MAV_MISSION_UNSUPPORTED,
        M.MAV_MISSION_INVALID_PARAM1,
    ),
    ("polygon of 2", 1, [(_INT, 5001, (2, 0, 0, 0), 473977420, 85455940, 0.0)] * 2, False, _ERR, _ERR),
    (
        "polygon of NaN vertices",
        1,
        [(_INT, 5001, _NAN4, 473977420, 85455940, 0.0)],
        False,
        _ERR,
        M.MAV_MISSION_INVALID_PARAM1,
    ),
    (
        "polygon of 300",
        1,
        [(_INT, 5001, (300, 0, 0, 0), 473977420, 85455940, 0.0)],
        False,
        _OK,
        M.MAV_MISSION_INVALID_PARAM1,
    ),
    ("polygon cut short", 1, [(_INT, 5001, (4, 0, 0, 0), 473977420, 85455940, 0.0)] * 3, False, _OK, _ERR),
    ("circle of radius 0", 1, [(_INT, 5003, (0, 0, 0, 0), 473977420, 85455940, 0.0)], False, _OK, _ERR),
    (
        "fence in the mission frame",
        1,
        [(_MIS, 5003, (5, 0, 0, 0), 473977420, 85455940, 0.0)],
        False,
        M.MAV_MISSION_UNSUPPORTED,
        M.MAV_MISSION_UNSUPPORTED_FRAME,
    ),
    ("a waypoint in a fence", 1, [_WP], False, _OK, M.MAV_MISSION_UNSUPPORTED),
    ("rally point", 2, [(_INT, 5100, (0,) * 4, 473977420, 85455940, 20.0)], False, _OK, _OK),
    (
        "rally point, AMSL frame",
        2,
        [(M.MAV_FRAME_GLOBAL_INT, 5100, (0,) * 4, 473977420, 85455940, 20.0)],
        False,
        _OK,
        M.MAV_MISSION_UNSUPPORTED_FRAME,
    ),
    (
        "rally point 40 km up",
        2,
        [(_INT, 5100, (0,) * 4, 473977420, 85455940, 40000.0)],
        False,
        _OK,
        M.MAV_MISSION_INVALID_PARAM7,
    ),
]


@pytest.mark.parametrize("case", _FIRMWARE_ANSWERS, ids=[c[0] for c in _FIRMWARE_ANSWERS])
def test_mission_items_get_the_firmwares_answer(gcs, case):
    what, mtype, items, floats, px4, ardupilot = case
    ap = gcs.em.cfg.autopilot
    home = ap == "ardupilot" and mtype == 0
    want = ardupilot if ap == "ardupilot" else px4
    before = list(gcs.em.missions.stores[0][mtype])
    got = _upload(gcs, mtype, ([_HOME] if home else []) + list(items), as_int=not floats)
    assert got == want, (what, got, want)
    stored = gcs.em.missions.stores[0][mtype]
    if want == _OK:
        assert len(stored) == len(items) + int(home)
    elif mtype == 1 or ap == "px4":  # staged uploads: a refused one leaves the list as it was
        assert stored == before


def test_px4_stores_any_numbers_and_its_feasibility_check_refuses_auto(gcs):
    if gcs.em.cfg.autopilot != "px4":
        pytest.skip("PX4's behaviour")
    assert _upload(gcs, 0, [(_INT, 16, (0,) * 4, 910000000, 85455940, 5.0)]) == _OK  # latitude 91
    from bmo3d.mavlink.profiles import Mode

    gcs.cmd(0, M.MAV_CMD_DO_SET_MODE, *gcs.em.profile.set_mode_params(Mode.AUTO))
    assert gcs.ack(0, M.MAV_CMD_DO_SET_MODE) == M.MAV_RESULT_TEMPORARILY_REJECTED
    gcs.pump(0.2)
    texts = [m.text for _, m in gcs.got if m.get_type() == "STATUSTEXT"]
    assert any(t.startswith("Mission rejected") for t in texts), texts
    gcs.cmd(0, M.MAV_CMD_MISSION_START)
    assert gcs.ack(0, M.MAV_CMD_MISSION_START) == M.MAV_RESULT_TEMPORARILY_REJECTED


def test_mission_counts_and_types_get_the_autopilots_answers(gcs):
    mav, limits = gcs.links[0].mav, gcs.em.profile.mission_limits
    px4 = gcs.em.cfg.autopilot == "px4"
    unknown = M.MAV_MISSION_NO_SPACE if px4 else M.MAV_MISSION_UNSUPPORTED  # PX4: MAX_COUNT has no such type
    for mtype, count, want in (
        (0, 65535, M.MAV_MISSION_NO_SPACE),  # the most a uint16 count carries (10^9 does not fit the field)
        (1, limits[1] + 1, M.MAV_MISSION_NO_SPACE),
        (2, limits[2] + 1, M.MAV_MISSION_NO_SPACE),
        (7, 1, unknown),  # no such mission type
        (255, 1, unknown),  # "all" is for clearing only
        (0, 0, M.MAV_MISSION_ACCEPTED),  # an empty upload clears
    ):
        gcs.send(0, mav.mission_count_encode(1, 1, count, mtype))
        ack = _reply(gcs, {"MISSION_ACK", "MISSION_REQUEST_INT"})
        assert ack is not None and ack.get_type() == "MISSION_ACK" and ack.type == want, (mtype, count, ack)
    gcs.send(0, mav.mission_clear_all_encode(1, 1, 255))  # PX4 clears all; ArduPilot has no protocol for "all"
    assert _answer(gcs, {"MISSION_ACK"}).type == (M.MAV_MISSION_ACCEPTED if px4 else M.MAV_MISSION_UNSUPPORTED)
    gcs.send(0, mav.mission_request_list_encode(1, 1, 3))  # PX4: a count of 0; ArduPilot: UNSUPPORTED
    got = _answer(gcs, {"MISSION_ACK", "MISSION_COUNT"})
    if px4:
        assert got.get_type() == "MISSION_COUNT" and got.count == 0
    else:
        assert got.get_type() == "MISSION_ACK" and got.type == M.MAV_MISSION_UNSUPPORTED
    gcs.send(0, mav.mission_request_int_encode(1, 1, 5, 0))  # nothing stored at 5: ERROR (ArduPilot: the count first)
    got = _answer(gcs, {"MISSION_ACK", "MISSION_ITEM_INT", "MISSION_COUNT"})
    assert got.get_type() == ("MISSION_ACK" if px4 else "MISSION_COUNT")
    gcs.pump(0.5, until=lambda: gcs.last(0, "MISSION_ACK") is not None)
    assert gcs.last(0, "MISSION_ACK").type == M.MAV_MISSION_ERROR
    gcs.send(0, _item(mav, 0, *_WP, 0))  # an item with no upload going on
    assert _answer(gcs, {"MISSION_ACK"}).type == M.MAV_MISSION_ERROR


@given(
    mtype=st.sampled_from([0, 1, 2]),
    frame=st.one_of(st.sampled_from(sorted(GLOBAL_FRAMES) + [M.MAV_FRAME_MISSION]), st.integers(0, 255)),
    command=st.one_of(
        st.sampled_from([16, 17, 19, 20, 21, 22, 93, 177, 178, 179, 5001, 5003, 5100]), st.integers(0, 65535)
    ),
    p=st.lists(_FLOAT, min_size=4, max_size=4),
    xy=st.tuples(_INT32, _INT32),
    z=_FLOAT,
    as_int=st.booleans(),
    seq_error=st.booleans(),
)
@_SETTINGS
def test_hostile_mission_items_are_answered_and_the_vehicle_keeps_flying(
    gcs, mtype, frame, command, p, xy, z, as_int, seq_error
):
    em, mav = gcs.em, gcs.links[0].mav
    rules = em.profile.mission_rules
    home_at_0 = em.profile.mission_home_at_0 and mtype == 0
    before = [list(em.missions.stores[0][t]) for t in (0, 1, 2)]
    gcs.send(0, mav.mission_count_encode(1, 1, 2 if home_at_0 else 1, mtype))
    req = _reply(gcs, {"MISSION_REQUEST_INT", "MISSION_ACK"})
    assert req is not None and req.get_type() == "MISSION_REQUEST_INT" and req.seq == 0
    if home_at_0:  # ArduPilot: item 0 is home
        gcs.send(0, _item(mav, 0, *_HOME, 0))
        assert _answer(gcs, {"MISSION_REQUEST_INT", "MISSION_ACK"}).seq == 1
    seq = (5 if seq_error else 0) + int(home_at_0)
    gcs.send(0, _item(mav, seq, frame, command, p, xy[0], xy[1], z, mtype, as_int))
    ack = _reply(gcs, {"MISSION_ACK", "MISSION_REQUEST_INT"}, 0.3)
    f32 = [float(np.float32(v)) for v in p]
    lat = float(np.float32(xy[0] / 1e7)) if not as_int else xy[0] / 1e7
    lon = float(np.float32(xy[1] / 1e7)) if not as_int else xy[1] / 1e7
    ardupilot = em.cfg.autopilot == "ardupilot"
    degrees = ardupilot and not as_int and command not in (202, 203, 1000, 42703)
    converted = not (degrees and (abs(lat) > 90 or abs(lon) > 180))  # ArduPilot converts a float item first
    if seq_error and converted:  # PX4 ignores an unexpected item (and asks again); ArduPilot says so
        assert ack is None or ack.type == M.MAV_MISSION_INVALID_SEQUENCE
        assert em.missions.uploads[0] is not None  # the upload goes on
        gcs.send(0, mav.mission_ack_encode(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, mtype))
        gcs.pump(0.05)
        return
    assert ack is not None and ack.get_type() == "MISSION_ACK" and ack.type in _MISSION_RESULTS
    if ardupilot:  # ArduPilot's checks, restated from the firmware
        if degrees and abs(lat) > 90:
            assert ack.type == M.MAV_MISSION_INVALID_PARAM5_X
        elif degrees and abs(lon) > 180:
            assert ack.type == M.MAV_MISSION_INVALID_PARAM6_Y
        elif mtype == 0 and command not in (16, 21, 22) and any(math.isnan(v) for v in f32):
            nan = next(k for k, v in enumerate(f32) if math.isnan(v) or math.isinf(v))
            assert ack.type == M.MAV_MISSION_INVALID_PARAM1 + nan
        elif mtype == 0 and any(math.isinf(v) for v in f32):
            assert ack.type in (
                M.MAV_MISSION_INVALID_PARAM1,
                M.MAV_MISSION_INVALID_PARAM2,
                M.MAV_MISSION_INVALID_PARAM3,
                M.MAV_MISSION_INVALID_PARAM4,
            )
    else:  # PX4 checks the frame and the command, never the numbers
        if frame not in (0, 3, 5, 6, 2):
            assert ack.type == M.MAV_MISSION_UNSUPPORTED_FRAME
    if not converted:  # the upload goes on
        gcs.send(0, mav.mission_ack_encode(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, mtype))
    if ack.type != M.MAV_MISSION_ACCEPTED and (mtype == 1 or em.cfg.autopilot == "px4"):
        assert [list(em.missions.stores[0][t]) for t in (0, 1, 2)] == before  # staged: nothing changed
    for t in (0, 1, 2):  # whatever is stored, the firmware's own checks passed
        stored = em.missions.stores[0][t]
        assert all(rules.check_item(it, t, True, len(stored)) == M.MAV_MISSION_ACCEPTED for it in stored), stored


@given(
    name=st.one_of(st.sampled_from(sorted(set(PARAMS["px4"]) | set(PARAMS["ardupilot"]))), st.text(max_size=16)),
    value=_FLOAT,
    ptype=st.integers(0, 12),
)
@_SETTINGS
def test_hostile_param_sets_never_store_what_the_firmware_would_refuse(gcs, name, value, ptype):
    em, mav = gcs.em, gcs.links[0].mav
    ap = em.cfg.autopilot
    before = dict(em.ap.params[0])
    gcs.send(0, mav.param_set_encode(1, 1, name.encode("utf-8", "ignore")[:16], value, ptype))
    gcs.pump(0.05)
    params = em.ap.params[0]
    assert set(params) == set(before)
    for key, v in params.items():
        _, lo, hi = PARAMS[ap][key]
        assert math.isfinite(v) and lo <= v <= hi, (key, v)
    if ap == "px4" and name in TYPES["px4"]:
        want = M.MAV_PARAM_TYPE_INT32 if TYPES["px4"][name] == M.MAV_PARAM_TYPE_INT32 else M.MAV_PARAM_TYPE_REAL32
        if ptype != want:  # PX4: "[pm] param types mismatch", nothing set, no PARAM_VALUE
            assert params[name] == before[name]


def test_params_read_back_with_the_firmwares_types(gcs):
    em, mav = gcs.em, gcs.links[0].mav
    ap = em.cfg.autopilot
    gcs.send(0, mav.param_request_list_encode(1, 1))
    assert gcs.pump(2.0, until=lambda: gcs.count(0, "PARAM_VALUE") >= len(PARAMS[ap]))
    values = {m.param_id: m for _, m in gcs.got if m.get_type() == "PARAM_VALUE"}
    bytewise = ap == "px4"
    for name, m in values.items():
        assert m.param_type == TYPES[ap][name]
        assert m.param_value == pytest.approx(to_wire(em.ap.params[0][name], m.param_type, bytewise), nan_ok=True)
    for index in (-2, len(PARAMS[ap]), 2**15 - 1):  # nothing there: no answer, as both autopilots
        gcs.got.clear()
        gcs.send(0, mav.param_request_read_encode(1, 1, b"", index))
        gcs.pump(0.2)
        assert gcs.count(0, "PARAM_VALUE") == 0


@given(stream=st.integers(0, 255), rate=st.integers(0, 65535), start=st.integers(0, 255))
@_SETTINGS
def test_request_data_stream_of_any_numbers_keeps_the_rates_sane(gcs, stream, rate, start):
    em, mav = gcs.em, gcs.links[0].mav
    before = em.rates.copy()
    gcs.send(0, mav.request_data_stream_encode(1, 1, stream, rate, start))
    gcs.pump(0.03)
    assert np.isfinite(em.rates).all() and (em.rates >= 0).all() and (em.rates <= 100).all()
    groups = em.profile.data_stream_groups
    known = groups is not None and start in (0, 1) and (stream in groups or stream == M.MAV_DATA_STREAM_ALL)
    if not known or groups is None:  # PX4 ignores it; ArduPilot ignores what it does not know
        assert np.array_equal(em.rates, before)
        return
    chosen = list(groups) if stream == M.MAV_DATA_STREAM_ALL else [stream]
    for g in chosen:
        for m in groups[g][1]:
            assert em.rates[0, COLUMN[m]] == (min(rate, 50) if start else 0)


@given(base=st.integers(0, 255), custom=st.integers(0, 2**32 - 1))
@_SETTINGS
def test_set_mode_of_any_numbers_is_answered(gcs, base, custom):
    mav = gcs.links[0].mav
    gcs.send(0, mav.set_mode_encode(1, base, custom))
    ack = _reply(gcs, {"COMMAND_ACK"}, 0.5)
    assert ack is not None and ack.command == M.MAVLINK_MSG_ID_SET_MODE
    assert ack.result in (M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_DENIED, gcs.em.profile.refused)


def _uploaded(ap, mtype, items):
    ap.missions.stores[0][mtype] = items
    ap.missions.changed.append((0, mtype))
    ap.lists_changed()


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_rtl_goes_to_the_nearest_rally_point_and_an_uploaded_fence_is_kept(autopilot):
    from test_vehicles import _autopilot

    from bmo3d.mavlink import frames
    from bmo3d.mavlink.missions import Item
    from bmo3d.mavlink.profiles import Mode

    params = {"FENCE_ENABLE": 1.0} if autopilot == "ardupilot" else {}
    ap = _autopilot(autopilot, params=params)

    def at(e, n, command, p1=0.0):
        lat, lon, _ = frames.ned_to_geodetic(np.array([[n, e, 0.0]]), ap.swarm_origin)
        return Item(
            0,
            M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
            command,
            0,
            1,
            (p1, 0, 0, 0),
            int(round(lat[0] * 1e7)),
            int(round(lon[0] * 1e7)),
            0.0,
            0,
        )

    _uploaded(ap, 2, [at(20.0, 0.0, M.MAV_CMD_NAV_RALLY_POINT), at(-30.0, 0.0, M.MAV_CMD_NAV_RALLY_POINT)])
    square = [
        at(e, n, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 4) for e, n in ((-40, -5), (40, -5), (40, 5), (-40, 5))
    ]
    _uploaded(ap, 1, square)
    assert ap.fence_active()[0]
    ap.armed[0], ap.mode[0] = True, int(Mode.OFFBOARD)
    ap.pos_w[0] = (15.0, 0.0, 5.0)
    assert ap.command(0, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0,) * 7, 0.0) == M.MAV_RESULT_ACCEPTED
    assert ap.goal_w[0, :2] == pytest.approx((20.0, 0.0), abs=0.01)  # the rally point, nearer than home
    ap.mode[0] = int(Mode.OFFBOARD)
    ap.update(np.array([[15.0, 0.0, 5.0]]), np.zeros((1, 3)), 1.0)
    ap.update(np.array([[15.0, 6.0, 5.0]]), np.zeros((1, 3)), 1.1)  # north out of the square
    assert ap.breached[0] and (0, "geofence breached") in ap.events
    want = "HOLD" if autopilot == "px4" else "RTL"  # GF_ACTION 2 (Hold), FENCE_ACTION 1 (RTL)
    assert Mode(int(ap.mode[0])).name == want
