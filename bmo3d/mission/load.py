"""Loading a mission: a TOML file (or a built-in mission by name) validated into a
:class:`~bmo3d.mission.schema.Mission`, with :func:`bmo3d.core.validate.build`: an unknown key, a wrong
type or a missing field is one :class:`BmoInputError` naming the file and the key. The file is checked
whole first; then ``overrides``, ``key.sub=value`` strings (the CLI's ``--set``), are applied and the
result checked again; values are read as TOML (``0.2``, ``true``, ``[1, 2]``) and otherwise taken as
strings. The field is built once on load to check it (:func:`bmo3d.mission.fields.validate_field`), and
the resources the run would need are checked against this machine (:mod:`bmo3d.core.budget`).
"""

from __future__ import annotations

import contextlib
import copy
import math
import tomllib
from pathlib import Path

from bmo3d.core.budget import check_budget
from bmo3d.core.errors import BmoInputError
from bmo3d.core.validate import MAX_DEPTH, build, check_tree, parse_value
from bmo3d.mission.fields import validate_field
from bmo3d.mission.schema import Mission
from bmo3d.sim.sizing import swarm_arena_bytes

#: The largest mission file read (bytes).
MAX_MISSION_BYTES = 16 * 2**20

#: Cost model of a run on this kind of machine (2 cores), measured at a few thousand robots
#: (docs/scale.md): a lossy or late radio's (N, N) tables (bytes and seconds per robot pair and
#: iteration); an ideal radio's (nothing lost or late) share of UV among everyone (the planner's
#: tiles, seconds per pair) or its neighbour lists (bytes and seconds per link); MuJoCo's physics
#: (seconds per robot and physics step; resident bytes per robot: its broad phase's nbody^2 / 2
#: ints are address space it never touches); what every iteration records per robot (bytes).
PAIR_BYTES, PAIR_S = 70.0, 300e-9
SHARE_PAIR_S = 3e-9
LINK_BYTES, LINK_S = 40.0, 100e-9
ROBOT_BYTES = 100e3
ROBOT_STEP_S = 20e-6
RECORD_BYTES = 100.0
ITERATION_OVERHEAD_S = 1e-4


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """A copy of ``data`` with every ``key.sub=value`` applied (lists indexed as ``faults.0.at_s``)."""
    data = copy.deepcopy(data)
    for item in overrides or []:
        if "=" not in item:
            raise BmoInputError(f"--set {item}: expected key.sub=value")
        key, text = item.split("=", 1)
        parts = key.strip().split(".")
        node = data
        for depth, part in enumerate(parts[:-1]):
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise BmoInputError(f"--set {key}: {'.'.join(parts[: depth + 1])} is not an index of the list")
                node = node[int(part)]
            else:
                node = node.setdefault(part, {})
            if not isinstance(node, (dict, list)):
                raise BmoInputError(f"--set {key}: {'.'.join(parts[: depth + 1])} is not a table")
        last = parts[-1]
        if isinstance(node, list):
            if not last.isdigit() or int(last) >= len(node):
                raise BmoInputError(f"--set {key}: {last} is not an index of the list")
            node[int(last)] = parse_value(text.strip(), f"--set {key}")
        else:
            node[last] = parse_value(text.strip(), f"--set {key}")
    return data


def estimate_resources(mission: Mission) -> dict:
    """What a run of ``mission`` would need, as upper estimates: ``bytes``, ``iteration_s`` and
    ``total_s``, and the mission key that drives each (``bytes_key``, ``time_key``)."""
    v, b, s = mission.vehicles, mission.bmo, mission.sensing
    n = v.count
    physics_s = 0.0 if v.type == "point" else b.sense_time_s + b.move_timeout_s
    iterations = mission.iterations
    if mission.max_time_s is not None:  # an iteration lasts at least 1 (points) or the scan and one check
        per = 1.0 if v.type == "point" else b.sense_time_s + 0.05
        iterations = min(iterations, int(mission.max_time_s / per) + 1)
    sources = getattr(mission.field, "sources", None)  # lamps and Gaussians: the sources an LDR scan sees
    scan = n * s.scan_steps * max(1, len(sources) if isinstance(sources, list) else 1) if s.model == "ldr" else 0
    mujoco = 0.0 if v.type == "point" else ROBOT_BYTES * n + float(swarm_arena_bytes(n))
    radio_bytes, radio_s = _radio_cost(mission)
    memory = {
        "vehicles.count": radio_bytes + mujoco,
        "sensing.scan_steps": 64.0 * scan,
        "iterations": RECORD_BYTES * n * iterations,
    }
    physics_key = "bmo.sense_time_s" if b.sense_time_s > b.move_timeout_s else "bmo.move_timeout_s"
    times = {
        "vehicles.count": ITERATION_OVERHEAD_S + radio_s,
        "sensing.scan_steps": 10e-9 * scan,
        physics_key: ROBOT_STEP_S * n * physics_s / 0.004,
    }
    iteration_s = sum(times.values())
    total_s = iteration_s * iterations
    time_key = max(times, key=lambda k: times[k])
    if total_s > 10 * iteration_s and iterations > 1000:
        time_key = "iterations"
    return {
        "bytes": sum(memory.values()),
        "iteration_s": iteration_s,
        "total_s": total_s,
        "bytes_key": max(memory, key=lambda k: memory[k]),
        "time_key": time_key,
    }


