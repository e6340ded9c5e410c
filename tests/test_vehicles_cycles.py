"""EPA cycle simulation (closed form at constant speed, kinetic-energy bookkeeping), ``vega vehicles`` commands
and planning with a library car. Real data: the mirror's EPA cycles and vehicle sources."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vega_core.cli import main
from vega_core.vehicles.cycles import M_PER_MILE, load_cycle, make_cycle, simulate_cycle
from vega_core.vehicles.load import load_vehicle

CAR = load_vehicle("model3-factory").with_(charger_efficiency=0.9)


def test_constant_speed_cycle_matches_the_closed_form():
    v, T = 25.0, 600.0
    cyc = make_cycle("const", np.arange(0.0, T + 1.0), np.full(int(T) + 1, v))
    r = simulate_cycle(CAR, cyc)
    f_road = CAR.Crr * CAR.m_kg * 9.81 + 0.5 * 1.225 * CAR.Cd * CAR.A_m2 * v**2  # N
    e_kwh = (f_road * v / CAR.eta + CAR.P_aux_w) * T / 3.6e6
    assert r.distance_m == pytest.approx(v * T)
    assert r.battery_kwh == pytest.approx(e_kwh, rel=1e-12)
    assert r.wall_kwh == pytest.approx(e_kwh / 0.9, rel=1e-12)
    assert r.battery_kwh_per_100mi == pytest.approx(100 * e_kwh / (v * T / M_PER_MILE), rel=1e-12)
    # a 3 % grade adds m g sin(alpha) v / eta; the test auxiliary load replaces P_aux
    up = simulate_cycle(CAR, make_cycle("up", cyc.t_s, cyc.v_ms, np.full_like(cyc.v_ms, 0.03)), aux_w=250.0)
    sin_a = 0.03 / np.sqrt(1 + 0.03**2)
    assert up.battery_kwh == pytest.approx(((f_road + CAR.m_kg * 9.81 * sin_a) * v / CAR.eta + 250.0) * T / 3.6e6,
                                           rel=1e-12)


def test_accelerate_and_brake_book_the_kinetic_energy():
    # 0 -> 20 m/s -> 0 at 1 m/s^2: with eta = mu = 1 the kinetic energy comes back, with mu = 0 it is lost
    t = np.arange(0.0, 41.0)
    v = np.concatenate([np.arange(0.0, 21.0), np.arange(19.0, -1.0, -1.0)])
    cyc = make_cycle("ramp", t, v)
    ideal = simulate_cycle(CAR.with_(eta=1.0, mu=1.0), cyc, aux_w=0.0)
    lossy = simulate_cycle(CAR.with_(eta=1.0, mu=0.0), cyc, aux_w=0.0)
    ke_kwh = 0.5 * CAR.m_kg * 20.0**2 / 3.6e6
    assert lossy.regen_kwh == 0.0 and ideal.regen_kwh == pytest.approx(lossy.traction_kwh - ideal.battery_kwh)
    assert lossy.battery_kwh - ideal.battery_kwh == pytest.approx(ideal.regen_kwh)
    # braking 20 -> 0 m/s at 1 m/s^2 covers 200 m: rolling takes Crr m g 200 J, drag 1/2 rho Cd A int v^3 dt
    loss_kwh = (CAR.Crr * CAR.m_kg * 9.81 * 200.0 + 0.5 * 1.225 * CAR.Cd * CAR.A_m2 * 20.0**4 / 4) / 3.6e6
    assert ideal.regen_kwh == pytest.approx(ke_kwh - loss_kwh, rel=2e-3)
    with pytest.raises(ValueError):
        make_cycle("bad", [0.0, 0.0], [1.0, 1.0])


def test_epa_cycles_are_the_mirrors(mirror):
    udds, hwfet = load_cycle("udds"), load_cycle("hwfet")
    assert udds.duration_s == 1369 and udds.distance_m / M_PER_MILE == pytest.approx(7.45, abs=0.01)
    assert hwfet.duration_s == 765 and hwfet.distance_m / M_PER_MILE == pytest.approx(10.26, abs=0.01)
    assert not udds.grade.any() and not hwfet.grade.any()


def _run(capsys, *argv) -> str:
    assert main(list(argv)) == 0
    return capsys.readouterr().out


def test_vehicles_cli_list_show_validate(mirror, capsys, tmp_path):
    from vega_core.vehicles.library import SUMMARY_KEYS

    rows = json.loads(_run(capsys, "vehicles", "list", "--json"))
    lib = [r for r in rows if r["model_year"]]
    assert len({(r["make"], r["model"]) for r in lib}) >= 60
    assert all(set(SUMMARY_KEYS) <= set(r) and r["charge_curve"] for r in rows)
    assert all(r[k] is not None for r in lib for k in SUMMARY_KEYS if k not in ("variant",))
    show = json.loads(_run(capsys, "vehicles", "show", "ioniq 5", "--json"))
    assert show["key"] == "hyundai-ioniq-5-long-range-rwd-2022" and show["B_kwh"] == 72.6
    assert {"vehicles-epa", "charging-chargeprice"} <= {s.get("source") for s in show["sources"]}
    assert "vehicles-epa" in _run(capsys, "vehicles", "show", "ioniq 5")  # the table prints its sources
    searched = json.loads(_run(capsys, "vehicles", "list", "--search", "model y", "--json"))
    assert searched and all("Model Y" in r["name"] for r in searched)
    out = tmp_path / "vehicles.md"
    _run(capsys, "vehicles", "validate", "--out", str(out), "--json-out", str(tmp_path / "v.json"))
    data = json.loads((tmp_path / "v.json").read_text())
    assert len(data["rows"]) == len(rows) and data["aux_w"] == 250.0
    for r in data["rows"]:
        for c in ("udds", "hwfet"):
            assert 8.0 < r[f"{c}_battery_kwh_per_100mi"] < 60.0
            assert r[f"{c}_wall_kwh_per_100mi"] == pytest.approx(r[f"{c}_battery_kwh_per_100mi"]
                                                                 / r["charger_efficiency"])
    assert "| `hyundai-ioniq-5-long-range-rwd-2022` |" in out.read_text()
    assert main(["vehicles", "show", "ioniq"]) == 2  # ambiguous: a clear error, exit 2
    assert "ambiguous" in capsys.readouterr().err


def test_plan_with_a_library_car_differs_by_battery_and_curve(graph_fr):
    from vega_core.planners.api import plan_places

    base = plan_places("fr", "Paris", "Toulouse", planner="optimal", vehicle="model3-pino")
    ioniq = plan_places("fr", "Paris", "Toulouse", planner="optimal", vehicle="ioniq 5")
    small = plan_places("fr", "Paris", "Toulouse", planner="optimal", vehicle="chevrolet-bolt-ev-60-kwh-2019")
    assert base.feasible and ioniq.feasible and small.feasible
    assert ioniq.vehicle["name"].startswith("Hyundai Ioniq 5") and ioniq.vehicle["charge_curve"]
    # a 58 kWh, 55 kW car stops more often and charges far longer than a 72.6 kWh, 232 kW one
    m_base, m_ioniq, m_small = base.metrics(), ioniq.metrics(), small.metrics()
    assert m_small["charging_stops"] >= m_ioniq["charging_stops"]
    assert m_small["charging_h"] > 2 * m_ioniq["charging_h"]
    assert m_ioniq["charging_h"] != pytest.approx(m_base["charging_h"], rel=0.02)
