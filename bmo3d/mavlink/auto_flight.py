"""AUTO: one vehicle of a :class:`~bmo3d.mavlink.vehicles.SwarmAutopilot` flying its uploaded mission.

Functions of the autopilot ``ap`` and a vehicle ``i``: :func:`goal` aims at the current item (doing the
items without a position on the way: DO_JUMP, DO_CHANGE_SPEED, DO_SET_HOME), :func:`step` moves on when
an item is reached (its hold time, NAV_LAND's descent), :func:`lead` moves the goals of vehicles with a
DO_CHANGE_SPEED at that speed. World frame ENU metres.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from bmo3d.mavlink import frames
from bmo3d.mavlink._pymavlink import mavlink as R
from bmo3d.mavlink.auto import ACCEPT_M, item_point_w
from bmo3d.mavlink.profiles import Mode

if TYPE_CHECKING:
    from bmo3d.mavlink.vehicles import SwarmAutopilot

#: Mission items flown to their position.
FLY_TO = (R.MAV_CMD_NAV_WAYPOINT, R.MAV_CMD_NAV_LOITER_TIME, R.MAV_CMD_NAV_LOITER_UNLIM, R.MAV_CMD_NAV_LAND)
#: Mission items done without flying anywhere are in :func:`do_item`.


def item_point(ap: SwarmAutopilot, i: int, item) -> np.ndarray:
    return item_point_w(item, ap.home_w[i], ap.pos_w[i], ap.swarm_origin, float(ap.home_geo[i, 2]))


def aim(ap: SwarmAutopilot, i: int, target) -> None:
    """AUTO heads for ``target``: at once, or (after DO_CHANGE_SPEED) behind a goal led there at that speed."""
    ap.auto_target_w[i] = target
    ap.goal_w[i] = target if not math.isfinite(ap.auto_speed[i]) else ap.pos_w[i]


def goal(ap: SwarmAutopilot, i: int) -> None:
    """Aim at the current mission item, doing the items without a position on the way (at most one pass)."""
    items = ap.missions.mission(i)
    ap.item_since[i] = math.inf
    for _ in range(2 * len(items) + 2):  # a loop of DO_JUMPs with nothing to fly between them ends here
        k = ap.missions.current[i]
        if k >= len(items):
            break
        it = items[k]
        cmd = it.command
        if cmd == R.MAV_CMD_NAV_TAKEOFF:
            p = ap.pos_w[i]
            z = item_point(ap, i, it)[2] if ap.profile.flies else ap.ground_z[i]
            aim(ap, i, (p[0], p[1], max(z, ap.ground_z[i] + 1.0)))
            return
        if cmd == R.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            ap.reached.append((i, k))
            ap.missions.current[i] = len(items)
            ap._set_mode(i, Mode.RTL)
            return
        if cmd == R.MAV_CMD_NAV_DELAY:  # hold here for param 1 seconds (a time of day, -1: not modelled)
            aim(ap, i, ap.pos_w[i].copy())
            return
        if cmd in FLY_TO:
            target = item_point(ap, i, it)
            if not ap.profile.flies:
                target[2] = ap.ground_z[i]
            if cmd == R.MAV_CMD_NAV_LAND and ap.profile.flies:  # over the point first, then down
                target[2] = ap.pos_w[i, 2]
            aim(ap, i, target)
            return
        ap.missions.current[i] = do_item(ap, i, k, it)
    aim(ap, i, ap.pos_w[i].copy())  # the end: hold there


def do_item(ap: SwarmAutopilot, i: int, k: int, it) -> int:
    """Do mission item ``k`` (one without a position) of vehicle ``i``; the item to go on with."""
    p1, p2 = it.params[0], it.params[1]
    if it.command == R.MAV_CMD_DO_JUMP:  # to item param 1, param 2 times (-1: for ever), then past it
        done = ap.jumps.get((i, k), 0)
        target, times = int(p1), int(p2)
        if (times < 0 or done < times) and 0 <= target < len(ap.missions.mission(i)):
            ap.jumps[(i, k)] = done + 1
            ap.events.append((i, f"jump {k} -> {target}"))
            return target
    elif it.command == R.MAV_CMD_DO_CHANGE_SPEED:  # param 2 m/s; -2: back to the default; -1 (or less): as is
        if p2 > 0:
            ap.auto_speed[i] = p2
        elif p2 == -2:
            ap.auto_speed[i] = math.nan
    elif it.command == R.MAV_CMD_DO_SET_HOME:  # param 1 = 1: here; else the item's location
        set_home(ap, i, ap.pos_w[i].copy() if p1 == 1 or it.x == it.y == 0 else item_point(ap, i, it))
    return k + 1  # camera, gimbal, servo, condition items: nothing that flies


def set_home(ap: SwarmAutopilot, i: int, p_w: np.ndarray) -> None:
    if not np.isfinite(p_w).all():
        return
    ap.home_w[i] = p_w
    lat, lon, alt = frames.ned_to_geodetic(frames.enu_to_ned(p_w[None]), ap.swarm_origin)
    ap.home_geo[i] = (lat[0], lon[0], alt[0])
    ap.events.append((i, "home set"))


def step(ap: SwarmAutopilot, i: int, now: float) -> None:
    items = ap.missions.mission(i)
    k = ap.missions.current[i]
    if k >= len(items):
        return
    it = items[k]
    d = ap.auto_target_w[i] - ap.pos_w[i]
    if it.command == R.MAV_CMD_NAV_LAND:
        if ap.profile.flies and not ap.rtl_descending[i] and np.linalg.norm(d[:2]) <= ACCEPT_M:
            ap.reached.append((i, k))
            ap.rtl_descending[i] = True  # touchdown disarms (update)
            aim(ap, i, (*ap.auto_target_w[i, :2], ap.ground_z[i] - 0.05))
        return
    if np.linalg.norm(d) > ACCEPT_M:
        return
    if it.command == R.MAV_CMD_NAV_LOITER_UNLIM:
        return
    if not math.isfinite(ap.item_since[i]):
        ap.item_since[i] = now
        ap.reached.append((i, k))
    timed = (R.MAV_CMD_NAV_WAYPOINT, R.MAV_CMD_NAV_LOITER_TIME, R.MAV_CMD_NAV_DELAY)
    hold = it.params[0] if it.command in timed else 0.0
    if now - ap.item_since[i] >= (hold if math.isfinite(hold) and hold > 0 else 0.0):
        ap.missions.current[i] = k + 1
        goal(ap, i)


def lead(ap: SwarmAutopilot, now: float) -> None:
    """Goals of AUTO vehicles with a DO_CHANGE_SPEED move towards their targets at that speed."""
    dt = min(max(now - ap._last_update, 0.0), 0.2)
    lead = (ap.mode == Mode.AUTO) & ap.armed & np.isfinite(ap.auto_speed)
    if not lead.any() or dt == 0.0:
        return
    d = ap.auto_target_w[lead] - ap.goal_w[lead]
    dist = np.linalg.norm(d, axis=1, keepdims=True)
    step = (ap.auto_speed[lead] * dt)[:, None]
    ap.goal_w[lead] += d * np.minimum(1.0, step / np.maximum(dist, 1e-9))
