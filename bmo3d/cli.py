"""The ``bmo3d`` command line: ``run | optimize | view | bench | sim | bridge | sweep | report``.

Each area of the package registers its own subcommands through a ``register(subparsers)``
function; this module only assembles them and turns :class:`~bmo3d.errors.BmoInputError` into one
line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from bmo3d.errors import BmoInputError

#: Modules that provide ``register(subparsers)``; each adds its subcommands with ``set_defaults(func=...)``.
COMMAND_MODULES = [
    "bmo3d.commands.optimize",
    "bmo3d.commands.run",
    "bmo3d.commands.bench",
    "bmo3d.viewer.commands",
    "bmo3d.mavlink.commands",
    "bmo3d.sweep.commands",
]


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("bmo3d")
    except PackageNotFoundError:  # a source tree that was never installed
        return "source"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(2, f"{self.prog}: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="bmo3d", description="bmo3d: a 3-D swarm simulator for Butterfly Mating Optimization.",
                     epilog="Start with `bmo3d run` (the paper's single-lamp mission); `bmo3d COMMAND --help` for each.")
    parser.add_argument("--version", action="version", version=f"bmo3d {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name and name.startswith(exc.name):
                continue  # that area is not built yet
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except BmoInputError as exc:
        print(f"bmo3d: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bmo3d: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
