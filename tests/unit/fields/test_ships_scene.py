"""Sea images for ship detection (bmo3d.fields.image, bmo3d.fields.ships): the image field, its normalisation,
the seeded scene generator."""

import numpy as np
import pytest
from PIL import Image

from bmo3d.core.errors import BmoInputError
from bmo3d.fields._polygons import RotatedBox
from bmo3d.fields.image import ImageField, normalise_sea_image
from bmo3d.fields.ships import SeaSceneCfg, make_sea_scene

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
