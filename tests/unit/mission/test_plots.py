"""Plots: each writes a valid PNG of a sensible size; the emergence image shows something; deterministic."""

import struct

import numpy as np
import pytest

from bmo3d.algorithm.swarm import BMOCfg, Swarm
from bmo3d.core.errors import BmoInputError
from bmo3d.fields.benchmarks import ThreePeaks
from bmo3d.fields.moving import shifting_three_peaks
from bmo3d.mission import plots

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def sensible(path, max_w=1600, max_h=800):
    w, h = png_size(path)
    assert 200 <= w <= max_w and 200 <= h <= max_h, (w, h)
    assert path.stat().st_size > 5_000


@pytest.fixture(scope="module")
def run():
    return Swarm(ThreePeaks(), 20, BMOCfg(step_size=0.05), seed=0, record=True).run(60)


def test_emergence_is_a_png_and_not_blank(tmp_path, run):
    import matplotlib.image

    path = plots.plot_emergence(ThreePeaks(), run.history, tmp_path / "sub" / "emergence.png", title="3 peaks")
    assert path == tmp_path / "sub" / "emergence.png"
    sensible(path)
    img = matplotlib.image.imread(path)[..., :3]
    assert img.std() > 0.1  # contours, paths and markers, not one flat colour
    # Many distinct colours (a filled contour map), and some pure-ish red end markers.
    assert len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50
    red = (img[..., 0] > 0.8) & (img[..., 1] < 0.2) & (img[..., 2] < 0.2)
    assert red.sum() > 50


def test_same_input_gives_the_same_bytes(tmp_path, run):
    a = plots.plot_emergence(ThreePeaks(), run.history, tmp_path / "a.png")
    b = plots.plot_emergence(ThreePeaks(), run.history.arrays(), tmp_path / "b.png")
    assert a.read_bytes() == b.read_bytes()


def test_uv_convergence_and_surface(tmp_path, run):
    sensible(plots.plot_uv_convergence(run.history, tmp_path / "uv.png"))
    sensible(plots.plot_field_3d(ThreePeaks(), tmp_path / "surface.png", resolution=30))


def test_moving_snapshots(tmp_path):
    f = shifting_three_peaks(0.01)
    s = Swarm(f, 15, BMOCfg(step_size=0.05), seed=1, record=True).run(30)
    path = plots.plot_moving_snapshots(f, s.history, tmp_path / "moving.png", iterations=(0, 15, 30), resolution=30)
    w, h = png_size(path)
    assert w > 2 * h  # a row of snapshots
    sensible(path)
    with pytest.raises(BmoInputError, match="^iterations:"):
        plots.plot_moving_snapshots(f, s.history, tmp_path / "bad.png", iterations=(0, 31))


def test_run_plot_for_robots_with_circles_and_no_field(tmp_path):
    traj = np.cumsum(np.random.default_rng(0).normal(size=(50, 4, 2)) * 0.05, axis=0)  # (T, N, 2)
    sensible(plots.plot_run(None, traj, tmp_path / "robots.png", circles=[((0, 0), 1.15), ((0.5, 0.5), 0.25)]))
    sensible(plots.plot_run(ThreePeaks(), traj, tmp_path / "robots_field.png", t=3.0, peaks=(), resolution=30))


def test_bad_inputs_are_one_line_errors(tmp_path):
    with pytest.raises(BmoInputError, match="^history.positions:"):
        plots.plot_run(ThreePeaks(), np.zeros((3, 4, 1)), tmp_path / "x.png")
    with pytest.raises(BmoInputError, match="^history.uv:"):
        plots.plot_uv_convergence({"positions": np.zeros((1, 2, 2))}, tmp_path / "x.png")
