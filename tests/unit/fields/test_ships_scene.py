"""Ships in sea images: image field, scene generator, polygon geometry, BMO and CFAR detection."""

import numpy as np
import pytest
from PIL import Image

from bmo3d.core.errors import BmoInputError
from bmo3d.fields._polygons import RotatedBox, box_iou, clip_polygon, convex_hull, min_area_rect, polygon_area
from bmo3d.fields.image import ImageField, SeaNormalisation, normalise_sea_image
from bmo3d.fields.ships import SeaSceneCfg, make_sea_scene
from bmo3d.mission.ships_detect import (
    SHIP_NORMALISATION,
    detect_ships_bmo,
    detect_ships_cfar,
    evaluate_ship_detection,
    score_detections,
)

LIGHT = SeaSceneCfg(cloud_cover=0.1, cloud_opacity=0.3)


def test_image_field_geometry_and_bilinear_sampling(tmp_path):
    img = np.zeros((4, 6))
    img[0, 5] = 1.0  # top-right pixel: the north-east corner of the ground
    f = ImageField(img, resolution=2.0, origin=(100.0, 50.0), normalisation=None)
    assert f.bounds is not None and np.allclose(f.bounds[1], [112.0, 58.0])
    assert f.value(np.array([[111.0, 57.0]]))[0] == 1.0  # that pixel's centre
    assert f.value(np.array([[110.0, 57.0]]))[0] == pytest.approx(0.5)  # half way to its western neighbour
    assert f.value(np.array([[0.0, 0.0]]))[0] == 0.0  # outside
    path = tmp_path / "sea.png"
    Image.fromarray((img * 255).astype(np.uint8)).save(path)
    assert np.array_equal(ImageField(path, 2.0, normalisation=None).raw, img)


def test_normalisation_flattens_sea_and_clouds_and_keeps_ships():
    sc = make_sea_scene(SeaSceneCfg(cloud_cover=0.4, cloud_opacity=0.6), seed=3)
    norm = normalise_sea_image(sc.image, sc.resolution)
    f = ImageField(sc.image, sc.resolution)
    centers = np.array([[s.cx, s.cy] for s in sc.ships])
    assert np.all(f.value(centers) > 0.9)  # ships: plateaus at ~1
    ships = np.zeros(sc.image.shape, bool)
    h = sc.image.shape[0]
    rows, cols = np.mgrid[0:h, 0 : sc.image.shape[1]]
    xy = np.stack([(cols + 0.5) * sc.resolution, (h - rows - 0.5) * sc.resolution], -1)
    for s in sc.ships:  # pixels within 10 m of a ship
        big = RotatedBox(s.cx, s.cy, s.length + 20, s.width + 20, s.heading)
        d = xy - [big.cx, big.cy]
        u = d[..., 0] * np.cos(big.heading) + d[..., 1] * np.sin(big.heading)
        v = -d[..., 0] * np.sin(big.heading) + d[..., 1] * np.cos(big.heading)
        ships |= (np.abs(u) < big.length / 2) & (np.abs(v) < big.width / 2)
    cloudy = (sc.cloud > 0.3) & ~ships
    assert cloudy.mean() > 0.05
    assert np.median(norm[~ships]) < 0.05 and np.median(norm[cloudy]) < 0.05
    assert np.median(sc.image[cloudy]) > np.median(sc.image[~ships & (sc.cloud == 0)]) + 0.1  # raw: bright


def test_scene_is_seeded_and_bad_config_is_named():
    a, b = make_sea_scene(LIGHT, 7), make_sea_scene(LIGHT, 7)
    assert np.array_equal(a.image, b.image) and a.ships == b.ships
    assert not np.array_equal(a.image, make_sea_scene(LIGHT, 8).image)
    close = make_sea_scene(SeaSceneCfg(n_ships=4, close_pairs=2), 0)
    gaps = [np.hypot(s.cx - t.cx, s.cy - t.cy) for s, t in zip(close.ships[:2], close.ships[2:], strict=True)]
    assert len(close.ships) == 4 and max(gaps) < 40.0
    with pytest.raises(BmoInputError, match="ships.cloud_cover: expected a number in"):
        make_sea_scene(SeaSceneCfg(cloud_cover=2.0))
    with pytest.raises(BmoInputError, match="image.resolution"):
        ImageField(np.zeros((4, 4)), resolution=0)


def test_polygon_geometry():
    a = RotatedBox(0, 0, 4, 2, 0.0)
    assert box_iou(a, a) == pytest.approx(1.0)
    assert box_iou(a, RotatedBox(2, 0, 4, 2, 0.0)) == pytest.approx(4 / 12)
    assert box_iou(a, RotatedBox(10, 0, 4, 2, 0.0)) == 0.0
    # A square and the same square turned 45 degrees: the octagon, area 8 (sqrt 2 - 1).
    sq, diamond = RotatedBox(0, 0, 2, 2, 0.0), RotatedBox(0, 0, 2, 2, np.pi / 4)
    inter = polygon_area(clip_polygon(sq.corners(), diamond.corners()))
    assert inter == pytest.approx(8 * (np.sqrt(2) - 1))
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (200, 2)) * [30, 4]
    turn = 0.6
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    box = min_area_rect(pts @ rot.T + [5, 7])
    assert box.heading == pytest.approx(turn, abs=0.05)
    assert box.length == pytest.approx(60, rel=0.05) and box.width == pytest.approx(8, rel=0.1)
    hull = convex_hull(pts)
    assert polygon_area(hull) > 0 and len(hull) < 30


@pytest.mark.parametrize("seed", range(5))
def test_bmo_finds_well_separated_ships(seed):
    sc = make_sea_scene(LIGHT, seed)
    r = evaluate_ship_detection(sc, seed=seed)
    assert r["recall"] >= 0.8, r
    assert r["precision"] >= 0.6 and r["mean_iou"] >= 0.5
    assert r["baseline"]["recall"] >= 0.5
    for key in ("precision", "recall", "mean_iou"):
        assert 0.0 <= r["baseline"][key] <= 1.0


def test_detectors_on_an_empty_sea_and_random_positions():
    sc = make_sea_scene(SeaSceneCfg(n_ships=0, cloud_cover=0.2), 1)
    assert detect_ships_cfar(sc.image, sc.resolution) == []
    f = ImageField(sc.image, sc.resolution, normalisation=SHIP_NORMALISATION)
    scattered = np.random.default_rng(0).uniform(0, 512, (300, 2))
    assert detect_ships_bmo(f, scattered) == []
    assert score_detections([], []) == {"precision": 1.0, "recall": 1.0, "mean_iou": 0.0}
    with pytest.raises(BmoInputError, match="ships.outline"):
        detect_ships_bmo(f, scattered, outline="hull")
    assert SeaNormalisation().basin_m == 0.0  # the plain image field has no basin
