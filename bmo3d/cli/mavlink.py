"""``bmo3d sim MISSION --mavlink`` and ``bmo3d bridge MISSION``: the two ends of the MAVLink layer."""

from __future__ import annotations

import json
import signal
import socket
import sys
import threading

from bmo3d.core.args import add_mission_args, mission_overrides, number_arg
from bmo3d.core.errors import BmoInputError


def _mission(args):
    from bmo3d.mission.load import load_mission

    return load_mission(args.mission, overrides=mission_overrides(args))


def _mavlink_mission(args):
    """The mission, refused in one line when its vehicles have no MAVLink counterpart."""
    from bmo3d.sim.kinds import MAVLINK_KINDS

    mission = _mission(args)
    if mission.vehicles.type not in MAVLINK_KINDS:
        raise BmoInputError(
            f"vehicles.type: {mission.vehicles.type!r} has no MAVLink vehicle "
            f"(expected one of {', '.join(MAVLINK_KINDS)})"
        )
    return mission


def _check_hosts(endpoints) -> None:
    """Refuse up front a ``udpout`` host name that does not resolve (else: 30 s of silence, then an error)."""
    for ep in endpoints:
        if ep.mode != "udpout":
            continue
        try:
            socket.getaddrinfo(ep.host, ep.port, socket.AF_INET, socket.SOCK_DGRAM)
        except (OSError, UnicodeError) as exc:
            reason = getattr(exc, "strerror", None) or str(exc)
            raise BmoInputError(f"--vehicles {ep}: cannot resolve the host {ep.host!r} ({reason})") from None


#: MAVLink carries altitudes in millimetres in an int32: about +-2147 km.
_MAX_ALT_M = 2.0e6


def _check_origin(mission, cfg) -> None:
    """Refuse an origin at which the arena leaves the globe (the simulated vehicles' positions would
    be latitudes past a pole, or numbers MAVLink's int32 fields cannot carry)."""
    import numpy as np

    from bmo3d.mavlink import frames

    a = mission.arena
    lo = np.asarray(a.origin, dtype=float)
    hi = lo + np.asarray(a.size, dtype=float)
    top = float(getattr(a, "ceiling", 0.0) or 0.0)
    corners_enu = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (0.0, top)])
    with np.errstate(all="ignore"):
        lat, lon, alt = frames.ned_to_geodetic(frames.enu_to_ned(corners_enu), cfg.origin)
    if not (np.isfinite(lat).all() and np.abs(lat).max() < 90 and np.isfinite(lon).all() and np.abs(lon).max() <= 180):
        worst = lambda v: float(v.flat[np.nanargmax(np.abs(v))]) if np.isfinite(v).any() else float("nan")  # noqa: E731
        raise BmoInputError(
            f"mavlink.origin: {cfg.origin}: the arena placed there reaches latitude {worst(lat):.6g} "
            f"and longitude {worst(lon):.6g}; the vehicles need every point of it within latitude "
            "-90..90 and longitude -180..180"
        )
    if not np.abs(alt).max() <= _MAX_ALT_M:
        raise BmoInputError(
            f"mavlink.origin: altitude {cfg.origin[2]} m: the arena would reach {np.abs(alt).max():.6g} m; "
            f"MAVLink carries at most {_MAX_ALT_M:.0f} m"
        )


def _key(args):
    from bmo3d.mavlink.link import load_signing_key

    return load_signing_key(args.signing_key) if args.signing_key else None


def _sigterm_as_interrupt():
    """SIGTERM stops the bridge as Ctrl-C does (it lands or holds its vehicles on KeyboardInterrupt)."""

    def handler(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, handler)


def _stop_on_signals() -> threading.Event:
    """An event set by SIGTERM or SIGINT: the simulator's loop checks it between turns, so a signal
    never lands inside a physics step, a numba compile or a lock."""
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda signum, frame: stop.set())
    return stop


def cmd_sim(args) -> int:
    if not args.mavlink:
        raise BmoInputError("bmo3d sim: pass --mavlink (bmo3d run runs a mission without MAVLink)")
    from bmo3d.mavlink.backend import WorldBackend
    from bmo3d.mavlink.emulator import Emulator, EmulatorCfg, check_ports
    from bmo3d.mavlink.flight import mission_field, mission_world
    from bmo3d.mavlink.profiles import Profile
    from bmo3d.mavlink.vehicles import param_owner

    mission = _mavlink_mission(args)
    cfg = mission.mavlink
    check_ports(args.base_port, mission.vehicles.count)
    _check_origin(mission, cfg)
    autopilot = args.autopilot or cfg.autopilot
    loss = Profile(autopilot, mission.vehicles.type).offboard_loss_param
    params = {} if loss is None else {loss: cfg.offboard_loss_s}
    for name, value in cfg.vehicle_fence.items():
        owner = param_owner(name)
        if owner != autopilot:
            raise BmoInputError(f"mavlink.vehicle_fence.{name}: a {owner} parameter, but the vehicles run {autopilot}")
        params[name] = value
    from bmo3d.sim.build import warm_up

    warm_up(mission.vehicles.type)  # no first-step compile stalls once heartbeats flow
    world = mission_world(mission)
    em = Emulator(
        WorldBackend(world),
        EmulatorCfg(
            autopilot=autopilot,
            base_port=args.base_port,
            origin=tuple(cfg.origin),
            signing_key=_key(args),
            params=params,
            seed=mission.seed,
            gcs_system_id=cfg.gcs_system_id,
        ),
        field=mission_field(mission),
    )
    print(
        f"bmo3d sim: {world.n} {world.kind} vehicles as {em.cfg.autopilot} systems 1..{world.n}, sending to "
        f"127.0.0.1:{args.base_port}..{args.base_port + world.n - 1}",
        file=sys.stderr,
        flush=True,
    )
    stop = _stop_on_signals()
    try:
        em.run(duration=args.duration, stop=stop)
    finally:
        em.close()
    return 0


