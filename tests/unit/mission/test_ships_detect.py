"""Ship detection (bmo3d.mission.ships_detect): BMO and the CFAR baseline on generated sea scenes."""

import numpy as np
import pytest

from bmo3d.core.errors import BmoInputError
from bmo3d.fields.image import ImageField, SeaNormalisation
from bmo3d.fields.ships import SeaSceneCfg, make_sea_scene
from bmo3d.mission.ships_detect import (
    SHIP_NORMALISATION,
    detect_ships_bmo,
    detect_ships_cfar,
    evaluate_ship_detection,
    score_detections,
)

LIGHT = SeaSceneCfg(cloud_cover=0.1, cloud_opacity=0.3)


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
