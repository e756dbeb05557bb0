"""Telemetry logs (bmo3d.mavlink.tlog): what TlogWriter writes, pymavlink replays."""

from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.tlog import TlogWriter


def test_tlog_replays_with_pymavlink(tmp_path):
    from pymavlink import mavutil

    path = tmp_path / "v.tlog"
    w = TlogWriter(path)
    mav = M.MAVLink(None, 1, 1)
    for i in range(3):
        w.write(mav.heartbeat_encode(2, 12, 0, 0, 3).pack(mav), t=1000.0 + i)
    w.close()
    conn = mavutil.mavlink_connection(str(path))
    msgs = [conn.recv_match(blocking=False) for _ in range(4)]
    assert [m.get_type() for m in msgs if m] == ["HEARTBEAT"] * 3
