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


def test_stop_power_fields_round_trip_json_and_geojson():
    t = make_trip()
    t.charger_sites = {3: {"name": "Here", "site_kw": 150.0, "stalls": 8, "power_cap_kw": None, "network": "Ionity",
                           "connectors": ["CCS2"], "station_id": "FRIONE123"}}
    t.charge_power = {4: {"car_peak_kw": 140.0, "car_avg_kw": 120.5}}
    first, second = t.charges()
    assert first["car_peak_kw"] is None and first["car_avg_kw"] is None and "station_id" not in first
    assert second["station_id"] == "FRIONE123" and second["network"] == "Ionity"
    assert second["car_peak_kw"] == 140.0 and second["car_avg_kw"] == 120.5
    d = json.loads(t.to_json())
    back = Trip.from_dict(d)
    assert back.to_dict() == t.to_dict() and back.charges() == t.charges()
    props = t.to_geojson()["features"][2]["properties"]
    assert props["station_id"] == "FRIONE123" and props["network"] == "Ionity" and props["car_peak_kw"] == 140.0
    assert props["car_avg_kw"] == 120.5 and props["power_cap_kw"] is None


def test_cli_charge_line_names_operator_and_car_power():
    from vega_core.planners.cli import charge_line

    c = {"name": "Aire", "network": "Ionity", "stalls": 6, "site_kw": 350.0, "car_peak_kw": 209.4,
         "car_avg_kw": 170.2, "soc_in_pct": 10.0, "soc_out_pct": 40.0, "dwell_min": 12.5}
    line = charge_line(c, "Aire")
    assert line == ("charge at Aire (Ionity), 6 stalls: car gets 209 kW (site 350 kW, avg 170 kW): 10.0% -> 40.0% "
                    "(12.5 min)")
    old = {**c, "network": None, "car_peak_kw": None, "car_avg_kw": None}  # a trip not re-simulated
    assert charge_line(old, "Aire") == "charge at Aire, 6 stalls, 350 kW: 10.0% -> 40.0% (12.5 min)"
