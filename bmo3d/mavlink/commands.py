"""``bmo3d sim MISSION --mavlink`` and ``bmo3d bridge MISSION``: the two ends of the MAVLink layer."""

from __future__ import annotations

import json
import signal
import sys

from bmo3d.errors import BmoInputError


def _mission(args):
    from bmo3d.mission import load_mission

    return load_mission(args.mission, overrides=args.set)


def _key(args):
    from bmo3d.mavlink.link import load_signing_key

    return load_signing_key(args.signing_key) if args.signing_key else None


def _sigterm_as_interrupt():
    def handler(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, handler)


def cmd_sim(args) -> int:
    if not args.mavlink:
        raise BmoInputError("bmo3d sim: pass --mavlink (bmo3d run runs a mission without MAVLink)")
    from bmo3d.mavlink.backend import WorldBackend
    from bmo3d.mavlink.emulator import Emulator, EmulatorConfig, check_ports
    from bmo3d.mavlink.flight import mission_field, mission_world
    from bmo3d.mavlink.settings import mavlink_settings

    mission = _mission(args)
    cfg = mavlink_settings(mission)
    check_ports(args.base_port, mission.vehicles.count)
    if mission.vehicles.type not in ("quadrotor", "waterbot", "bflybot"):
        raise BmoInputError(f"vehicles.type: {mission.vehicles.type!r} has no MAVLink vehicle")
    autopilot = args.autopilot or cfg.autopilot
    params = {"COM_OF_LOSS_T": cfg.offboard_loss_s} if autopilot == "px4" else {}
    for name, value in cfg.vehicle_fence.items():
        owner = "px4" if name.startswith("GF_") else "ardupilot"
        if owner != autopilot:
            raise BmoInputError(f"mavlink.vehicle_fence.{name}: a {owner} parameter, but the vehicles run {autopilot}")
        params[name] = value
    world = mission_world(mission)
    em = Emulator(WorldBackend(world), EmulatorConfig(
        autopilot=autopilot, base_port=args.base_port, origin=tuple(cfg.origin), signing_key=_key(args),
        params=params, seed=mission.seed, gcs_system_id=cfg.gcs_system_id), field=mission_field(mission))
    print(f"bmo3d sim: {world.n} {world.kind} vehicles as {em.cfg.autopilot} systems 1..{world.n}, sending to "
          f"127.0.0.1:{args.base_port}..{args.base_port + world.n - 1}", file=sys.stderr, flush=True)
    _sigterm_as_interrupt()
    try:
        em.run(duration=args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        em.close()
    return 0


def cmd_bridge(args) -> int:
    from bmo3d.mavlink.bridge import BridgeOptions, parse_endpoints
    from bmo3d.mavlink.flight import fly, make_bridge, mission_field
    from bmo3d.mavlink.link import Endpoint
    from bmo3d.mavlink.settings import mavlink_settings

    mission = _mission(args)
    cfg = mavlink_settings(mission)
    if args.vehicles:
        endpoints = parse_endpoints(args.vehicles)
    else:
        endpoints = [Endpoint("udpin", "127.0.0.1", args.base_port + i) for i in range(mission.vehicles.count)]
    if args.iterations is not None and args.iterations < 1:
        raise BmoInputError(f"--iterations {args.iterations}: expected an integer >= 1")
    opts = BridgeOptions(autopilot=args.autopilot or cfg.autopilot, arm=args.arm, dry_run=args.dry_run,
                         log_dir=args.log, signing_key=_key(args))
    field = mission_field(mission)
    bridge = make_bridge(mission, endpoints, opts, field=field)
    _sigterm_as_interrupt()

    def progress(it, b):
        if not args.json:
            print(f"iteration {it + 1}: {len(b.active())} vehicles", file=sys.stderr, flush=True)

    out = fly(bridge, args.iterations or mission.iterations, progress)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{out['mission']}: {out['status']}, {out['iterations']} iterations in {out['elapsed_s']} s, "
              f"{out['detected']}/{len(out['sources'])} sources detected")
        for s in out["sources"]:
            print(f"  source {s['position']}: {s['robots_within']} robots within, first at {s['first_detection_s']} s")
    return 0 if out["status"] == "ok" else 1


def _common(p):
    p.add_argument("mission", help="mission file or built-in mission name")
    p.add_argument("--autopilot", choices=("px4", "ardupilot"), default=None,
                   help="autopilot personality (default: mission mavlink.autopilot, else px4)")
    p.add_argument("--base-port", type=int, default=14540, help="vehicle i uses UDP port P+i (default 14540)")
    p.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key (64 hex chars or a passphrase)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a mission key")


def register(subparsers) -> None:
    p = subparsers.add_parser("sim", help="run a mission's vehicles in MuJoCo as MAVLink systems")
    _common(p)
    p.add_argument("--mavlink", action="store_true", help="serve every vehicle over MAVLink 2 (UDP)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.set_defaults(func=cmd_sim)

    p = subparsers.add_parser("bridge", help="fly a mission's BMO planner on vehicles over MAVLink")
    _common(p)
    p.add_argument("--vehicles", metavar="ENDPOINT[,ENDPOINT...]",
                   help="udpin:HOST:PORT or udpout:HOST:PORT per vehicle (default udpin:127.0.0.1:P+i)")
    p.add_argument("--arm", action="store_true", help="arm the vehicles (never without this flag)")
    p.add_argument("--dry-run", action="store_true", help="listen and plan, send no setpoints and no commands that move")
    p.add_argument("--log", metavar="DIR", help="write a .tlog per vehicle (both directions) here")
    p.add_argument("--iterations", type=int, default=None, help="BMO iterations (default: the mission's)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_bridge)
