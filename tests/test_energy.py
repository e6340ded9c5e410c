"""Hand-checked values of the physics module (the numbers in comments were worked out by hand)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from vega_core.energy import physics
from vega_core.energy.physics import (
    DEFAULT_CHARGING_CURVE,
    PolynomialChargingCurve,
    TabulatedChargingCurve,
    VehicleParams,
    battery_power_w,
    charge_step,
    mechanical_power_w,
    segment_energy_kwh,
    segment_power_w,
    soc_after_move_pct,
    vehicle_battery_power_w,
)
from vega_core.vehicles.load import load_vehicle

PINO = dict(Cd=0.235, Crr=0.00946, m_kg=1977.0, A_m2=2.22, P_aux_w=1046.0, eta=0.830, mu=0.741, battery_kwh=75.0)


def test_presets_match_the_paper():
    p = load_vehicle("model3-pino")
    for k, v in PINO.items():
        assert getattr(p, k) == v
    f = load_vehicle("model3-factory")
    assert (f.m_kg, f.Crr, f.Cd, f.A_m2, f.battery_kwh) == (1844.0, 0.0096, 0.23, 2.22, 75.0)
    # eta, mu, P_aux are not published for the factory car: the PINO values are used (and documented)
    assert (f.eta, f.mu, f.P_aux_w) == (0.830, 0.741, 1046.0)
    assert load_vehicle() == p  # default = paper PINO estimate
    assert set(physics.list_presets()) >= {"model3-pino", "model3-factory"}


def test_vehicle_from_json_file(tmp_path):
    f = tmp_path / "car.json"
    f.write_text(json.dumps({"vehicle": dict(PINO, m_kg=2100.0)}))
    v = load_vehicle(f)
    assert v.m_kg == 2100.0 and v.name == "car"
    with pytest.raises(ValueError, match="unknown vehicle"):
        load_vehicle("no-such-car")
    with pytest.raises(ValueError, match="implausible"):
        VehicleParams(**dict(PINO, eta=1.5))
    with pytest.raises(ValueError, match="unknown vehicle parameter"):
        VehicleParams.from_dict(dict(PINO, wings=2))


def test_mechanical_and_battery_power_by_hand():
    v = load_vehicle()
    # cruise 30 m/s: aero 0.5*1.225*2.22*0.235*27000 = 8627.6 W; rolling 0.00946*1977*9.81*30 = 5504.1 W
    pm = mechanical_power_w(30.0, 0.0, v.Cd, v.Crr, v.m_kg, v.A_m2)
    assert pm == pytest.approx(8627.61 + 5504.12, abs=0.05)
    # traction: 14131.7 / 0.83 + 1046 = 18072.2 W
    assert vehicle_battery_power_w(v, 30.0, 0.0) == pytest.approx(18072.19, abs=0.05)
    # braking at 10 m/s, -1 m/s^2: P_m = 319.54 + 1834.71 - 19770 = -17615.75 W -> -0.741*17615.75 + 1046
    assert vehicle_battery_power_w(v, 10.0, -1.0) == pytest.approx(-12007.27, abs=0.05)
    # standstill: only the aux load
    assert vehicle_battery_power_w(v, 0.0, 0.0) == pytest.approx(1046.0)


def test_battery_power_vectorised_numpy_and_torch():
    v = load_vehicle()
    speeds = np.array([0.0, 10.0, 30.0])
    acc = np.array([0.0, -1.0, 0.0])
    out = vehicle_battery_power_w(v, speeds, acc)
    assert out.shape == (3,)
    assert out == pytest.approx([1046.0, -12007.27, 18072.19], abs=0.05)
    t = battery_power_w(torch.tensor(speeds), torch.tensor(acc), v.Cd, v.Crr, v.m_kg, v.A_m2, v.P_aux_w, v.eta, v.mu)
    assert t.numpy() == pytest.approx(out)


def test_segment_power_and_energy_by_hand():
    v = load_vehicle()
    # 120 km/h = 33.333 m/s: aero 11834.85 W + rolling 6115.69 W -> /0.83 + 1046 = 22673.17 W
    assert segment_power_w(v, 120 / 3.6) == pytest.approx(22673.17, abs=0.05)
    # 100 km at 120 km/h: 3000 s * 22673.17 W = 68.02 MJ = 18.894 kWh (189 Wh/km)
    assert segment_energy_kwh(v, 100.0, 120.0) == pytest.approx(18.8943, abs=1e-3)
    # P_seg equals P_bat at constant speed (a = 0)
    assert segment_power_w(v, 25.0) == pytest.approx(vehicle_battery_power_w(v, 25.0, 0.0))
    # vectorised over edges; energy scales with length
    e = segment_energy_kwh(v, np.array([1.0, 2.0, 100.0]), np.array([120.0, 120.0, 120.0]))
    assert e.shape == (3,) and e[1] == pytest.approx(2 * e[0]) and e[2] == pytest.approx(18.8943, abs=1e-3)


def test_soc_updates():
    assert soc_after_move_pct(80.0, 7.5, 75.0) == pytest.approx(70.0)  # 7.5 kWh = 10 % of 75 kWh
    assert soc_after_move_pct(np.array([50.0, 20.0]), np.array([0.75, 15.0]), 75.0) == pytest.approx([49.0, 0.0])
    assert charge_step(20.0) == 25.0
    assert charge_step(77.0) == 80.0  # capped at 80
    assert charge_step(79.999) == 80.0
    with pytest.raises(ValueError, match="masked"):
        charge_step(80.0)
    with pytest.raises(ValueError, match="masked"):
        charge_step(85.0)


def test_charging_time_paper_values():
    c = DEFAULT_CHARGING_CURVE
    assert c.charge_time_min(20, 80) == pytest.approx(32.4, abs=0.05)  # paper: ~32.4 min
    assert c.charge_time_min(80, 100) == pytest.approx(33.6, abs=0.05)  # paper: ~33.6 min
    # T_cum(5) by hand: 5*0.5123 - 25*0.01889 + 125*5.136e-4 - 625*5.5e-6 + 3125*2.461e-8 = 2.15009
    assert c.cumulative_min(5.0) == pytest.approx(2.15009, abs=1e-5)
    assert c.cumulative_min(0.0) == 0.0
    b = np.linspace(0, 100, 1001)
    assert np.all(np.diff(c.cumulative_min(b)) > 0)  # charging always takes time
    # additivity: 20->50->80 = 20->80
    assert c.charge_time_min(20, 50) + c.charge_time_min(50, 80) == pytest.approx(c.charge_time_min(20, 80))


def test_charging_curve_pluggable():
    lin = PolynomialChargingCurve(w=(0.5, 0, 0, 0, 0), name="linear")
    assert lin.charge_time_min(10, 30) == pytest.approx(10.0)
    tab = TabulatedChargingCurve(soc_pct=(0, 50, 100), minutes=(0, 20, 60))
    assert tab.charge_time_min(25, 75) == pytest.approx(30.0)
    with pytest.raises(ValueError):
        TabulatedChargingCurve(soc_pct=(0, 50, 40), minutes=(0, 1, 2))
