"""What the bridge knows of the vehicles it flies: one :class:`Vehicle` per link, the endpoints it listens on,
and the errors it stops with. No planning and no sequence here (:mod:`bmo3d.mavlink.bridge`,
:mod:`bmo3d.mavlink.sequence`)."""

from __future__ import annotations

import math

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.mavlink.link import Endpoint, Link


class BridgeError(RuntimeError):
    """The vehicles did not do what the bridge needed (no heartbeat, refused a mode, ...)."""


class ConnectTimeout(BridgeError):
    """No vehicle (or not every vehicle) answered within the connect timeout: nothing was flown."""


#: How often the bridge says what it is still waiting for (s).
WAIT_REPORT_S = 5.0


def span(endpoints) -> str:
    """``udpin:127.0.0.1:14540..14542`` for consecutive ports of one host and mode, else a list."""
    eps = list(endpoints)
    if len(eps) > 1 and len({(e.mode, e.host) for e in eps}) == 1:
        ports = [e.port for e in eps]
        if ports == list(range(ports[0], ports[0] + len(ports))):
            return f"{eps[0].mode}:{eps[0].host}:{ports[0]}..{ports[-1]}"
    return ", ".join(str(e) for e in eps)


class Vehicle:
    """What the bridge knows of one vehicle (index ``k`` in the swarm)."""

    def __init__(self, k: int, link: Link, endpoint: Endpoint):
        self.k, self.link, self.endpoint = k, link, endpoint
        self.sysid: int | None = None
        self.mav_type: int | None = None
        self.last_hb = -math.inf
        self.custom_mode = 0
        self.armed = False
        self.local_ned: np.ndarray | None = None  # (3,) latest LOCAL_POSITION_NED
        self.origin: tuple[float, float, float] | None = None  # (lat, lon, alt) GPS_GLOBAL_ORIGIN
        self.fit = math.nan
        self.fit_time = -math.inf
        self.landed_state = 0
        self.acks: dict[int, int] = {}
        self.lost = False
        self.retired = False  # came back after being lost: told to hold/return, no longer planned
        self.excluded: str | None = None  # why the bridge stopped planning for it (junk position, ...)
        self.setpoints_sent = 0
        self.setpoints_outside = 0  # setpoints sent outside the fence (only the documented pre-arm ones)

    @property
    def system(self) -> int:
        """Its MAVLink system id (known once its first heartbeat came)."""
        if self.sysid is None:
            raise BridgeError(f"{self.endpoint}: no heartbeat yet")
        return self.sysid


def fmt(values) -> str:
    return "(" + ", ".join(f"{float(x):.6g}" for x in values) + ")"


def parse_endpoints(text: str) -> list[Endpoint]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise BmoInputError("--vehicles: expected ENDPOINT[,ENDPOINT...]")
    endpoints = [Endpoint.parse(s) for s in items]
    seen = {}
    for text_, ep in zip(items, endpoints, strict=True):
        if str(ep) in seen:
            raise BmoInputError(f"--vehicles: {text_} is given twice (as {seen[str(ep)]}); one endpoint per vehicle")
        seen[str(ep)] = text_
    return endpoints
