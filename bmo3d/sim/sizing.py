"""How much memory MuJoCo is given for a scene (pure: the mission layer estimates a run without loading MuJoCo)."""

from __future__ import annotations


def arena_bytes(n: int) -> int:
    """MuJoCo's arena for ``n`` robots: its broad phase asks ~32 n^2 bytes of stack, contacts and
    constraints ~50 kB per robot with three contacts (the size of the Bflybot's floor contacts before
    its ground model; room for robots touching). MuJoCo's own default grows faster (1.2 MB per robot at
    200 of those Bflybots) and fails to allocate for a few thousand robots."""
    return 16 * 2**20 + 48 * n * n + 96 * 1024 * n
