"""The application missions through the runner: forest fire, satellites on the sphere, ships, drift.

Each field type's parameters are validated with one line naming the key, through
``mission_from_dict`` and through the CLI (exit 2).
"""

import copy
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from helpers import MISSIONS_DIR

from bmo3d.core.errors import BmoInputError
from bmo3d.mission.load import load_mission, mission_from_dict
from bmo3d.mission.run import run_mission

MISSIONS = MISSIONS_DIR


def _table(name: str) -> dict:
    data = tomllib.loads((MISSIONS / f"{name}.toml").read_text())
    data.setdefault("name", name)
    return data


def _summary(name: str, seed: int, *overrides: str) -> dict:
    m = load_mission(MISSIONS / f"{name}.toml", [f"seed={seed}", *overrides])
    return run_mission(m).summary()


# --- validation ------------------------------------------------------------------------------------
BAD = [
    ("quadrotor_forest_fire", ("wind_speed",), -3.0, "field.wind_speed: expected a number in [0, 100], got -3.0"),
    ("quadrotor_forest_fire", ("ignitions",), [[900.0, 10.0]], "field.ignitions"),
    ("satellites_earthquake", ("width_deg",), -1.0, "field.width_deg: expected a number in (0, 180], got -1.0"),
    ("satellites_earthquake", ("events",), ["Atlantis"], "field.events"),
    ("sphere_north_pole", ("mode",), "hotspots", "field.mode"),
    ("ship_detection", ("scene", "cloud_cover"), 2.0, "field.scene.cloud_cover: expected a number in"),
    ("ship_detection", ("iou_threshold",), 0.0, "field.iou_threshold"),
    ("waterbot_drift", ("diffusivity",), -0.1, "field.diffusivity: expected a number >= 0"),
    ("waterbot_drift", ("patches",), [{"position": [1.0, 2.0], "sigma0": 0.0}], "field.patches[0].sigma0"),
]


@pytest.mark.parametrize("name,key,value,message", BAD, ids=[f"{b[0]}-{'.'.join(b[1])}" for b in BAD])
def test_bad_field_value_names_the_key(name, key, value, message):
    data = copy.deepcopy(_table(name))
    node = data["field"]
    for k in key[:-1]:
        node = node[k]
    node[key[-1]] = value
    with pytest.raises(BmoInputError, match=re.escape(message)) as exc:
        mission_from_dict(data, name)
    assert "\n" not in str(exc.value)


def test_every_application_mission_loads():
    for name in (
        "quadrotor_forest_fire",
        "satellites_earthquake",
        "sphere_north_pole",
        "ship_detection",
        "waterbot_drift",
    ):
        assert load_mission(MISSIONS / f"{name}.toml").name == name
    with pytest.raises(BmoInputError, match="field.wind_speed"):
        load_mission(MISSIONS / "quadrotor_forest_fire.toml", ["field.wind_speed=-3"])
    with pytest.raises(BmoInputError, match="arena.shape: expected 'sphere'"):
        load_mission(MISSIONS / "satellites_earthquake.toml", ["arena.shape=box"])


def test_cli_bad_value_is_one_line_and_exit_2(tmp_path):
    text = (MISSIONS / "waterbot_drift.toml").read_text().replace("diffusivity = 0.005", "diffusivity = -1.0")
    path = tmp_path / "bad_drift.toml"
    path.write_text(text)
    r = subprocess.run(
        [sys.executable, "-m", "bmo3d", "run", str(path)],
        capture_output=True,
        text=True,
        cwd=MISSIONS.parent,
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "field.diffusivity: expected a number >= 0" in lines[0], r.stderr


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
