"""What ``bmo3d run --out DIR`` writes: trajectories, UV and l-mates per iteration, metrics, plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from bmo3d.core.errors import BmoInputError


def prepare_out_dir(path: str | Path) -> Path:
    """``path`` as a directory, created if needed; refuses a path that is an existing file."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise BmoInputError(f"--out {path}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BmoInputError(f"--out {path}: cannot create: {exc.strerror}") from None
    return out


def write_run(sim, summary: dict, out: Path) -> list[Path]:
    """Write ``trajectories.npz``, ``metrics.json`` and the plots of a finished run into ``out``."""
    recs = sim.records
    written = []
    arrays = {
        "t": np.array([r.t for r in recs]),
        "positions_true": np.array([r.positions for r in recs]),  # (T, N, 3) mission frame
        "positions_estimated": np.array([r.estimates for r in recs]),
        "uv": np.array([r.uv for r in recs]),
        "fitness": np.array([r.fitness for r in recs]),
        "lmates": np.array([r.lmates for r in recs]),
        "alive": np.array([r.alive for r in recs]),
    }
    if recs and recs[0].sources is not None:
        arrays["sources"] = np.array([r.sources for r in recs])
    path = out / "trajectories.npz"
    np.savez_compressed(path, allow_pickle=False, **arrays)  # numeric arrays only: no pickles
    written.append(path)
    path = out / "metrics.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    written.append(path)
    written += write_plots(sim, arrays, out)
    return written


def write_plots(sim, arrays: dict, out: Path) -> list[Path]:
    from bmo3d.algorithm.swarm import History
    from bmo3d.mission import plots

    written = []
    if len(arrays["t"]) == 0:
        return written
    h = History(uv=list(arrays["uv"]))
    written.append(plots.plot_uv_convergence(h, out / "uv.png", title=f"{sim.mission.name}: UV per robot"))
    if sim.sphere is None:
        m = sim.mission
        lo = np.asarray(m.arena.origin, dtype=float)
        hi = lo + np.asarray(m.arena.size, dtype=float)
        field = sim.field if sim.field.dim == 2 else None
        traj = arrays["positions_true"][:, :, :2]
        circles = [(c.center, c.radius) for c in m.arena.circles]
        peaks = arrays["sources"][-1][:, :2] if "sources" in arrays else None
        written.append(
            plots.plot_run(
                field,
                traj,
                out / "trajectories.png",
                t=float(arrays["t"][-1]),
                circles=circles,
                peaks=peaks,
                bounds=(lo, hi),
                title=f"{m.name}: {m.vehicles.count} {m.vehicles.type}s, seed {sim.seed}",
            )
        )
    return written
