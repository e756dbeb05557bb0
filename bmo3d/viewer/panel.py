"""The GUI panel: run controls, parameters applied on reset, display toggles, status and live plots.

The panel knows nothing of the scene or of threads: it calls a controller (``play()``, ``pause()``,
``step()``, ``set_speed(factor | None)``, ``reset(seed, step_size, count)``, ``set_trails(on)``,
``set_arrows(on)``, ``set_field(on)``) and shows what :meth:`Panel.refresh` is given.
Button labels are stable (``Play``, ``Pause``, ``Step``, ``Reset``, ``New seed``) for browser tests.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np
import viser
import viser.uplot as uplot

#: Speed choices: a factor of real time, or "max" (as fast as the machine goes).
SPEEDS = {"max": None, "16x": 16.0, "4x": 4.0, "1x": 1.0, "0.25x": 0.25}

#: Plots show at most this many points; the history keeps at most MAX_HISTORY (then thins itself).
PLOT_POINTS = 400
MAX_HISTORY = 20_000


@dataclass
class History:
    """Per-iteration series for the plots: iteration, mean and max UV, sources detected."""

    iteration: list[float] = field(default_factory=list)
    uv_mean: list[float] = field(default_factory=list)
    uv_max: list[float] = field(default_factory=list)
    detected: list[float] = field(default_factory=list)

    _lock: threading.Lock = field(default_factory=threading.Lock)  # the sim thread adds, the panel reads

    def add(self, iteration: int, uv: np.ndarray, detected: float) -> None:
        row = (float(iteration), float(np.mean(uv)), float(np.max(uv)), float(detected))
        with self._lock:
            for series, v in zip(self._series(), row, strict=True):
                series.append(v)
            if len(self.iteration) > MAX_HISTORY:  # keep every other point of a long run
                for series in self._series():
                    del series[::2]

    def _series(self) -> tuple[list[float], ...]:
        return self.iteration, self.uv_mean, self.uv_max, self.detected

    def clear(self) -> None:
        with self._lock:
            for v in self._series():
                v.clear()

    def arrays(self) -> tuple[np.ndarray, ...]:
        with self._lock:
            data = [np.asarray(v) for v in self._series()]
        n = len(data[0])
        idx = np.unique(np.linspace(0, n - 1, min(n, PLOT_POINTS)).astype(int)) if n else np.zeros(0, int)
        return tuple(d[idx] for d in data)


def detected_of(metrics: dict) -> float:
    """The number of sources detected, from whatever key the simulation's metrics use."""
    for key in ("sources_detected", "detected", "peaks_captured", "captured"):
        if key in metrics:
            v = metrics[key]
            return float(np.sum(v)) if np.ndim(v) else float(v)
    return float("nan")


class Panel:
    def __init__(
        self,
        gui: viser.GuiApi,
        controller,
        *,
        seed: int,
        step_size: float,
        count: int,
        trails: bool = True,
        arrows: bool = True,
        show_field: bool = True,
    ):
        self.c = controller
        with gui.add_folder("Run"):
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT)
            self.speed = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value="max")
        with gui.add_folder("Reset"):
            self.seed = gui.add_number("Seed", int(seed), step=1)
            self.step_size = gui.add_number("Step size", float(step_size), min=0.0, step=1e-4)
            self.count = gui.add_number("Swarm size", int(count), min=1, max=100_000, step=1)
            self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH)
            self.new_seed = gui.add_button("New seed", icon=viser.Icon.DICE)
        with gui.add_folder("Show"):
            self.trails = gui.add_checkbox("Trails", trails)
            self.arrows = gui.add_checkbox("L-mate arrows", arrows)
            self.field = gui.add_checkbox("Field", show_field)
        with gui.add_folder("Status"):
            self.status = gui.add_markdown("starting")
            empty = tuple(np.zeros(0) for _ in range(3))
            self.uv_plot = gui.add_uplot(
                empty,
                (
                    uplot.Series(label="iteration"),
                    uplot.Series(label="mean UV", stroke="#3b82f6", width=2),
                    uplot.Series(label="max UV", stroke="#f59e0b", width=2),
                ),
                title="UV convergence",
                aspect=1.6,
            )
            self.det_plot = gui.add_uplot(
                (np.zeros(0), np.zeros(0)),
                (uplot.Series(label="iteration"), uplot.Series(label="detected", stroke="#ef4444", width=2)),
                title="Sources detected",
                aspect=1.6,
            )
        self._wire()

    def _wire(self) -> None:
        c = self.c
        self.play.on_click(lambda _: c.play())
        self.pause.on_click(lambda _: c.pause())
        self.step.on_click(lambda _: c.step())
        self.speed.on_update(lambda _: c.set_speed(SPEEDS[self.speed.value]))
        self.reset.on_click(lambda _: self._reset())
        self.new_seed.on_click(lambda _: self._new_seed())
        self.trails.on_update(lambda _: c.set_trails(self.trails.value))
        self.arrows.on_update(lambda _: c.set_arrows(self.arrows.value))
        self.field.on_update(lambda _: c.set_field(self.field.value))

    def _reset(self) -> None:
        self.c.reset(int(self.seed.value), float(self.step_size.value), int(self.count.value))

    def _new_seed(self) -> None:
        self.seed.value = int(np.random.default_rng().integers(0, 2**31 - 1))
        self._reset()

    def refresh(
        self, *, iteration: int, sim_time: float, playing: bool, metrics: dict, history: History, rates: dict
    ) -> None:
        lines = [
            f"**{'running' if playing else 'paused'}** · iteration **{iteration}** · t = **{sim_time:.2f} s**",
            f"{rates.get('iterations_per_s', 0):.1f} it/s · {rates.get('push_hz', 0):.1f} scene updates/s"
            f" ({rates.get('serve_share', 0):.0%} of the simulation's CPU)",
            f"{rates.get('close_pairs', 0):.0f} close approaches · {rates.get('contacts', 0):.0f} in contact",
        ]
        lines += [f"{k}: {v}" for k, v in metric_lines(metrics)]
        self.status.content = "  \n".join(lines)
        it, uv_mean, uv_max, det = history.arrays()
        self.uv_plot.data = (it, uv_mean, uv_max)
        self.det_plot.data = (it, det)


def metric_lines(metrics: dict) -> list[tuple[str, str]]:
    """Scalars as they are, nested dicts one level deep, a list of sources as "k of P detected"."""
    out = []
    for k, v in metrics.items():
        if isinstance(v, dict):
            out += [(f"{k}.{k2}", _fmt(v2)) for k2, v2 in v.items() if not isinstance(v2, (dict, list))]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            if "detected" in v[0]:
                out.append((k, f"{sum(bool(s.get('detected')) for s in v)} of {len(v)} detected"))
        elif not isinstance(v, list):
            out.append((k, _fmt(v)))
    return out


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if np.ndim(v):
        a = np.asarray(v)
        return f"{a.sum():g} of {a.size}" if a.dtype == bool else str(np.round(a, 3).tolist())[:80]
    return str(v)
