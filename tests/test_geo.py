"""Geography helpers: haversine, named places, per-region projections."""

from __future__ import annotations

import numpy as np
import pytest

from vega_core.geo import PLACES, haversine_km, local_projection
from vega_core.graph import region_projection
from vega_core.places import parse_place


def test_haversine_known_distances():
    # Paris -> Toulouse great circle is about 589 km; one degree of latitude is 111.2 km
    assert haversine_km(48.8566, 2.3522, 43.6047, 1.4442) == pytest.approx(589, abs=3)
    assert haversine_km(0.0, 0.0, 1.0, 0.0) == pytest.approx(111.195, abs=0.01)
    assert haversine_km(10.0, 20.0, 10.0, 20.0) == 0.0
    d = haversine_km(np.zeros(3), np.zeros(3), np.array([0.0, 1.0, 2.0]), np.zeros(3))
    assert d.shape == (3,) and d[2] == pytest.approx(2 * d[1])


def test_parse_place_names_and_coordinates():
    for key in ("san francisco", "new york", "paris", "toulouse", "tokyo", "fukuoka"):
        assert key in PLACES
    assert parse_place("Paris")[2] == "Paris"
    assert parse_place("NYC")[2] == "New York"
    lat, lon, _ = parse_place(" 35.0, 139.5 ")
    assert (lat, lon) == (35.0, 139.5)
    for bad in ("Xyzzyville", "91,0", "1,2,3", "a,b", ""):
        with pytest.raises(ValueError):
            parse_place(bad)


@pytest.mark.parametrize("region,lat,lon", [("us", 37.7749, -122.4194), ("us-core", 40.7128, -74.006),
                                            ("fr", 43.6047, 1.4442), ("jp", 33.5902, 130.4017)])
def test_region_projection_round_trip_and_metric(region, lat, lon):
    p = region_projection(region)
    la = lat + np.array([0.0, 0.1, -0.2])
    lo = lon + np.array([0.0, 0.1, 0.3])
    x, y = p.forward(la, lo)
    assert x.shape == (3,)
    la2, lo2 = p.inverse(x, y)
    np.testing.assert_allclose(la2, la, atol=1e-9)
    np.testing.assert_allclose(lo2, lo, atol=1e-9)
    # planar distance ~ great-circle distance over ~30 km (conformal/equal-area scale error < 2 %)
    d_plane = np.hypot(x[1] - x[2], y[1] - y[2]) / 1000.0
    assert d_plane == pytest.approx(haversine_km(la[1], lo[1], la[2], lo[2]), rel=0.02)


def test_region_projection_of_graph_and_errors(graph_fr):
    assert region_projection(graph_fr).crs == "EPSG:2154"
    with pytest.raises(ValueError, match="no projection"):
        region_projection("mars")
    p = local_projection(47.1, 9.5)
    x, y = p.forward(47.1, 9.5)
    assert abs(float(x)) < 1e-6 and abs(float(y)) < 1e-6
