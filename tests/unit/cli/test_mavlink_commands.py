"""``bmo3d sim`` and ``bmo3d bridge`` on bad input: exit status 2, one line on stderr, no traceback.

Every case here is refused before a port is bound or a vehicle is waited for, so the file is fast.
"""

from __future__ import annotations

import pytest

from bmo3d.cli.app import build_parser, main

SIM = ["sim", "bflybot_one_lamp", "--mavlink"]
BRIDGE = ["bridge", "bflybot_one_lamp", "--dry-run"]


def _run(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def _refused(argv, capsys, *named):
    argv = list(argv)
    # should a case be accepted after all, let it end soon instead of serving or waiting for vehicles
    if argv[0] == "sim" and not any(a.startswith("--duration") for a in argv):
        argv.append("--duration=0.5")
    if argv[0] == "bridge":
        argv += ["--set", "mavlink.connect_timeout_s=0.5"]
    rc, out, err = _run(argv, capsys)
    assert rc == 2, (argv, rc, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, (argv, err)
    assert "Traceback" not in err
    for word in named:
        assert word in lines[0], (argv, lines[0])
    return lines[0]


@pytest.mark.parametrize("value", ["-1", "0", "-0", "nan", "inf", "-inf", "1e400", "abc", ""])
def test_sim_duration_must_be_a_positive_number(value, capsys):
    _refused(SIM + [f"--duration={value}"], capsys, "--duration", "> 0")


@pytest.mark.parametrize("command", [SIM, BRIDGE])
@pytest.mark.parametrize("value", ["80", "1023", "0", "-1", "65536", "99999", "1.5", "nan", "inf", "x"])
def test_base_port_must_be_an_unprivileged_port(command, value, capsys):
    _refused(command + [f"--base-port={value}"], capsys, "--base-port")


@pytest.mark.parametrize("command", [SIM, BRIDGE])
def test_base_port_leaves_room_for_every_vehicle(command, capsys):
    # bflybot_one_lamp has 4 vehicles: 65534..65537 do not all exist
    line = _refused(command + ["--base-port", "65534"], capsys, "--base-port 65534")
    assert "65537" in line


@pytest.mark.parametrize("value", ["0", "-1", "1.5", "nan", "inf", "1e9", "two"])
def test_bridge_iterations_must_be_at_least_one(value, capsys):
    _refused(BRIDGE + [f"--iterations={value}"], capsys, "--iterations")


@pytest.mark.parametrize(
    "command",
    [
        ["sim", "satellites_earthquake", "--mavlink"],
        ["bridge", "satellites_earthquake", "--dry-run"],
        ["bridge", "ship_detection"],
        ["sim", "sphere_north_pole", "--mavlink"],
    ],
)
def test_a_mission_without_mavlink_vehicles_is_refused(command, capsys):
    # the bridge used to raise KeyError: 'point' in make_bridge
    _refused(command, capsys, "vehicles.type", "'point'", "no MAVLink vehicle")


@pytest.mark.parametrize(
    "vehicles, named",
    [
        ("", "--vehicles"),
        (",", "--vehicles"),
        ("tcp:127.0.0.1:5760", "--vehicles"),
        ("udpin:127.0.0.1:0", "--vehicles"),
        ("udpin:127.0.0.1:70000", "--vehicles"),
        ("udpin:127.0.0.1:port", "--vehicles"),
        ("udpin:127.0.0.1:47500,udpin::47500", "twice"),
        ("udpout:nosuchhost.invalid:14540", "nosuchhost.invalid"),
    ],
)
def test_bad_vehicle_endpoints_are_refused_before_binding(vehicles, named, capsys):
    # an empty --vehicles used to fall back to the default ports silently; an unknown host to 30 s of silence
    _refused(BRIDGE + [f"--vehicles={vehicles}"], capsys, named)


@pytest.mark.parametrize("command", [SIM, BRIDGE])
@pytest.mark.parametrize("origin", ["[90,0,0]", "[-90,10,0]", "[45,0,3e6]", "[0,0,1e9]", "[0,0,-1e12]"])
def test_an_origin_where_the_arena_leaves_the_globe_is_refused(command, origin, capsys):
    # the simulator used to die in struct.pack (GLOBAL_POSITION_INT) at the first telemetry; near a pole
    # or across the antimeridian the WGS-84 tangent plane stays on the globe (tests/test_geodesy.py)
    _refused(command + ["--set", f"mavlink.origin={origin}"], capsys, "mavlink.origin")


def test_sim_needs_mavlink(capsys):
    _refused(["sim", "bflybot_one_lamp"], capsys, "--mavlink")


def test_sim_fence_parameters_of_the_other_autopilot_are_refused(capsys):
    _refused(SIM + ["--set", "mavlink.vehicle_fence.FENCE_ENABLE=1"], capsys, "mavlink.vehicle_fence.FENCE_ENABLE")


@pytest.mark.parametrize("command", [SIM, BRIDGE])
def test_unreadable_signing_key_and_missing_mission(command, tmp_path, capsys):
    _refused(command + ["--signing-key", str(tmp_path)], capsys, "--signing-key")
    empty = tmp_path / "empty.key"
    empty.write_bytes(b"")
    _refused(command + ["--signing-key", str(empty)], capsys, "--signing-key", "empty")
    _refused([command[0], str(tmp_path / "nope.toml")] + command[2:], capsys, "nope.toml")


def test_good_flags_still_parse():
    args = build_parser().parse_args(SIM + ["--duration", "0.5", "--base-port", "20000"])
    assert args.duration == 0.5 and args.base_port == 20000
    args = build_parser().parse_args(BRIDGE + ["--iterations", "3", "--base-port", "1024"])
    assert args.iterations == 3 and args.base_port == 1024
    args = build_parser().parse_args(BRIDGE)
    assert args.iterations is None and args.base_port == 14540 and args.vehicles is None
