"""A viser server bound where we say, without viser's own banner (bmo3d prints one URL line)."""

from __future__ import annotations

import contextlib
import io

import viser


def make_server(host: str = "127.0.0.1", port: int = 8080, label: str | None = "bmo3d") -> viser.ViserServer:
    """``ViserServer(host, port)``; ``port=0`` picks a free port (see ``get_port()``)."""
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host=host, port=port, label=label, verbose=False)
    server.scene.set_up_direction("+z")
    return server


def stop_server(server: viser.ViserServer) -> None:
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()
