"""The ``bmo3d`` command line: ``run | optimize | view | bench | sim | bridge | sweep | report``.

Each area of the package registers its own subcommands through a ``register(subparsers)``
function; this module only assembles them and turns :class:`~bmo3d.core.errors.BmoInputError` into one
line on stderr and exit status 2. It also adds ``--allow-large`` to every command that runs a
mission or the optimizer: without it a run estimated not to fit this machine is refused (see
:func:`bmo3d.core.budget.check_budget`).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys

import bmo3d
from bmo3d.core import budget
from bmo3d.core.errors import BmoInputError

#: Modules that provide ``register(subparsers)``; each adds its subcommands with ``set_defaults(func=...)``.
COMMAND_MODULES = [
    "bmo3d.cli.optimize",
    "bmo3d.cli.run",
    "bmo3d.cli.bench",
    "bmo3d.cli.view",
    "bmo3d.cli.mavlink",
    "bmo3d.cli.sweep",
]

#: Commands that run missions or the optimizer: they take ``--allow-large``.
LARGE_COMMANDS = ("run", "optimize", "view", "sim", "bridge", "sweep")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(2, f"{self.prog}: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="bmo3d",
        description="bmo3d: a 3-D swarm simulator for Butterfly Mating Optimization.",
        epilog="Start with `bmo3d run` (the paper's single-lamp mission); `bmo3d COMMAND --help` for each.",
    )
    parser.add_argument("--version", action="version", version=f"bmo3d {bmo3d.__version__}")
    _add_verbosity(parser, top=True)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    for p in sub.choices.values():
        _add_verbosity(p, top=False)
    for name in LARGE_COMMANDS:
        if name in sub.choices:
            sub.choices[name].add_argument(
                "--allow-large",
                action="store_true",
                help="run even when the estimated memory or time does not fit this machine",
            )
    return parser


def _add_verbosity(p: argparse.ArgumentParser, top: bool) -> None:
    """``-v`` (repeatable) and ``-q``, before or after the command (a command's own default must not
    reset what was given before it, hence SUPPRESS there)."""
    keep = {} if top else {"default": argparse.SUPPRESS}
    p.add_argument("-v", "--verbose", action="count", help="say more on stderr: -v what happens, -vv debugging", **keep)
    p.add_argument("-q", "--quiet", action="store_true", help="only errors on stderr (no progress bar)", **keep)


def configure_logging(verbose: int = 0, quiet: bool = False) -> None:
    """bmo3d's log on stderr (``bmo3d: message``): warnings by default, info with ``-v``, debug with
    ``-vv``, errors only with ``-q``. Libraries' own loggers keep their levels."""
    level = (
        logging.ERROR if quiet else (logging.WARNING, logging.INFO)[min(verbose, 1)] if verbose < 2 else logging.DEBUG
    )
    log = logging.getLogger("bmo3d")
    log.setLevel(level)
    if not any(getattr(h, "_bmo3d", False) for h in log.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("bmo3d: %(message)s"))
        handler._bmo3d = True  # type: ignore[attr-defined]
        log.addHandler(handler)
    log.propagate = False


def one_line(message: object) -> str:
    """``message`` on a single line (library messages, MuJoCo's, may hold newlines)."""
    return " ".join(str(message).split())


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    configure_logging(int(getattr(args, "verbose", 0) or 0), bool(getattr(args, "quiet", False)))
    allow = bool(getattr(args, "allow_large", False))
    saved = budget.ALLOW_LARGE, os.environ.get("BMO3D_ALLOW_LARGE")
    budget.ALLOW_LARGE = allow
    if allow:  # worker processes (sweeps) read the environment
        os.environ["BMO3D_ALLOW_LARGE"] = "1"
    try:
        return int(args.func(args) or 0)
    except BmoInputError as exc:
        print(f"bmo3d: {one_line(exc)}", file=sys.stderr)
        return 2
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError, FileExistsError) as exc:
        # a path given on the command line (an output file, a folder) that cannot be used
        where = exc.filename if exc.filename is not None else "file"
        print(f"bmo3d: {where}: {one_line(exc.strerror or exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (| head): nothing more to say
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 141
    except KeyboardInterrupt:
        print("bmo3d: interrupted", file=sys.stderr)
        return 130
    finally:
        budget.ALLOW_LARGE = saved[0]
        if allow:
            if saved[1] is None:
                os.environ.pop("BMO3D_ALLOW_LARGE", None)
            else:
                os.environ["BMO3D_ALLOW_LARGE"] = saved[1]


if __name__ == "__main__":
    sys.exit(main())
