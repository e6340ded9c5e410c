"""The vehicle library: A, B, C -> SI, the reviewed joins, name resolution, the vehicle's own charging curve.

Real data: the EPA, open-ev-data and chargeprice files of the mirror (``VEGA_MIRROR``) for the joins; the
library itself is the shipped one (``assets/vehicles/library.json``; ``tests/test_vehicles_shipped.py`` checks
it against a rebuild from the mirror).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from vega_core.energy import charging
from vega_core.energy.physics import G_M_S2, RHO_AIR_KG_M3, VehicleParams
from vega_core.vehicles import roadload
from vega_core.vehicles.join import (
    CpQuery,
    Decision,
    EpaQuery,
    JoinError,
    OedQuery,
    join_all,
    resolve_decision,
)
from vega_core.vehicles.load import load_vehicle


@pytest.fixture(scope="module")
def src(mirror):
    from vega_core.vehicles.sources import load_sources

    return load_sources()


@pytest.fixture(scope="module")
def lib():
    from vega_core.vehicles.library import load_library

    return load_library()


# ---------------------------------------------------------------------------------------------- A, B, C -> SI
def test_abc_to_si_against_hand_computation():
    # 1 lbf = 4.4482216152605 N, 1 mph = 0.44704 m/s
    f0, f1, f2 = roadload.abc_to_si(30.0, 0.2, 0.02)
    assert f0 == pytest.approx(30.0 * 4.4482216152605, rel=1e-12)  # 133.447 N
    assert f1 == pytest.approx(0.2 * 4.4482216152605 / 0.44704, rel=1e-12)  # 1.990 N/(m/s)
    assert f2 == pytest.approx(0.02 * 4.4482216152605 / 0.44704**2, rel=1e-12)  # 0.4452 N/(m/s)^2
    assert (f0, f1, f2) == pytest.approx((133.4466, 1.99008, 0.445170), rel=1e-5)


def test_fit_without_b_is_exact():
    fit = roadload.fit_roadload(30.0, 0.0, 0.02, m_kg=2000.0)
    assert fit.Crr == pytest.approx(133.4466 / (2000.0 * 9.81), rel=1e-5)
    assert fit.CdA_m2 == pytest.approx(2 * 0.445170 / 1.225, rel=1e-5)
    assert fit.rms_residual_n == pytest.approx(0.0, abs=1e-9) and fit.max_residual_n == pytest.approx(0.0, abs=1e-9)


def test_b_term_split_matches_the_hand_projection():
    # on [0, V] the L2 projection of v on {1, v^2} is v ~ 3V/16 + 15 v^2 / (16 V) (normal equations by hand)
    v_hi, m = 30.0, 1800.0
    a, b, c = 25.0, 0.3, 0.018
    f0, f1, f2 = roadload.abc_to_si(a, b, c)
    fit = roadload.fit_roadload(a, b, c, m, v_lo_ms=0.0, v_hi_ms=v_hi)
    assert fit.Crr == pytest.approx((f0 + f1 * 3 * v_hi / 16) / (m * G_M_S2), rel=1e-10)
    assert fit.CdA_m2 == pytest.approx(2 * (f2 + f1 * 15 / (16 * v_hi)) / RHO_AIR_KG_M3, rel=1e-10)
    # residual of v - 3V/16 - 15 v^2/(16V) over [0, V]: mean square V^2/192 (exact integral by hand)
    assert fit.rms_residual_n == pytest.approx(f1 * v_hi * np.sqrt(1 / 192), rel=1e-8)


def test_default_fit_is_least_squares_on_15_to_115_kmh():
    # the Ioniq 5 Long Range RWD 2022 row: an independent dense least-squares fit gives the same Crr and Cd A
    a, b, c, m = 25.158, 0.10857, 0.022881, 4500 * 0.45359237
    fit = roadload.fit_roadload(a, b, c, m)
    v = np.linspace(15 / 3.6, 115 / 3.6, 20001)
    f = a * 4.4482216152605 + b * 4.4482216152605 / 0.44704 * v + c * 4.4482216152605 / 0.44704**2 * v**2
    (alpha, beta), *_ = np.linalg.lstsq(np.stack([np.ones_like(v), v**2], 1), f, rcond=None)
    assert fit.Crr == pytest.approx(alpha / (m * 9.81), rel=1e-5)
    assert fit.CdA_m2 == pytest.approx(2 * beta / 1.225, rel=1e-5)
    assert fit.max_residual_n == pytest.approx(np.max(np.abs(fit.force_n(v) - f)), rel=1e-3)
    assert fit.rel_rms_residual < 0.01 and fit.plausible


def test_implausible_coefficients_are_flagged():
    # the 2024 Mach-E AWD Extended row has C = 0.1847 lbf/mph^2 (ten times its siblings): Cd A ~ 7 m^2
    fit = roadload.fit_roadload(34.24, 0.2943, 0.1847, 5000 * 0.45359237)
    assert not fit.plausible


# ---------------------------------------------------------------------------------------------- joins
def test_join_finds_a_known_car(src):
    rows = EpaQuery("Tesla", "Model 3 Long Range AWD", 2024).match(src.epa)
    assert [r.line for r in rows] == [812] and rows[0].etw_lb == 4250
    d = Decision("Hyundai", "Ioniq 6", "LR AWD", EpaQuery("Hyundai", "Ioniq 6 Long range AWD (18'' Wheels)", 2024),
                 oed=OedQuery("Hyundai", "IONIQ 6", 2024, "AWD"))
    r = resolve_decision(d, src)
    assert r.oed.src_file == "src/hyundai/ioniq_6/2024/ioniq_6_awd.json" and r.oed.batt_net_kwh == 72.6
    cp = CpQuery("Hyundai", "Ioniq 5").match(src.cp)
    assert cp.id == "b58bc94d-d929-ad71-d95b-08b877bf76ba" and cp.measured_curve and cp.usable_kwh == 72.6


def test_join_refuses_an_ambiguous_match(src):
    with pytest.raises(JoinError, match=r"3 records.*trim '50'.*trim '55'.*trim 'quattro'"):
        OedQuery("Audi", "Q8 e-tron", 2024, "").match(src.oed)  # three trims share the empty variant
    with pytest.raises(JoinError, match="configurations"):
        EpaQuery("Hyundai", "Ioniq 5", 2022).match(src.epa)  # RWD and AWD, three ETWs
    with pytest.raises(JoinError, match="2 records"):
        CpQuery("Tesla", "Model X", "Performance").match(src.cp)  # 2019 and 2020 records
    bad = Decision("Audi", "Q8 e-tron", "?", EpaQuery("AUDI", "Q8 e-tron quattro", 2024),
                   oed=OedQuery("Audi", "Q8 e-tron", 2024, ""))
    rep = join_all(src, (bad,))
    assert not rep.resolved and rep.refused[0][0] is bad and "3 records" in rep.refused[0][1]


def test_library_is_complete_and_sourced(lib):
    presets = lib["presets"]
    models = {(p["make"], p["model"]) for p in presets}
    assert len(models) >= 60 and not lib["refused"]
    for want in [("Tesla", "Model 3"), ("Tesla", "Model Y"), ("Tesla", "Model S"), ("Tesla", "Model X"),
                 ("Hyundai", "Ioniq 5"), ("Hyundai", "Ioniq 6"), ("Kia", "EV6"), ("Ford", "Mustang Mach-E"),
                 ("Ford", "F-150 Lightning"), ("Chevrolet", "Bolt EV"), ("Chevrolet", "Equinox EV"),
                 ("Volkswagen", "ID.4"), ("Rivian", "R1T"), ("Rivian", "R1S"), ("Lucid", "Air"),
                 ("Polestar", "Polestar 2"), ("BMW", "i4"), ("BMW", "iX"), ("Nissan", "Leaf"), ("Nissan", "Ariya")]:
        assert want in models, want
    for p in presets:
        eu = p.get("market") == "europe"  # issue 27: European presets, road load by the rule (no EPA row)
        assert 2019 <= p["model_year"] <= 2024 or p["key"] == "bmw-i3-60-ah-2015"  # the TUM i3: EPA MY 2015
        v = VehicleParams.from_dict(p["vehicle"])
        assert v.charge_curve and v.dc_max_kw and v.charger_efficiency
        assert v.Cd * v.A_m2 == pytest.approx(p["CdA_m2"], rel=1e-9)  # the coast-down's (or the rule's) product
        epa = [s for s in p["sources"] if s.get("source") == "vehicles-epa"]
        assert (not epa) if eu else (epa and all(isinstance(s["row"], int) for s in epa))
        assert any("battery_kwh" in s["fields"] for s in p["sources"])
    left = {(x["make"], x["model"]): x["reason"] for x in lib["left_out"]}
    assert "ambiguous" in left[("AUDI", "e-tron S")]
    assert "plug-in hybrid" in left[("BMW", "530e")]


# ---------------------------------------------------------------------------------------------- names
def test_names_resolve_uniquely_or_refuse(lib, tmp_path):
    assert load_vehicle("ioniq 5").name == "Hyundai Ioniq 5 Long Range RWD (2022)"  # the model's default
    assert load_vehicle("IONIQ-5").name == load_vehicle("ioniq 5").name
    assert load_vehicle("id4").battery_kwh == 77.0
    assert load_vehicle("i4 m50 20").name == 'BMW i4 M50 20" (2024)'  # every word: one preset
    assert load_vehicle("kia-ev6-gt-awd-2023").battery_kwh == 77.4  # exact key
    assert load_vehicle("model3-pino").Cd == 0.235 and load_vehicle("Model3-Factory").m_kg == 1844.0
    with pytest.raises(ValueError, match=r"ambiguous.*hyundai-ioniq-5.*hyundai-ioniq-6"):
        load_vehicle("ioniq")
    with pytest.raises(ValueError, match="unknown vehicle"):
        load_vehicle("flux capacitor")
    assert load_vehicle("model 3").name == "Tesla Model 3 Long Range AWD (2024)"  # the model's default
    # a JSON path still works, and a preset with PINO parameters replacing the rule's
    f = tmp_path / "car.json"
    f.write_text(json.dumps(load_vehicle("model3-factory").to_dict()))
    assert load_vehicle(str(f)) == load_vehicle("model3-factory")
    g = tmp_path / "mine.json"
    g.write_text(json.dumps({"preset": "ioniq 5", "eta": 0.8, "mu": 0.65, "P_aux_w": 700.0, "name": "my ioniq"}))
    mine, base = load_vehicle(str(g)), load_vehicle("ioniq 5")
    assert (mine.eta, mine.mu, mine.P_aux_w, mine.name) == (0.8, 0.65, 700.0, "my ioniq")
    assert (mine.Crr, mine.Cd, mine.charge_curve) == (base.Crr, base.Cd, base.charge_curve)


def test_word_prefixes_find_a_vehicle(lib):
    """Issue 29: every query word starts a word of the make, model, variant or key ("BMW i3s" finds the i3s);
    exact keys, model names and whole words still come first; ambiguous and unknown names fail clearly. Since
    issue 27 the library has the BMW i3 60 Ah (model "i3"): "BMW i3" and "i3" are that model's name."""
    from vega_core.vehicles.library import catalog, resolve, search

    assert resolve("BMW i3").key == resolve("i3").key == resolve("bmw i3 60 ah").key == "bmw-i3-60-ah-2015"
    assert resolve("bmw i3s").key == resolve("i3s").key == "bmw-i3s-120-ah-2020"
    assert resolve("bmw i3s 120 ah").key == "bmw-i3s-120-ah-2020"
    assert resolve("ioniq 5").key == "hyundai-ioniq-5-long-range-rwd-2022"  # the model's default, as before
    assert resolve("model 3").key == "tesla-model-3-long-range-awd-2024"
    assert resolve("i4 m50 20").name == 'BMW i4 M50 20" (2024)'  # whole words before prefixes: not "2024"
    assert resolve("hyund ioni 5 long range rwd 2022").key == "hyundai-ioniq-5-long-range-rwd-2022"
    assert resolve("kia-ev6-gt-awd-2023").key == "kia-ev6-gt-awd-2023"  # an exact key
    assert [e.key for e in search("BMW i3")] == ["bmw-i3s-120-ah-2020", "bmw-i3-60-ah-2015"]
    assert {e.key for e in search("ioniq 5")} == {e.key for e in catalog() if e.model == "Ioniq 5"}
    assert {e.key for e in search("model 3")} >= {e.key for e in catalog() if e.model == "Model 3"}
    assert all(e.make == "Tesla" for e in search("tesla mod"))
    with pytest.raises(ValueError, match=r"ambiguous: \d+ matches: .*hyundai-ioniq-5.*hyundai-ioniq-6"):
        resolve("hyundai ioniq")  # words of several models: the candidates, no guess
    with pytest.raises(ValueError, match=r"'tesla mod' is ambiguous: \d+ matches: model3-pino.*tesla-model-y"):
        resolve("tesla mod")
    with pytest.raises(ValueError, match=r"unknown vehicle 'BMW i9'.*close: .*bmw-i"):
        resolve("BMW i9")  # no BMW i9: the closest names
    with pytest.raises(ValueError, match=r"unknown vehicle 'ionik 5'.*close: hyundai-ioniq-5"):
        resolve("ionik 5")
    with pytest.raises(ValueError, match=r"unknown vehicle 'zz top'") as exc:
        resolve("zz top")
    assert "close:" not in str(exc.value)


