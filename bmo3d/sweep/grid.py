"""What a sweep is: a target (a mission or ``optimize:FIELD``), a grid of values, and seeds.

A :class:`SweepSpec` expands to :class:`RunSpec` s, the Cartesian product of the grid in the order
the keys were given, with the seeds ``0 .. seeds-1`` innermost. Each run has a stable ``key``
(``bmo.step_size=0.05,seed=3``) that names its record on disk, so a resumed sweep knows what is done.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import typing
from dataclasses import dataclass, field
from pathlib import Path

from bmo3d.core.errors import BmoInputError

OPTIMIZE_PREFIX = "optimize:"


#: Grid keys of an ``optimize:FIELD`` sweep: the keyword arguments of :func:`bmo3d.algorithm.optimize.optimize`.
def _bmo_keys() -> dict[str, type]:
    """The BMO parameters, as declared by :class:`bmo3d.algorithm.planner.BMOCfg` (``float | None`` -> float)."""
    from bmo3d.algorithm.planner import BMOCfg

    hints = typing.get_type_hints(BMOCfg)
    return {
        f.name: next(a for a in typing.get_args(hints[f.name]) or (hints[f.name],) if a is not type(None))
        for f in dataclasses.fields(BMOCfg)
    }


OPTIMIZE_KEYS: dict[str, type] = {
    "agents": int,
    "iterations": int,
    "dim": int,
    "algorithm": str,
    "capture_radius": float,
    **_bmo_keys(),
}


def _split_values(text: str) -> list[str]:
    """Split ``a,b,[1,2],"x,y"`` on the commas outside brackets and quotes."""
    out, depth, quote, cur = [], 0, None, []
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur).strip())
    return out


def parse_grid(items: list[str]) -> dict[str, list[str]]:
    """``["bmo.step_size=0.05,0.1", "vehicles.count=4"]`` -> ``{"bmo.step_size": ["0.05", "0.1"], ...}``."""
    grid: dict[str, list[str]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or not key or not values.strip():
            raise BmoInputError(f"--grid {item}: expected key=v1,v2,...")
        if key in grid:
            raise BmoInputError(f"--grid {key}: given twice; put all its values in one --grid")
        vals = _split_values(values)
        if any(v == "" for v in vals):
            raise BmoInputError(f"--grid {item}: an empty value; expected key=v1,v2,...")
        if len(set(vals)) != len(vals):
            raise BmoInputError(f"--grid {item}: a value is repeated")
        grid[key] = vals
    return grid


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep. ``params`` are (key, text) pairs in grid order; plain data, so it pickles."""

    run_id: int
    target: str
    params: tuple[tuple[str, str], ...]
    seed: int
    iterations: int | None = None

    @property
    def key(self) -> str:
        parts = [f"{k}={v}" for k, v in self.params] + [f"seed={self.seed}"]
        if self.iterations is not None:
            parts.append(f"iterations={self.iterations}")
        return ",".join(parts)

    @property
    def stem(self) -> str:
        """The record's file name (without ``.json``): a hash of the key, safe on every file system."""
        return hashlib.sha1(self.key.encode()).hexdigest()[:16]

    def as_task(self) -> dict:
        return {
            "run_id": self.run_id,
            "target": self.target,
            "params": dict(self.params),
            "seed": self.seed,
            "iterations": self.iterations,
            "key": self.key,
        }


@dataclass
class SweepSpec:
    """``target``: a mission file or built-in name, or ``optimize:FIELD``; ``grid``: key -> value texts."""

    target: str
    grid: dict[str, list[str]] = field(default_factory=dict)
    seeds: int = 3
    iterations: int | None = None

    @property
    def is_optimize(self) -> bool:
        return self.target.startswith(OPTIMIZE_PREFIX)

    @property
    def label(self) -> str:
        if self.is_optimize:
            return "optimize-" + self.target[len(OPTIMIZE_PREFIX) :]
        return Path(self.target).stem

    def runs(self) -> list[RunSpec]:
        keys = list(self.grid)
        combos = itertools.product(*(self.grid[k] for k in keys)) if keys else [()]
        out = []
        for combo in combos:
            for seed in range(self.seeds):
                out.append(RunSpec(len(out), self.target, tuple(zip(keys, combo, strict=True)), seed, self.iterations))
        return out

    def to_dict(self) -> dict:
        return {"target": self.target, "grid": self.grid, "seeds": self.seeds, "iterations": self.iterations}

    @classmethod
    def from_dict(cls, d: dict) -> SweepSpec:
        return cls(d["target"], {k: list(v) for k, v in d["grid"].items()}, int(d["seeds"]), d.get("iterations"))

    def resolved(self) -> SweepSpec:
        """Checked, with a mission file as an absolute path (workers may run elsewhere); raises
        :class:`BmoInputError` for a bad target, seed count or grid key (a key none of whose values load)."""
        if self.seeds < 1:
            raise BmoInputError(f"--seeds: expected an integer >= 1, got {self.seeds}")
        if self.iterations is not None and self.iterations < 1:
            raise BmoInputError(f"--iterations: expected an integer >= 1, got {self.iterations}")
        if self.is_optimize:
            from bmo3d.fields.registry import get_entry

            name = self.target[len(OPTIMIZE_PREFIX) :]
            get_entry(name)  # unknown field -> BmoInputError listing the known ones
            for k in self.grid:
                if k not in OPTIMIZE_KEYS:
                    raise BmoInputError(
                        f"--grid {k}: not a parameter of optimize; expected one of {', '.join(OPTIMIZE_KEYS)}"
                    )
            return SweepSpec(self.target, self.grid, self.seeds, self.iterations)
        from bmo3d.mission.load import load_mission, resolve_mission_path

        # A mission file becomes an absolute path; a built-in mission stays a name, which every
        # worker resolves in its own install (a source tree and a wheel hold it in different places).
        path = str(resolve_mission_path(self.target).resolve()) if Path(self.target).exists() else self.target
        load_mission(path)
        for k, values in self.grid.items():
            errors = []
            for v in values:
                try:
                    load_mission(path, [f"{k}={v}"])
                except (BmoInputError, ValueError) as exc:
                    errors.append(str(exc))
            if len(errors) == len(values):  # the key itself is wrong; single bad values fail as runs
                raise BmoInputError(f"--grid {k}: {errors[0]}")
        return SweepSpec(path, self.grid, self.seeds, self.iterations)
