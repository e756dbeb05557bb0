"""One MAVLink 2 peer over UDP: a non-blocking socket, a packer/parser, optional signing and ``.tlog``.

Both sides use it: each simulated vehicle owns one :class:`Link`, and the bridge owns one per vehicle.
A datagram is parsed on its own (UDP keeps frames whole), so a malformed or truncated packet is
counted and dropped without disturbing the next one. A link that follows its peer follows one identity
(system and component id, and a valid signature when signing is on), never whoever wrote last.
"""

from __future__ import annotations

import errno
import hashlib
import socket
import time
from dataclasses import dataclass
from pathlib import Path

from bmo3d.core.errors import BmoInputError
from bmo3d.mavlink._pymavlink import mavlink
from bmo3d.mavlink.tlog import TlogWriter

#: Seconds from the Unix epoch to the MAVLink signing epoch (1 January 2015).
_SIGNING_EPOCH = 1420070400


def load_signing_key(path: str | Path) -> bytes:
    """A 32-byte signing key from a file: 64 hex characters, 32 raw bytes, or a passphrase (SHA-256)."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise BmoInputError(f"--signing-key {path}: cannot read ({exc.strerror})") from None
    text = raw.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    if len(raw) == 32:
        return raw
    if not text:
        raise BmoInputError(f"--signing-key {path}: the file is empty")
    return hashlib.sha256(text).digest()


def setup_signing(mav, key: bytes | None, link_id: int = 0, allow_unsigned: bool = False) -> None:
    """Sign everything ``mav`` sends with ``key`` and reject unsigned frames it receives (unless allowed)."""
    if key is None:
        mav.signing.secret_key = None
        mav.signing.sign_outgoing = False
        return
    if len(key) != 32:
        raise BmoInputError("signing key: must be 32 bytes")
    mav.signing.secret_key = bytes(key)
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id & 0xFF
    mav.signing.timestamp = int((time.time() - _SIGNING_EPOCH) * 1e5)
    mav.signing.allow_unsigned_callback = (lambda _mav, _msgid: True) if allow_unsigned else None


@dataclass(frozen=True)
class Endpoint:
    """Where a link lives: ``udpin`` binds ``host:port`` and answers whoever writes; ``udpout`` sends to it."""

    mode: str  # "udpin" | "udpout"
    host: str
    port: int

    @classmethod
    def parse(cls, text: str) -> Endpoint:
        s = text.strip()
        for prefix in ("udpin://", "udpout://", "udpin:", "udpout:", "udp://", "udp:"):
            if s.startswith(prefix):
                mode = prefix.rstrip(":/")
                rest = s[len(prefix) :]
                break
        else:
            raise BmoInputError(f"--vehicles {text!r}: expected udpin:HOST:PORT or udpout:HOST:PORT")
        host, _, port = rest.rpartition(":")
        try:
            port_n = int(port)
        except ValueError:
            raise BmoInputError(f"--vehicles {text!r}: the port must be a number") from None
        if not 0 < port_n < 65536:
            raise BmoInputError(f"--vehicles {text!r}: the port must be 1-65535")
        # No host means this machine only; listening on every interface must be asked for (0.0.0.0).
        return cls("udpout" if mode == "udpout" else "udpin", host or "127.0.0.1", port_n)

    def __str__(self) -> str:
        return f"{self.mode}:{self.host}:{self.port}"


class Link:
    """A MAVLink 2 UDP peer. ``send(msg)`` packs (and signs) and writes; ``receive()`` drains the socket.

    Args:
        sock: a bound, non-blocking UDP socket.
        system_id, component_id: who this side is.
        remote: where to send; ``None`` until the peer writes.
        tlog: optional writer that gets every frame, both directions.
        follow_sender: send to the address the peer last wrote from (only frames that pass the checks).
        peer_system, peer_component: the peer's ids. Unknown (``None``) ones are learnt from the first
            frame that passes (the first HEARTBEAT when the system is unknown), then required.
    """

    def __init__(
        self,
        sock: socket.socket,
        system_id: int,
        component_id: int,
        remote=None,
        tlog: TlogWriter | None = None,
        follow_sender: bool = True,
        peer_system: int | None = None,
        peer_component: int | None = None,
    ):
        self.sock = sock
        self.mav = mavlink.MAVLink(self, srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True
        self.remote = remote
        self.follow_sender = follow_sender
        self.peer_system, self.peer_component = peer_system, peer_component
        self.tlog = tlog
        self.bad_packets = 0
        self.sent = 0
        self.received = 0
        self.refused_senders = 0  # decodable frames from someone else: not followed

    @classmethod
    def open(cls, endpoint: Endpoint, system_id: int, component_id: int, tlog=None) -> Link:
        """A link at ``endpoint``; ``udpin`` binds the port exclusively and follows the vehicle (component 1)."""
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        if endpoint.mode == "udpin":
            # No SO_REUSEADDR/SO_REUSEPORT: a second process on this port must fail, not share the traffic.
            try:
                sock.bind((endpoint.host, endpoint.port))
            except OSError as exc:
                sock.close()
                if exc.errno == errno.EADDRINUSE:
                    raise BmoInputError(
                        f"{endpoint}: UDP port {endpoint.port} is already in use by another "
                        "program (a bridge, simulator or ground station)"
                    ) from None
                raise BmoInputError(f"{endpoint}: cannot listen there ({exc.strerror})") from None
            remote, follow, peer_comp = None, True, mavlink.MAV_COMP_ID_AUTOPILOT1
        else:
            # A vehicle on this machine is answered on loopback only; a remote one on any interface.
            local = endpoint.host.startswith("127.") or endpoint.host == "localhost"
            sock.bind(("127.0.0.1" if local else "0.0.0.0", 0))
            remote, follow, peer_comp = (endpoint.host, endpoint.port), False, None
        sock.setblocking(False)
        return cls(
            sock, system_id, component_id, remote=remote, tlog=tlog, follow_sender=follow, peer_component=peer_comp
        )

    def trusted(self, msg) -> bool:
        """Whether ``msg`` comes from this link's peer (learning the peer's ids from its first frame)."""
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        if src == 0 or comp == 0:  # 0 is "everyone", never a sender
            return False
        if self.mav.signing.secret_key is not None and not msg.get_signed():
            return False
        if self.peer_component is not None and comp != self.peer_component:
            return False
        if self.peer_system is None:
            if msg.get_type() != "HEARTBEAT":
                return False
            self.peer_system = src
        elif src != self.peer_system:
            return False
        self.peer_component = comp
        return True

    # pymavlink calls write() from MAVLink.send
    def write(self, frame: bytes) -> None:
        if self.tlog is not None:
            self.tlog.write(frame)
        if self.remote is None:
            return
        try:
            self.sock.sendto(frame, self.remote)
            self.sent += 1
        except OSError:  # nobody listening yet (ECONNREFUSED) or buffer full: UDP drops, so do we
            pass

    def send(self, msg) -> None:
        self.mav.send(msg)

    def receive(self, max_datagrams: int = 256) -> list:
        """Every well-formed message waiting on the socket; malformed packets are counted and dropped."""
        out = []
        for _ in range(max_datagrams):
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ICMP port unreachable reported on the next call
                continue
            msgs = self._decode(data)
            if self.follow_sender:
                for m in msgs:
                    if self.trusted(m):
                        self.remote = addr
                    else:
                        self.refused_senders += 1
            out.extend(msgs)
        return out

    def _decode(self, data: bytes) -> list:
        mav = self.mav
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = mavlink.HEADER_LEN_V1 + 2
        msgs = []
        try:
            m = mav.parse_char(data)
            while m is not None:
                if m.get_type() == "BAD_DATA":
                    self.bad_packets += 1
                else:
                    msgs.append(m)
                    if self.tlog is not None:
                        self.tlog.write(m.get_msgbuf())
                m = mav.parse_char(b"")
        except Exception:  # anything pymavlink raises on garbage: drop the rest of the datagram
            self.bad_packets += 1
        self.received += len(msgs)
        return msgs

    def close(self) -> None:
        self.sock.close()
        if self.tlog is not None:
            self.tlog.close()