def test_vehicle_params_curve_fields_roundtrip():
    d = load_vehicle("model3-factory").to_dict()
    assert d["charge_curve"] is None and d["charger_efficiency"] is None
    d.update(charge_curve=[[0, 150], [50, 120], [100, 10]], charger_efficiency=0.9)
    vp = VehicleParams.from_dict(d)
    assert vp.charge_curve == ((0.0, 150.0), (50.0, 120.0), (100.0, 10.0)) and hash(vp)
    assert VehicleParams.from_dict(json.loads(json.dumps(vp.to_dict()))) == vp
    for bad in ([[0, 100]], [[50, 100], [10, 90]], [[0, -5], [100, 10]], "fast"):
        with pytest.raises(ValueError, match="charge_curve"):
            VehicleParams.from_dict({**d, "charge_curve": bad})
    with pytest.raises(ValueError, match="charger_efficiency"):
        VehicleParams.from_dict({**d, "charger_efficiency": 1.5})


# ---------------------------------------------------------------------------------------------- charging
def test_power_curve_to_minutes():
    # constant 100 kW on 80 kWh: 1 % = 0.8 kWh = 0.48 min
    flat = charging.curve_from_power_kw([(0, 100.0), (100, 100.0)], 80.0)
    assert flat.charge_time_min(10, 80) == pytest.approx(70 * 0.48, rel=1e-12)
    # a linear ramp 200 -> 100 kW over 0..50 %: integral of 60 (B/100) ds / P = 60 * 0.8 * 50 ln(2) / 100 min
    ramp = charging.curve_from_power_kw([(0, 200.0), (50, 100.0), (100, 100.0)], 80.0)
    assert ramp.charge_time_min(0, 50) == pytest.approx(60 * 0.8 * 50 * np.log(2) / 100, rel=1e-9)
    assert charging.power_kw(ramp, 80.0, 25.0) == pytest.approx(150.0, rel=1e-3)
    # the same kW curve on a battery twice as big takes twice as long
    big = charging.curve_from_power_kw([(0, 200.0), (50, 100.0), (100, 100.0)], 160.0)
    assert big.charge_time_min(10, 80) == pytest.approx(2 * ramp.charge_time_min(10, 80), rel=1e-12)