def _radio_cost(mission: Mission) -> tuple[float, float]:
    """(bytes, seconds an iteration) of the radio and the l-mate choice: (N, N) tables when messages
    may be lost or late (``comms.loss``, ``comms.latency``, a ``comms`` fault), else the neighbour
    lists within ``comms.range`` (neighbours by the arena's area; the sphere's surface) or, without a
    range, the planner's share among everyone (O(N) memory, its time O(N^2) at a few ns a pair)."""
    c, n = mission.comms, mission.vehicles.count
    if c.loss > 0 or c.latency > 0 or any(f.type == "comms" for f in mission.faults):
        return PAIR_BYTES * n * n, PAIR_S * n * n
    if c.range is None:
        return LINK_BYTES * n, SHARE_PAIR_S * n * n
    a = mission.arena
    area = 4 * math.pi * a.radius**2 if a.shape == "sphere" else float(a.size[0]) * float(a.size[1])
    links = n * min(n - 1.0, n * math.pi * c.range**2 / max(area, 1e-12) + 1.0)
    return LINK_BYTES * (links + n), LINK_S * (links + n)


def check_resources(mission: Mission) -> None:
    """Refuse a mission that cannot fit this machine (see :func:`bmo3d.core.budget.check_budget`)."""
    e = estimate_resources(mission)
    what = f"{mission.vehicles.count} {mission.vehicles.type} robots for {mission.iterations} iterations"
    check_budget(e["bytes_key"], what, bytes_needed=e["bytes"])
    check_budget(e["time_key"], what, iteration_s=e["iteration_s"], total_s=e["total_s"])


def mission_from_dict(data: dict, where: str = "mission", overrides: list[str] | None = None) -> Mission:
    """Validate a mission table (as read from TOML) into a :class:`Mission`: every key (the field and
    ``[mavlink]`` tables too) of the table as given, then with ``overrides`` applied, the resources
    the run would need, and the field, built once."""
    data = dict(data)
    data.setdefault("source", where)
    check_tree(data, "")  # NaN, inf and absurd magnitudes anywhere, free-form tables included
    mission = build(Mission, data, "")  # the file whole, before any override can hide a bad value
    if overrides:
        data = apply_overrides(data, overrides)
        check_tree(data, "")
        mission = build(Mission, data, "")
    check_resources(mission)
    validate_field(mission)
    return mission


@contextlib.contextmanager
def naming_the_file(mission: Mission):
    """Prefix input errors raised while a loaded mission is set up or run (placement, the field's
    own checks) with its file, as load errors are: ``missions/x.toml: vehicles.count: ...``."""
    try:
        yield
    except BmoInputError as exc:
        msg = str(exc)
        if mission.source and not msg.startswith(f"{mission.source}:"):
            raise BmoInputError(f"{mission.source}: {msg}") from None
        raise


def builtin_missions() -> dict[str, Path]:
    """The missions shipped with bmo3d: name -> path."""
    from bmo3d.core.shipped import shipped_dir

    return {p.stem: p for p in sorted(shipped_dir("missions").glob("*.toml"))}


def resolve_mission_path(name: str | Path) -> Path:
    """A mission file by path, or by the name of a built-in mission (``bflybot_one_lamp``)."""
    path = Path(name)
    if path.exists():
        return path
    known = builtin_missions()
    if str(name) in known:
        return known[str(name)]
    if path.stem in known and path.parent.name in ("", ".", "missions"):
        return known[path.stem]
    raise BmoInputError(f"{name}: no such mission file; built-in missions: {', '.join(sorted(known))}")


def load_mission(path: str | Path, overrides: list[str] | None = None) -> Mission:
    """Load and validate a mission file (or a built-in mission by name); errors name file and key."""
    path = resolve_mission_path(path)
    try:
        if path.stat().st_size > MAX_MISSION_BYTES:
            raise BmoInputError(
                f"{path}: expected a mission file of at most {MAX_MISSION_BYTES // 2**20} MiB, "
                f"got {path.stat().st_size} bytes"
            )
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise BmoInputError(f"{path}: not UTF-8 text (byte {exc.start}): a mission file is TOML, UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise BmoInputError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise BmoInputError(f"{path}: not valid TOML: nested too deeply (at most {MAX_DEPTH} levels)") from None
    except OSError as exc:
        raise BmoInputError(f"{path}: cannot read: {exc.strerror}") from None
    data.setdefault("name", path.stem)
    data["source"] = str(path)
    try:
        return mission_from_dict(data, str(path), overrides)
    except BmoInputError as exc:
        raise BmoInputError(f"{path}: {exc}") from None
