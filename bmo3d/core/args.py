"""The command-line arguments the commands share: argparse types (numbers in a range, seeds), output
paths checked before a run, and :func:`add_mission_args` (``MISSION``, ``--set``, ``--seed``), declared
once for every command that takes a mission (run, view, sim, bridge, the safety study)."""

from __future__ import annotations

import argparse
import math
import os

from bmo3d.core.errors import BmoInputError
from bmo3d.core.validate import MAX_INTEGER, MAX_MAGNITUDE, Range


def seed_arg(text: str) -> int:
    """argparse type of ``--seed``: an integer >= 0 (numpy's generators take no negative seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def number_arg(*, gt=None, ge=None, lt=None, le=None, integer: bool = False):
    """An argparse ``type``: a finite number (or an integer) in the range; argparse names the flag."""
    rng = Range(gt, ge, lt, le, integer=integer)

    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {rng.describe()}, got {text!r}") from None
        if not math.isfinite(value) or abs(value) > (MAX_INTEGER if integer else MAX_MAGNITUDE) or not rng.holds(value):
            raise argparse.ArgumentTypeError(f"expected {rng.describe()}, got {text!r}")
        return value

    parse.__name__ = "integer" if integer else "number"
    return parse


def output_path(flag: str, path, ending: str | None = None, directory: bool = False):
    """Check before a run that ``path`` can be written (so a long run loses nothing at the end): the
    right ending, not a folder (or, with ``directory``, not a file), and an existing parent folder."""
    from pathlib import Path

    if path is None:
        return None
    p = Path(path)
    if ending and not str(path).endswith(ending):
        raise BmoInputError(f"{flag}: expected a path ending in {ending}, got {str(path)!r}")
    if directory:
        if p.exists() and not p.is_dir():
            raise BmoInputError(f"{flag}: {str(path)!r} is a file; expected a folder")
    elif p.is_dir():
        raise BmoInputError(f"{flag}: {str(path)!r} is a folder; expected a file path ending in {ending or 'a name'}")
    parent = p.absolute().parent
    if not parent.is_dir():
        raise BmoInputError(f"{flag}: the folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise BmoInputError(f"{flag}: the folder {str(parent)!r} is not writable")
    return path


def add_mission_args(
    p: argparse.ArgumentParser, *, mission: str | None = "required", seed: bool = True, help_seed: str | None = None
) -> None:
    """Add ``MISSION`` (``mission``: ``"required"``, ``None`` for none, or the default mission's name),
    ``--set KEY=VALUE`` (repeatable, into ``args.overrides``) and, with ``seed``, ``--seed`` to ``p``.
    :func:`mission_overrides` turns them into the loader's overrides."""
    if mission == "required":
        p.add_argument("mission", metavar="MISSION", help="a mission .toml file or a built-in name")
    elif mission is not None:
        p.add_argument(
            "mission",
            nargs="?",
            default=mission,
            metavar="MISSION",
            help=f"a mission .toml file or a built-in name (default {mission})",
        )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a mission value, e.g. --set bmo.step_size=0.05 (repeatable)",
    )
    if seed:
        p.add_argument("--seed", type=seed_arg, default=None, help=help_seed or "random seed (default: the mission's)")


def mission_overrides(args: argparse.Namespace) -> list[str]:
    """The overrides of :func:`add_mission_args`' flags, ``--seed`` last (the field is built for the seed)."""
    overrides = list(getattr(args, "overrides", []) or [])
    if getattr(args, "seed", None) is not None:
        overrides.append(f"seed={args.seed}")
    return overrides
