"""Free loopback UDP ports for the MAVLink tests: binds are exclusive, and other runs share the machine."""

import socket


def free_udp_base(counter: list, n: int = 1, stride: int = 10) -> int:
    """A base port with ``n`` consecutive free UDP ports on 127.0.0.1, advancing ``counter[0]`` by ``stride``."""
    while True:
        counter[0] += stride
        socks = []
        try:
            for k in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", counter[0] + k))
            return counter[0]
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
