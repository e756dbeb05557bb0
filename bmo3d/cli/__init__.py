"""The ``bmo3d`` command line: :mod:`~bmo3d.cli.app` assembles every command's ``register(subparsers)``."""

from bmo3d.cli.app import main

__all__ = ["main"]