def cmd_bridge(args) -> int:
    from bmo3d.mavlink.bridge import BridgeCfg, parse_endpoints
    from bmo3d.mavlink.emulator import check_ports
    from bmo3d.mavlink.flight import fly, make_bridge, mission_field
    from bmo3d.mavlink.link import Endpoint

    mission = _mavlink_mission(args)
    cfg = mission.mavlink
    _check_origin(mission, cfg)
    if args.vehicles is not None:  # given, even empty: never fall back to the default ports silently
        endpoints = parse_endpoints(args.vehicles)
        _check_hosts(endpoints)
    else:
        check_ports(args.base_port, mission.vehicles.count)
        endpoints = [Endpoint("udpin", "127.0.0.1", args.base_port + i) for i in range(mission.vehicles.count)]
    opts = BridgeCfg(
        autopilot=args.autopilot or cfg.autopilot,
        arm=args.arm,
        dry_run=args.dry_run,
        log_dir=args.log,
        signing_key=_key(args),
    )
    from bmo3d.mavlink.bridge import ConnectTimeout

    field = mission_field(mission)
    bridge = make_bridge(mission, endpoints, opts, field=field)
    bridge.say = lambda text: print(f"bmo3d bridge: {text}", file=sys.stderr, flush=True)
    _sigterm_as_interrupt()

    def progress(it, b):
        if not args.json:
            print(f"iteration {it + 1}: {len(b.active())} vehicles", file=sys.stderr, flush=True)

    try:
        out = fly(bridge, args.iterations or mission.iterations, progress)
    except ConnectTimeout as exc:
        print(f"bmo3d bridge: {exc}", file=sys.stderr, flush=True)
        return 1
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(
            f"{out['mission']}: {out['status']}, {out['iterations']} iterations in {out['elapsed_s']} s, "
            f"{out['detected']}/{len(out['sources'])} sources detected"
        )
        for s in out["sources"]:
            print(f"  source {s['position']}: {s['robots_within']} robots within, first at {s['first_detection_s']} s")
    return 0 if out["status"] == "ok" else 1


def _common(p):
    add_mission_args(p)
    p.add_argument(
        "--autopilot",
        choices=("px4", "ardupilot"),
        default=None,
        help="autopilot personality (default: mission mavlink.autopilot, else px4)",
    )
    p.add_argument(
        "--base-port",
        type=number_arg(ge=1024, le=65535, integer=True),
        default=14540,
        help="vehicle i uses UDP port P+i (default 14540; P+count-1 at most 65534)",
    )
    p.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key (64 hex chars or a passphrase)")


def register(subparsers) -> None:
    p = subparsers.add_parser("sim", help="run a mission's vehicles in MuJoCo as MAVLink systems")
    _common(p)
    p.add_argument("--mavlink", action="store_true", help="serve every vehicle over MAVLink 2 (UDP)")
    p.add_argument("--duration", type=number_arg(gt=0), default=None, help="stop after this many seconds (> 0)")
    p.set_defaults(func=cmd_sim)

    p = subparsers.add_parser("bridge", help="fly a mission's BMO planner on vehicles over MAVLink")
    _common(p)
    p.add_argument(
        "--vehicles",
        metavar="ENDPOINT[,ENDPOINT...]",
        help="udpin:HOST:PORT or udpout:HOST:PORT per vehicle (default udpin:127.0.0.1:P+i)",
    )
    p.add_argument("--arm", action="store_true", help="arm the vehicles (never without this flag)")
    p.add_argument(
        "--dry-run", action="store_true", help="listen and plan, send no setpoints and no commands that move"
    )
    p.add_argument("--log", metavar="DIR", help="write a .tlog per vehicle (both directions) here")
    p.add_argument(
        "--iterations",
        type=number_arg(ge=1, integer=True),
        default=None,
        help="BMO iterations, >= 1 (default: the mission's)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_bridge)
