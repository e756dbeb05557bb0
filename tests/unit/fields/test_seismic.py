"""Sphere fields for satellites: coordinates, the north-pole case, seismic hotspots and capture."""

import numpy as np
import pytest

from bmo3d.algorithm.bmo import move_on_sphere, select_lmates, update_uv
from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import Sphere, central_angle
from bmo3d.fields.seismic import (
    EARTH_RADIUS_KM,
    NorthPoleField,
    SeismicField,
    capture_errors_km,
    latlon_to_xyz,
    load_earthquakes,
)

R_M = EARTH_RADIUS_KM * 1000.0
EARTH = Sphere(EARTH_RADIUS_KM)


def great_circle_km(lat1, lon1, lat2, lon2):
    return EARTH.distance(latlon_to_xyz(lat1, lon1), latlon_to_xyz(lat2, lon2))


def random_on_sphere(n, rng, radius=1.0):
    return Sphere(radius).sample(n, rng)


def angles(x, peaks):
    return central_angle(x[:, None], peaks[None])


def _run(field, x, iterations, step, radius, lmate_radius=None):
    uv = np.full(len(x), 10.0)
    for _ in range(iterations):
        f = field.value(x)
        uv = update_uv(uv, f, 0.3, 25.0)
        x = move_on_sphere(x, select_lmates(uv, f, x, radius=lmate_radius), step, radius)
    return x


def test_latlon_and_great_circle_distances():
    assert np.allclose(latlon_to_xyz([0.0, 0.0, 90.0], [0.0, 90.0, 0.0], 7.0), [[7, 0, 0], [0, 7, 0], [0, 0, 7]])
    x = latlon_to_xyz(np.array([45.0, -38.143, 89.9]), np.array([-120.0, -73.407, 179.0]), 7.0)
    assert np.allclose(np.linalg.norm(x, axis=1), 7.0)
    quarter = great_circle_km(0.0, 0.0, 0.0, 90.0)
    assert quarter == pytest.approx(np.pi / 2 * EARTH_RADIUS_KM)
    assert great_circle_km(10.0, 20.0, 10.0, 20.0) == pytest.approx(0.0, abs=1e-9)
    # One degree of latitude is ~111.2 km; Sumatra 2004 to Tohoku 2011 is ~6100 km.
    assert great_circle_km(0.0, 30.0, 1.0, 30.0) == pytest.approx(111.195, abs=0.01)
    assert 6000 < great_circle_km(3.316, 95.854, 38.297, 142.373) < 6200
    a = latlon_to_xyz([0.0], [0.0])
    assert central_angle(a, -a)[0] == pytest.approx(np.pi)
    # Full precision where the arccos of a dot product loses it: 1 mm and 1 mm short of antipodal.
    tiny = 1e-3 / R_M
    b = np.array([[np.cos(tiny), np.sin(tiny), 0.0]])
    assert central_angle(a, b)[0] == pytest.approx(tiny, rel=1e-12)
    assert central_angle(a, -b)[0] == pytest.approx(np.pi - tiny, rel=1e-15)
    assert Sphere(R_M).distance(3 * a, 5 * b)[0] == pytest.approx(1e-3, rel=1e-12)  # any lengths


def test_earthquake_table_loads_with_known_events():
    q = load_earthquakes()
    assert len(q.name) >= 5 and q.magnitude.max() == 9.5
    v = q.select(["valdivia"])
    assert (v.latitude[0], v.longitude[0]) == (-38.143, -73.407)
    with pytest.raises(BmoInputError, match="no event matches"):
        q.select(["atlantis"])


@pytest.mark.parametrize("radius", [None, R_M])
def test_agents_stay_on_sphere(radius):
    rng = np.random.default_rng(3)
    x = random_on_sphere(40, rng, R_M)
    field = SeismicField.from_catalog(load_earthquakes(), radius=R_M)
    uv = np.full(40, 10.0)
    for _ in range(500):
        f = field.value(x)
        uv = update_uv(uv, f, 0.3, 25.0)
        x = move_on_sphere(x, select_lmates(uv, f, x), 30e3, radius)
        assert np.abs(np.linalg.norm(x, axis=1) / R_M - 1.0).max() < 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_north_pole_case_converges_to_the_pole(seed):
    field = NorthPoleField(1.0)
    x = random_on_sphere(30, np.random.default_rng(seed))
    assert np.degrees(angles(x, field.peaks())).max() > 60  # starts spread out
    x = _run(field, x, 600, 0.01, 1.0)
    deg = np.degrees(angles(x, field.peaks())).ravel()
    assert deg.max() < 1.5 and deg.min() < 0.1
    assert field.value(x).min() > np.cos(np.radians(1.5))


@pytest.mark.parametrize("seed", range(5))
def test_hotspot_capture_with_24_satellites(seed):
    quakes = load_earthquakes().select(["Valdivia", "Great Alaska", "Sumatra", "Tohoku"])
    field = SeismicField.from_catalog(quakes, radius=R_M, width_deg=15.0)
    x = random_on_sphere(24, np.random.default_rng(seed), R_M)
    before = (capture_errors_km(x, field.peaks()) <= 150.0).sum()
    x = _run(field, x, 300, 50e3, R_M, lmate_radius=6000e3)  # 50 km steps, links up to 6000 km
    err = capture_errors_km(x, field.peaks())
    captured = err <= 150.0
    assert captured.sum() >= 3 > before, err
    assert err[captured].mean() < 60.0


def test_field_values_and_errors():
    quakes = load_earthquakes()
    field = SeismicField.from_catalog(quakes, radius=2.0)
    v = field.value(field.peaks())
    far = field.value(latlon_to_xyz([20.0], [0.0], 2.0))  # Sahara, far from every epicentre
    assert v.min() > 8.0 and far[0] < 1e-3
    # Only direction matters: the same directions on another sphere give the same values.
    assert np.allclose(field.value(5 * field.peaks()), v)
    with pytest.raises(BmoInputError, match="seismic.width_deg: expected a number > 0"):
        SeismicField([0.0], [0.0], width_deg=-1)
    with pytest.raises(BmoInputError, match="north_pole.radius"):
        NorthPoleField(0.0)
