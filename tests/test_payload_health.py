"""Payload and battery health (issue 27, item 3): trip options applied to the vehicle in one place
(:func:`vega_core.planners.simulate.vehicle_conditions`), in the API, the CLI and the batch (real data)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from vega_core.batch.pairs import pair_from_record
from vega_core.planners.api import plan
from vega_core.planners.options import PlanOptions
from vega_core.planners.simulate import conditions, vehicle_conditions
from vega_core.vehicles.load import load_vehicle


@pytest.mark.parametrize("kw", [{"payload_kg": -1.0}, {"payload_kg": 2000.5}, {"battery_health_pct": 49.0},
                                {"battery_health_pct": 100.5}, {"payload_kg": float("nan")},
                                {"battery_health_pct": "90"}])
def test_implausible_payload_or_health_is_refused(kw):
    with pytest.raises(ValueError):
        PlanOptions(**kw)


def test_vehicle_conditions_adds_the_payload_and_scales_the_battery_once():
    car = load_vehicle(None)
    o = PlanOptions(payload_kg=300.0, battery_health_pct=85.0, ambient_c=-5.0)
    v = vehicle_conditions(car, o)
    assert v.m_kg == pytest.approx(car.m_kg + 300.0)
    assert v.battery_kwh == pytest.approx(car.battery_kwh * 0.85)
    assert v.P_aux_w > car.P_aux_w  # the heater at -5 deg C
    again = vehicle_conditions(v, o)
    assert again is v  # applied once, however often a caller conditions it
    assert vehicle_conditions(car, PlanOptions()) is car
    assert vehicle_conditions(v, PlanOptions(payload_kg=300.0, battery_health_pct=85.0)).m_kg == \
        pytest.approx(v.m_kg + 300.0)  # other options: applied to what it is given


def test_payload_costs_energy_and_a_worn_battery_costs_stops(graph_fr):
    s, _ = graph_fr.nearest_node(48.86, 2.35)  # Paris
    t, _ = graph_fr.nearest_node(43.60, 1.44)  # Toulouse
    car = load_vehicle(None)
    base = plan(graph_fr, int(s), int(t), "optimal", car, PlanOptions()).metrics()
    heavy = plan(graph_fr, int(s), int(t), "optimal", car, PlanOptions(payload_kg=500.0)).metrics()
    worn = plan(graph_fr, int(s), int(t), "optimal", car, PlanOptions(battery_health_pct=70.0))
    assert heavy["energy_kwh"] > base["energy_kwh"] * 1.02
    assert worn.feasible and worn.metrics()["charging_stops"] >= base["charging_stops"]
    assert worn.metrics()["total_h"] >= base["total_h"] - 1e-9
    assert worn.options["battery_health_pct"] == 70.0 and worn.options["payload_kg"] == 0.0
    g2, v2 = conditions(graph_fr, car, PlanOptions(payload_kg=500.0))
    assert v2.m_kg == pytest.approx(car.m_kg + 500.0)


def test_cli_and_batch_take_payload_and_health(mirror, tmp_path):
    env = {"VEGA_MIRROR": str(mirror), "PATH": ""}
    import os

    env = {**os.environ, **env}
    bad = subprocess.run([sys.executable, "-m", "vega_core.cli", "plan", "--region", "fr", "--from", "Paris", "--to",
                          "Orleans", "--payload-kg", "2500"], capture_output=True, text=True, env=env)
    assert bad.returncode == 2 and "payload 2500 kg" in bad.stderr
    ok = subprocess.run([sys.executable, "-m", "vega_core.cli", "plan", "--region", "fr", "--from", "Paris", "--to",
                         "Orleans", "--planner", "optimal", "--payload-kg", "250", "--battery-health", "90", "--json"],
                        capture_output=True, text=True, env=env)
    assert ok.returncode == 0, ok.stderr
    trip = json.loads(ok.stdout)
    trip = trip[0] if isinstance(trip, list) else trip
    opts = trip.get("options") or next(iter(trip.values()))["options"]
    assert opts["payload_kg"] == 250.0 and opts["battery_health_pct"] == 90.0
    p = pair_from_record({"from": "Paris", "to": "Lyon", "payload_kg": "120", "battery_health": 88}, "r1")
    assert not p.error and p.options == {"payload_kg": 120.0, "battery_health_pct": 88.0}
