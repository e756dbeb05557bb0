"""Every built-in mission's result, to check that a change of code changed no behaviour.

    python scripts/mission_fingerprints.py OUT            # bmo3d run NAME --seed 0 --json, per mission
    python scripts/mission_fingerprints.py OUT --compare BEFORE

Each mission's JSON summary goes to ``OUT/NAME.json``, without the wall-clock figures (``wall_s``),
which vary from run to run; everything else is the same bit for bit for the same code, mission and
seed. ``--compare`` says which missions differ from an earlier folder and exits 1 if any does. Run it
before and after a refactoring (the layers move did: all 13 the same; about 4 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from bmo3d.mission.load import builtin_missions

#: keys that measure the machine, not the run
WALL_CLOCK = ("wall_s",)


def without_wall_clock(value):
    if isinstance(value, dict):
        return {k: without_wall_clock(v) for k, v in value.items() if k not in WALL_CLOCK}
    if isinstance(value, list):
        return [without_wall_clock(v) for v in value]
    return value


def fingerprint(name: str, seed: int) -> dict:
    cmd = [sys.executable, "-m", "bmo3d", "run", name, "--seed", str(seed), "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return without_wall_clock(json.loads(out.stdout))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--compare", type=Path, default=None, metavar="BEFORE")
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    differ = []
    for name in builtin_missions():
        result = fingerprint(name, a.seed)
        (a.out / f"{name}.json").write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
        if a.compare is not None:
            before = without_wall_clock(json.loads((a.compare / f"{name}.json").read_text()))
            same = before == result
            differ += [] if same else [name]
            print(f"{'same' if same else 'DIFFERS'} {name}", flush=True)
        else:
            print(name, flush=True)
    if a.compare is not None:
        print(
            f"{len(differ)} of {len(builtin_missions())} missions differ" + (f": {', '.join(differ)}" if differ else "")
        )
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
