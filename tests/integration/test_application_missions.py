"""The application missions run to the end: the north pole and satellites on the sphere, ships, forest fire,
drift."""

import numpy as np
import pytest
from helpers import MISSIONS_DIR

from bmo3d.mission.load import load_mission
from bmo3d.mission.run import run_mission

MISSIONS = MISSIONS_DIR


def _summary(name: str, seed: int, *overrides: str) -> dict:
    m = load_mission(MISSIONS / f"{name}.toml", [f"seed={seed}", *overrides])
    return run_mission(m).summary()


# --- sphere ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_north_pole_mission_converges_to_the_pole(seed):
    s = _summary("sphere_north_pole", seed)
    pole = s["north_pole"]
    assert pole["max_angle_deg"] < 1.5, pole
    assert pole["sphere_radius_error_rel"] < 1e-9
    assert s["success"]


@pytest.mark.parametrize("seed", range(4))
def test_satellites_capture_hotspots_and_stay_on_the_sphere(seed):
    s = _summary("satellites_earthquake", seed)
    q = s["seismic"]
    assert q["hotspots_captured"] >= 3, q
    assert q["sphere_radius_error_rel"] < 1e-9
    err = [h["great_circle_error_km"] for h in q["hotspots"] if h["captured"]]
    assert np.mean(err) < 60.0, q
    assert {h["name"].split()[0] for h in q["hotspots"]} == {"Valdivia", "Great", "Sumatra-Andaman", "Tohoku"}


# --- ships -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(5))
def test_ship_mission_recall_and_baseline(seed):
    s = _summary("ship_detection", seed)
    assert s["recall"] >= 0.8, s
    assert s["precision"] >= 0.6 and s["mean_iou"] >= 0.5
    for key in ("precision", "recall", "mean_iou"):
        assert 0.0 <= s["baseline"][key] <= 1.0
    assert len(s["sources"]) == 4  # the scene's ships


# --- fire ------------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_forest_fire_quadrotors_detect_both_ignitions(seed):
    # 30 of the mission's 50 iterations (about 180 s of flight): detection comes within ~90 s.
    s = _summary("quadrotor_forest_fire", seed, "iterations=30")
    fire = s["fire"]
    assert s["vehicle"] == "quadrotor" and s["robots"] >= 12
    assert fire["ignitions_detected"] == 2, fire["ignitions"]
    assert all(i["first_detection_s"] is not None for i in fire["ignitions"])
    assert len(fire["series"]["t_s"]) == len(fire["series"]["clusters_with_drone"]) >= 3
    assert s["sources"] and all(len(src["position"]) == 3 for src in s["sources"])
    assert s["collisions"] == 0 and s["min_separation_m"] >= 0.9 * 4.0  # the mission's min_separation


# --- drift -----------------------------------------------------------------------------------------
@pytest.mark.slow
def test_waterbots_follow_both_drifting_patches():
    s = _summary("waterbot_drift", 0)
    assert s["sources_detected"] == 2, s["sources"]
    te = s["tracking_error_m"]
    assert te["mean_second_half"] < 2.5 and te["final"] < 2.0, te  # patches sigma0 5 m, drifting 0.02 m/s
    assert s["collisions"] == 0 and s["min_separation_m"] >= 0.9 * 1.0
