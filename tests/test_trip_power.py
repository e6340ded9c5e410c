"""What a trip says about each charging stop on France's every-network list (``fr --chargers all``): the site
(operator, station id) and the power the car actually reaches there, from the plan's own charging table."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vega_core.energy import charging
from vega_core.planners.options import PlanOptions
from vega_core.planners.trip import Trip


@pytest.fixture(scope="module")
def fr_all(mirror):
    from vega_core.graph.build import load_region

    return load_region("fr", chargers="all", quiet=True)


@pytest.fixture(scope="module")
def trip(fr_all):
    from vega_core.planners.api import plan, resolve_endpoint

    a, _ = resolve_endpoint(fr_all, "Paris")
    b, _ = resolve_endpoint(fr_all, "Lyon")
    # a filter that sends the car to sites slower than its curve, so the site caps it at some stops
    return plan(fr_all, a, b, "optimal", None, PlanOptions(networks=("Power Dot",)))


def test_each_stop_has_site_and_car_power(fr_all, trip):
    from vega_core.vehicles.load import load_vehicle

    vp = load_vehicle(None)
    stops = trip.charges()
    assert trip.feasible and stops
    for c in stops:
        s = fr_all.charger_site_of_node[c["node"]]
        assert c["station_id"] == fr_all.charger_station_id[s] and c["station_id"]
        assert c["network"] == "Power Dot"
        cap = min(x for x in (c["site_kw"], vp.dc_max_kw or np.inf) if x)
        assert 0 < c["car_avg_kw"] <= c["car_peak_kw"] + 1e-9 <= cap + 1e-6
        # avg = energy into the battery over the charging minutes (the dwell less the stop overhead)
        energy = (c["soc_out_pct"] - c["soc_in_pct"]) / 100.0 * vp.battery_kwh
        minutes = c["dwell_min"] - trip.options["stop_overhead_min"]
        assert c["car_avg_kw"] == pytest.approx(energy / (minutes / 60.0), rel=1e-9)
    assert any(c["car_peak_kw"] == pytest.approx(c["site_kw"]) for c in stops), "no stop capped by its site"


def test_peak_is_the_highest_power_of_the_table(fr_all, trip):
    from vega_core.planners.simulate import charging_table
    from vega_core.vehicles.load import load_vehicle

    vp = load_vehicle(None)
    table = charging_table(fr_all, vp, PlanOptions())
    for c in trip.charges():
        socs = np.linspace(c["soc_in_pct"], c["soc_out_pct"], 50)
        p = [table.power_kw_at(c["node"], float(b), vp.battery_kwh) for b in socs]
        assert max(p) <= c["car_peak_kw"] + 1e-6 and max(p) >= c["car_peak_kw"] - 1.0
        # the same model: minutes from the power curve = the table's minutes
        fine = np.linspace(c["soc_in_pct"], c["soc_out_pct"], 2001)
        pw = np.array([table.power_kw_at(c["node"], float(b), vp.battery_kwh) for b in fine])
        minutes = float(np.sum(np.diff(fine) * 60.0 * vp.battery_kwh / 100.0 / (0.5 * (pw[1:] + pw[:-1]))))
        assert minutes == pytest.approx(table.charge_time_min(c["node"], c["soc_in_pct"], c["soc_out_pct"]),
                                        rel=2e-3)


def test_json_round_trip_and_geojson_keep_the_power(trip):
    d = json.loads(trip.to_json())
    assert {"station_id", "car_peak_kw", "car_avg_kw", "network"} <= set(d["charges"][0])
    back = Trip.from_dict(d)
    assert back.to_dict()["charges"] == d["charges"]
    assert back.metrics() == pytest.approx(d["metrics"])
    pts = [f["properties"] for f in trip.to_geojson()["features"][1:]]
    assert [p["car_peak_kw"] for p in pts] == [c["car_peak_kw"] for c in trip.charges()]
    assert all(p["station_id"] and p["network"] for p in pts)


def test_stop_power_on_a_capped_and_an_uncapped_site():
    from vega_core.planners.simulate import stop_power

    curve = charging.DEFAULT_CHARGING_CURVE
    table = charging.site_charging(np.array([50.0, 350.0]), 75.0, curve, None, True)
    slow = stop_power(table, 0, 75.0, 20.0, 60.0, table.charge_time_min(0, 20.0, 60.0))
    assert slow["car_peak_kw"] == pytest.approx(50.0) and slow["car_avg_kw"] == pytest.approx(50.0, rel=1e-3)
    fast = stop_power(table, 1, 75.0, 10.0, 50.0, table.charge_time_min(1, 10.0, 50.0))
    peak = float(np.max(charging.power_kw(curve, 75.0, np.linspace(10.0, 50.0, 4001))))
    assert fast["car_peak_kw"] == pytest.approx(peak, rel=1e-6) and 100.0 < fast["car_avg_kw"] < peak
    assert stop_power(table, 1, 75.0, 50.0, 50.0, 0.0) == {"car_peak_kw": None, "car_avg_kw": None}


def test_cli_itinerary_prints_operator_and_car_power(mirror, capsys):
    from vega_core.cli import main

    rc = main(["plan", "--region", "fr", "--chargers", "all", "--from", "Paris", "--to", "Lyon", "--planner",
               "optimal", "--networks", "Ionity"])
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if ln.strip().startswith("charge at")]
    assert rc == 0 and lines
    assert all("(Ionity)" in ln and "car gets" in ln and "(site " in ln and " kW" in ln for ln in lines), lines
