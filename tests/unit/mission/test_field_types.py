"""The field types' parameters (bmo3d.mission.field_types): a bad value is one line naming the key, through
mission_from_dict and through overrides.
"""

import copy
import re
import tomllib

import pytest
from helpers import MISSIONS_DIR

from bmo3d.core.errors import BmoInputError
from bmo3d.mission.load import load_mission, mission_from_dict


def _table(name: str) -> dict:
    data = tomllib.loads((MISSIONS_DIR / f"{name}.toml").read_text())
    data.setdefault("name", name)
    return data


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


def test_overrides_of_an_application_mission_are_checked():
    with pytest.raises(BmoInputError, match="field.wind_speed"):
        load_mission(MISSIONS_DIR / "quadrotor_forest_fire.toml", ["field.wind_speed=-3"])
    with pytest.raises(BmoInputError, match="arena.shape: expected 'sphere'"):
        load_mission(MISSIONS_DIR / "satellites_earthquake.toml", ["arena.shape=box"])
