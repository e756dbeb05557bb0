"""The subcommands of ``bmo3d``; each module has ``register(subparsers)``."""

import argparse


def seed_arg(text: str) -> int:
    """argparse type of ``--seed``: an integer >= 0 (numpy's generators take no negative seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value