def test_charging_table_uses_the_vehicles_own_curve(lib):
    from vega_core.planners.simulate import charging_table
    from vega_core.planners.synthetic import random_graph
    from vega_core.planners.trip import PlanOptions

    g = random_graph(20, seed=3, n_chargers=4)  # every charger rated 250 kW
    node = int(g.charger_node[0])
    ioniq = load_vehicle("ioniq 5")  # measured chargeprice curve, 232 kW peak, 72.6 kWh
    paper = ioniq.with_(charge_curve=None)
    t_own = charging_table(g, ioniq, PlanOptions()).charge_time_min(node, 10.0, 80.0)
    t_paper = charging_table(g, paper, PlanOptions()).charge_time_min(node, 10.0, 80.0)
    expect = charging.curve_from_power_kw(ioniq.charge_curve, ioniq.battery_kwh).charge_time_min(10.0, 80.0)
    assert t_own == pytest.approx(expect, rel=1e-9) and abs(t_own - t_paper) > 1.0
    # its DC maximum caps the curve: a 50 kW car at a 250 kW site takes 70 % x 72.6 kWh / 50 kW at least
    slow = charging_table(g, ioniq.with_(dc_max_kw=50.0), PlanOptions()).charge_time_min(node, 10.0, 80.0)
    assert slow >= 60 * 0.7 * 72.6 / 50.0 - 1e-6 and slow > t_own
    # an explicit curve still wins over the vehicle's own
    other = charging.curve_from_power_kw([(0, 60.0), (100, 60.0)], ioniq.battery_kwh)
    assert charging_table(g, ioniq, PlanOptions(), other).charge_time_min(node, 10, 80) == pytest.approx(
        other.charge_time_min(10, 80))
