"""PNG figures like the paper's: emergence over a field, UV convergence, a 3-D surface, moving snapshots.

Every function takes arrays or a :class:`~bmo3d.algorithm.swarm.History` (or its ``arrays()`` dict), writes
one PNG and returns its path. Figures are drawn on matplotlib's Agg canvas directly (no pyplot, no
display, no global backend switch), so they are safe from threads and give the same bytes for the
same input. Sizes stay modest (about 5 x 4.5 inches at 120 dpi).

- :func:`plot_emergence`: filled contours of a 2-D field, each Bfly's path from its start (small
  marker) to its end (large marker), peaks marked (the paper's figures 3b, 4, 5).
- :func:`plot_uv_convergence`: every Bfly's UV over the iterations (figure 3c).
- :func:`plot_field_3d`: the field as a surface (figure 3a).
- :func:`plot_moving_snapshots`: a row of snapshots of a moving field with the Bflies (figure 8).
- :func:`plot_run`: the general form: trajectories ``(T, N, 2)`` over a field at a given time,
  with circles ``(centre, radius)``, e.g. a robot mission's arena and source discs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from bmo3d.core.errors import BmoInputError

DPI = 120
CMAP = "viridis"
_PNG_META = {"Software": None}  # no version string: the same input gives the same bytes


def _arrays(history) -> dict:
    """``History`` / dict / positions array -> dict of arrays (``positions`` (T+1, N, D) at least)."""
    if hasattr(history, "arrays"):
        return history.arrays()
    if isinstance(history, dict):
        return {k: np.asarray(v) for k, v in history.items()}
    return {"positions": np.asarray(history, dtype=float)}


def _trajectories(history) -> np.ndarray:
    pos = np.asarray(_arrays(history).get("positions"), dtype=float)
    if pos.ndim == 2:
        pos = pos[None]
    if pos.ndim != 3 or pos.shape[0] == 0 or pos.shape[2] < 2:
        raise BmoInputError(f"history.positions: expected an array (T, N, 2), got shape {pos.shape}")
    return pos[:, :, :2]


def _frame_time(arrays: dict, k: int) -> float:
    """Field time at frame ``k`` of the positions (frame k was sensed at ``times[k]``; the last extrapolated)."""
    times = np.asarray(arrays.get("times", []), dtype=float)
    if times.size == 0:
        return 0.0
    if k < times.size:
        return float(times[k])
    dt = float(times[-1] - times[-2]) if times.size > 1 else 1.0
    return float(times[-1] + dt * (k - times.size + 1))


def _figure(width=5.0, height=4.5, ncols=1, **subplot_kw):
    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(1, ncols, i + 1, **subplot_kw) for i in range(ncols)]
    return fig, axes


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", metadata=_PNG_META)
    return path


def _bounds(field, extra: list[np.ndarray]):
    """The field's bounds, or a box around the given points with a 5 % margin."""
    if field is not None and field.bounds is not None:
        lo, hi = (np.asarray(b, dtype=float)[:2] for b in field.bounds)
        return lo, hi
    pts = np.concatenate([np.asarray(e, dtype=float).reshape(-1, 2) for e in extra if np.size(e)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * np.maximum(hi - lo, 1e-9)
    return lo - pad, hi + pad


def _field_grid(field, lo, hi, t: float, resolution: int):
    if field.dim != 2:
        raise BmoInputError(f"{field.name}: plots need a 2-D field, this one is {field.dim}-D")
    xs = np.linspace(lo[0], hi[0], resolution)
    ys = np.linspace(lo[1], hi[1], resolution)
    gx, gy = np.meshgrid(xs, ys)
    z = field.value(np.stack([gx.ravel(), gy.ravel()], axis=1), t).reshape(gx.shape)
    return gx, gy, z


def _draw_panel(ax, field, traj, t, lo, hi, peaks, circles, resolution, tail=True):
    """Contours of ``field`` at ``t``, paths ``traj`` (T, N, 2), start/end markers, peaks, circles."""
    if field is not None:
        gx, gy, z = _field_grid(field, lo, hi, t, resolution)
        ax.contourf(gx, gy, z, levels=20, cmap=CMAP)
    n = traj.shape[1]
    ink = "white" if field is not None else "0.35"  # paths show on the contours, or on white paper
    if tail and traj.shape[0] > 1:
        segs = np.transpose(traj, (1, 0, 2))  # (N, T, 2)
        ax.add_collection(LineCollection(list(segs), colors=ink, linewidths=0.6, alpha=0.7))
        ax.scatter(traj[0, :, 0], traj[0, :, 1], s=6, c=ink, edgecolors="none", label="start")
    size = 30 if n <= 200 else 10
    ax.scatter(
        traj[-1, :, 0],
        traj[-1, :, 1],
        s=size,
        c="red",
        edgecolors="black",
        linewidths=0.4,
        label="end" if tail else "agents",
        zorder=3,
    )
    if peaks is not None and np.size(peaks):
        pk = np.asarray(peaks, dtype=float).reshape(-1, np.shape(peaks)[-1])[:, :2]
        ax.scatter(pk[:, 0], pk[:, 1], marker="x", s=50, c="yellow", linewidths=1.5, label="peaks", zorder=4)
    for center, radius in circles:
        ax.add_patch(
            Circle(
                tuple(np.asarray(center, dtype=float)[:2]),
                float(radius),
                fill=False,
                edgecolor="orange",
                linewidth=1.0,
                zorder=2,
            )
        )
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")


def _peaks_or_default(field, peaks, t):
    if peaks is not None or field is None:
        return peaks
    return field.peaks(t)


def plot_run(
    field, trajectories, path, *, t: float = 0.0, circles=(), peaks=None, title=None, bounds=None, resolution: int = 120
) -> Path:
    """Trajectories ``(T, N, 2)`` (or ``(N, 2)``) over ``field`` at time ``t``, circles drawn.

    ``field`` may be ``None`` (paths only). ``circles`` is a sequence of ``(centre, radius)``;
    ``peaks`` defaults to ``field.peaks(t)`` (pass ``()`` for none); ``bounds`` ``(lo, hi)``
    defaults to the field's, else a box around the paths and circles.
    """
    traj = _trajectories(trajectories)
    circles = list(circles)
    if bounds is None:
        extra = [traj] + [np.asarray(c, dtype=float)[:2] + s * r for c, r in circles for s in (-1, 1)]
        lo, hi = _bounds(field, extra)
    else:
        lo, hi = (np.asarray(b, dtype=float)[:2] for b in bounds)
    fig, (ax,) = _figure()
    _draw_panel(ax, field, traj, t, lo, hi, _peaks_or_default(field, peaks, t), circles, resolution)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.6)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return _save(fig, path)


def plot_emergence(field, history, path, peaks=None, title=None) -> Path:
    """The paper's emergence plot: field contours (at the last frame's time), paths start -> end, peaks."""
    a = _arrays(history)
    traj = _trajectories(a)
    t = _frame_time(a, traj.shape[0] - 1)
    return plot_run(
        field,
        traj,
        path,
        t=t,
        peaks=peaks,
        title=title or f"Emergence: {getattr(field, 'name', 'field')}, {traj.shape[1]} agents",
    )


def plot_uv_convergence(history, path, *, ylabel: str = "UV", title=None) -> Path:
    """Every Bfly's UV (GSO: luciferin) against the iteration."""
    uv = np.asarray(_arrays(history).get("uv", []), dtype=float)
    if uv.ndim != 2 or uv.shape[0] == 0:
        raise BmoInputError(f"history.uv: expected an array (T, N), got shape {uv.shape}; record the run")
    fig, (ax,) = _figure(height=3.5)
    it = np.arange(1, uv.shape[0] + 1)
    segs = np.stack([np.broadcast_to(it, uv.T.shape), uv.T], axis=2)  # (N, T, 2)
    colors = colormaps[CMAP](np.linspace(0.0, 1.0, uv.shape[1]))
    ax.add_collection(LineCollection(list(segs), colors=colors, linewidths=0.8))
    ax.set_xlim(it[0], max(it[-1], it[0] + 1))
    lo, hi = float(uv.min()), float(uv.max())
    pad = 0.05 * (hi - lo) if hi > lo else 1.0
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlabel("iteration")
    ax.set_ylabel(ylabel)
    ax.set_title(title or f"{ylabel} convergence, {uv.shape[1]} agents")
    fig.tight_layout()
    return _save(fig, path)


def plot_field_3d(field, path, *, t: float = 0.0, bounds=None, resolution: int = 60, title=None) -> Path:
    """The field as a 3-D surface over its bounds (the paper's figure 3a)."""
    bounds = bounds if bounds is not None else field.bounds
    if bounds is None:
        raise BmoInputError(f"{field.name}: the field has no bounds; give bounds")
    lo, hi = (np.asarray(b, dtype=float)[:2] for b in bounds)
    gx, gy, z = _field_grid(field, lo, hi, t, resolution)
    from mpl_toolkits.mplot3d import Axes3D

    fig, (ax,) = _figure(height=4.0, projection="3d")
    assert isinstance(ax, Axes3D)  # add_subplot is typed as returning a 2-D Axes
    ax.plot_surface(gx, gy, z, cmap=CMAP, linewidth=0, antialiased=False, rstride=1, cstride=1)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("f")
    ax.set_title(title or field.name)
    fig.tight_layout()
    return _save(fig, path)


def plot_moving_snapshots(field, history, path, iterations=None, *, resolution: int = 80, title=None) -> Path:
    """A row of snapshots: the field at frame k's time with the agents at frame k and the peaks then.

    ``iterations`` are frame indices into ``history.positions`` (default: 4 evenly spaced, first
    and last included); frame k shows the agents after k iterations.
    """
    a = _arrays(history)
    traj = _trajectories(a)
    last = traj.shape[0] - 1
    frames = np.linspace(0, last, 4).round().astype(int) if iterations is None else np.asarray(iterations, dtype=int)
    if frames.size == 0 or frames.min() < 0 or frames.max() > last:
        raise BmoInputError(f"iterations: expected frame indices in [0, {last}], got {list(np.atleast_1d(frames))}")
    lo, hi = _bounds(field, [traj])
    fig, axes = _figure(width=2.6 * len(frames), height=2.9, ncols=len(frames))
    for ax, k in zip(axes, frames, strict=True):
        t = _frame_time(a, int(k))
        _draw_panel(ax, field, traj[int(k) : int(k) + 1], t, lo, hi, field.peaks(t), (), resolution, tail=False)
        ax.set_title(f"iteration {int(k)}", fontsize=9)
        ax.tick_params(labelsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)
