"""Trip metrics, charging-stop grouping and exports, on a hand-made step list."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest

from vega_core.planners.trip import Step, Trip


def make_trip():
    steps = [
        Step("move", 1, 45.1, 2.0, 10.0, 100.0, 1.5, 0.1, 78.0),
        Step("charge", 1, 45.1, 2.0, 0.0, 0.0, 0.0, 0.05, 80.0),
        Step("move", 2, 45.2, 2.0, 20.0, 80.0, 3.0, 0.25, 76.0),
        Step("move", 3, 45.3, 2.0, 5.0, 100.0, 0.75, 0.05, 75.0),
        Step("charge", 3, 45.3, 2.0, 0.0, 0.0, 0.0, 0.1, 80.0),
        Step("charge", 3, 45.3, 2.0, 0.0, 0.0, 0.0, 0.0, 80.0),
        Step("move", 4, 45.4, 2.0, 15.0, 100.0, 2.25, 0.15, 77.0),
    ]
    return Trip("astar", "test", {"name": "car"}, True, {"lat": 45.0, "lon": 2.0, "node": 0},
                {"lat": 45.4, "lon": 2.0, "node": 4}, 80.0, steps, planning_s=0.5, charger_names={3: "Here"})


def test_metrics_add_up():
    m = make_trip().metrics()
    assert m["distance_km"] == pytest.approx(50.0)
    assert m["driving_h"] == pytest.approx(0.55)
    assert m["charging_h"] == pytest.approx(0.15)
    assert m["total_h"] == pytest.approx(0.70)
    assert m["energy_kwh"] == pytest.approx(7.5)
    assert m["intensity_wh_per_km"] == pytest.approx(150.0)
    assert m["min_soc_pct"] == pytest.approx(75.0)
    assert m["charging_stops"] == 2
    assert m["avg_dwell_min"] == pytest.approx((3.0 + 6.0) / 2)
    assert m["planning_s"] == 0.5


def test_charging_stops_group_consecutive_actions():
    c = make_trip().charges()
    assert [x["node"] for x in c] == [1, 3]
    assert c[0]["soc_in_pct"] == 78.0 and c[0]["soc_out_pct"] == 80.0
    assert c[1]["soc_in_pct"] == 75.0 and c[1]["dwell_min"] == pytest.approx(6.0) and c[1]["name"] == "Here"


def test_exports():
    t = make_trip()
    d = json.loads(t.to_json())
    assert d["steps"][1]["action"] == "charge" and "reason" not in d
    g = t.to_geojson()
    line = g["features"][0]
    assert len(line["geometry"]["coordinates"]) == 5 == len(line["properties"]["soc_pct"])
    assert line["properties"]["soc_pct"] == [80.0, 80.0, 76.0, 80.0, 77.0]  # after charging at the vertex
    assert len(g["features"]) == 3
    root = ET.fromstring(t.to_gpx())
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    assert len(root.findall(".//g:trkpt", ns)) == 5 and len(root.findall("g:wpt", ns)) == 2
    t.feasible, t.reason = False, "why"
    assert t.to_dict()["reason"] == "why"
    assert t.nodes == [0, 1, 2, 3, 4]
