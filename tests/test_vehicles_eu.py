"""Issue 27, items 5 and 6: the TUM drives' BMW i3 60 Ah and the European presets, on the mirror's real data.

- ``bmw i3 60 ah`` is the EPA MY 2015 "I3 BEV" coast-down with the chargeprice 60 Ah battery;
- every European preset loads by name, has the European plugs (CCS2 + Type 2), a plausible mass and battery and
  its rating; the road-load rule is the same for all (one car recomputed from its open-ev-data row by hand);
- the EPA-tested library is unchanged (count, known values, and every old record byte for byte).
"""

from __future__ import annotations

import json
import statistics

import pytest

from vega_core.vehicles.library import catalog, load_library, resolve
from vega_core.vehicles.load import load_vehicle
from vega_core.vehicles.roadload import LB_KG, fit_roadload

EU_KEYS = (
    "renault-megane-e-tech-ev60-eu-2024", "renault-5-e-tech-52-kwh-eu-2024", "peugeot-e-208-50-kwh-eu-2023",
    "peugeot-e-208-51-kwh-eu-2024", "peugeot-e-2008-50-kwh-eu-2023", "peugeot-e-2008-51-kwh-eu-2024",
    "fiat-500e-42-kwh-eu-2024", "dacia-spring-26-8-kwh-eu-2024", "volkswagen-id-3-pro-58-kwh-eu-2024",
    "skoda-enyaq-80-eu-2024", "mg-mg4-long-range-64-kwh-eu-2024", "tesla-model-3-rwd-eu-2024",
    "tesla-model-3-long-range-awd-eu-2024", "tesla-model-y-long-range-rwd-eu-2024",
    "tesla-model-y-long-range-awd-eu-2024",
)

#: sha256 of the 136 presets of the library before issue 27 (commit 9a191af), JSON sorted by key
OLD_LIBRARY_SHA256 = "446c8534161b38d18b0f2cc3642c5a91f3a152b8cdc12dcf4142c5b15df564a5"


@pytest.fixture(scope="module")
def src(mirror):
    from vega_core.vehicles.sources import load_sources

    return load_sources()


@pytest.fixture(scope="module")
def records():
    return {p["key"]: p for p in load_library()["presets"]}


# ---------------------------------------------------------------------------------------------- BMW i3 60 Ah
def test_bmw_i3_60_ah_is_the_epa_2015_row(src, records):
    e = resolve("bmw i3 60 ah")
    assert e.key == "bmw-i3-60-ah-2015" and e.model_year == 2015 and e.drivetrain == "RWD"
    assert load_vehicle("bmw i3 60 ah") == e.vehicle and load_vehicle("BMW i3 60 Ah (2015)") == e.vehicle
    row = next(r for r in src.epa if r.model_year == 2015 and r.model == "I3 BEV")
    assert (row.a_lbf, row.b_lbf_mph, row.c_lbf_mph2, row.etw_lb) == (22.9, 0.346, 0.01626, 3125.0)
    p = records[e.key]
    assert p["fit"]["epa_abc"] == [22.9, 0.346, 0.01626] and p["fit"]["n_rows"] == 1
    epa = [s for s in p["sources"] if s.get("source") == "vehicles-epa"]
    assert [s["row"] for s in epa] == [row.line] and "15tstcar.csv" in epa[0]["key"]
    fit = fit_roadload(22.9, 0.346, 0.01626, 3125.0 * LB_KG)
    v = e.vehicle
    assert v.m_kg == round(3125.0 * LB_KG, 1) and v.Crr == fit.Crr
    assert v.Cd * v.A_m2 == pytest.approx(fit.CdA_m2, rel=1e-12)
    # battery, DC maximum and curve: one chargeprice record (60 Ah: 18.8 kWh usable), CCS
    cp = [s for s in p["sources"] if s.get("source") == "charging-chargeprice" and "battery_kwh" in s["fields"]]
    assert cp and cp[0]["row"] == "e67dc450-d658-4bee-bd0f-a750d445b2f9"
    assert v.battery_kwh == 18.8 and v.dc_max_kw == 47.0 and p["charge_curve_kind"] == "measured"
    assert v.connectors == ("CCS1", "Type 1 (AC)")  # the EPA (US) car; CCS2 + Type 2 in Europe by the market rule
    from vega_core.vehicles.connectors import accepted_connectors

    assert accepted_connectors(e, "fr") == ("CCS2", "Type 2 (AC)")
    assert "60 Ah" in p["note"] and "2014-2016" in p["note"]
    listed = [x.key for x in catalog()]
    assert "bmw-i3-60-ah-2015" in listed and resolve("bmw i3s").key == "bmw-i3s-120-ah-2020"


# ---------------------------------------------------------------------------------------------- European presets
def test_every_european_preset_loads_with_european_plugs(records):
    eu = [k for k, p in records.items() if p.get("market") == "europe"]
    assert tuple(eu) == EU_KEYS
    for q, key in [("renault 5", "renault-5-e-tech-52-kwh-eu-2024"), ("megane", "renault-megane-e-tech-ev60-eu-2024"),
                   ("peugeot e-208 2023", "peugeot-e-208-50-kwh-eu-2023"), ("e-208", "peugeot-e-208-51-kwh-eu-2024"),
                   ("e-2008 2023", "peugeot-e-2008-50-kwh-eu-2023"), ("dacia spring", "dacia-spring-26-8-kwh-eu-2024"),
                   ("id.3", "volkswagen-id-3-pro-58-kwh-eu-2024"), ("skoda enyaq", "skoda-enyaq-80-eu-2024"),
                   ("mg4", "mg-mg4-long-range-64-kwh-eu-2024"), ("fiat 500e eu", "fiat-500e-42-kwh-eu-2024"),
                   ("model 3 eu rwd", "tesla-model-3-rwd-eu-2024"), ("model y eu awd", "tesla-model-y-long-range-awd-eu-2024")]:
        assert resolve(q).key == key, q
    for key in EU_KEYS:
        e, p = resolve(key), records[key]
        v = load_vehicle(key)
        assert v == e.vehicle and v.connectors == ("CCS2", "Type 2 (AC)"), key
        assert 1000 <= v.m_kg <= 2400 and 20 <= v.battery_kwh <= 80 and 30 <= v.dc_max_kw <= 250, key
        assert 0.5 <= v.Cd * v.A_m2 <= 0.9 and v.charge_curve and v.charger_efficiency == 0.86, key
        assert 200 <= p["rating"]["range_km"] <= 750 and p["rating"]["src_file"].startswith("src/"), key
        assert not [s for s in p["sources"] if s.get("source") == "vehicles-epa"], key
        assert any(s.get("rule", "").startswith("road load (European") for s in p["sources"]), key
    # the names of the EPA cars still resolve as before (their model default stays the EPA preset)
    assert resolve("model 3").key == "tesla-model-3-long-range-awd-2024" and resolve("fiat 500e").key == "fiat-500e-2024"
    assert resolve("tesla model y").key == "tesla-model-y-long-range-awd-2024"


def test_the_rule_is_applied_identically(src, records):
    """One rule for all: the constants are the medians of the EPA presets, and one car (the Renault 5) recomputed
    by hand from its open-ev-data row gives its preset's road load."""
    lib = load_library()
    rule = lib["rules"]["eu_roadload"]
    epa = [p for p in lib["presets"] if p.get("market") != "europe"]
    assert rule["crr"] == round(statistics.median(p["vehicle"]["Crr"] for p in epa), 6) and rule["n_crr"] == len(epa)
    dims = [p for p in epa if p["area_rule"] == "0.8 x width x height"]
    assert rule["cd_default"] == round(statistics.median(p["CdA_m2"] / p["A_m2"] for p in dims), 4)
    ratio = [p["CdA_m2"] / p["A_m2"] / p["cd_published"] for p in dims if p["cd_published"]]
    assert rule["cd_published_factor"] == round(statistics.median(ratio), 4) and len(ratio) >= 10
    row = next(r for r in src.oed if r.src_file == "src/renault/5_e_tech/2024/5_e_tech.json")
    assert (row.curb_kg, row.width_mm, row.height_mm, row.drag_cd, row.wltp_range_km) == (1500, 1770, 1500, None, 400)
    v = load_vehicle("renault-5-e-tech-52-kwh-eu-2024")
    assert v.m_kg == round(1500 + 300 * LB_KG, 1) and v.Crr == rule["crr"]
    assert v.A_m2 == pytest.approx(0.80 * 1.770 * 1.500, abs=1e-4) and v.Cd == pytest.approx(rule["cd_default"], abs=1e-9)
    assert (v.eta, v.mu, v.P_aux_w) == (0.888, 0.87, 1046.0)  # the one-motor drivetrain rule
    # a published Cd is scaled by the same factor for every car that has one (the Model 3)
    m3 = load_vehicle("tesla-model-3-rwd-eu-2024")
    assert m3.Cd == pytest.approx(0.219 * rule["cd_published_factor"], abs=1e-4)
    # the same Crr and no per-car factor: every European preset's Crr is the rule's, every Cd one of two values
    cds = set()
    for key in EU_KEYS:
        p = records[key]
        assert p["vehicle"]["Crr"] == rule["crr"], key
        rr = p["roadload_rule"]
        assert p["vehicle"]["m_kg"] == round(rr["curb_kg"] + rule["load_allowance_kg"], 1), key
        assert p["A_m2"] == round(0.80 * rr["width_mm"] * rr["height_mm"] / 1e6, 4), key
        x = p["vehicle"]["Cd"] / (p["cd_published"] or 1.0)  # the default Cd, or published Cd x the factor
        cds.add(min((rule["cd_default"], rule["cd_published_factor"]), key=lambda c: abs(c - x)))
        assert min(abs(x - rule["cd_default"]), abs(x - rule["cd_published_factor"])) < 5e-4, key
    assert cds == {rule["cd_default"], rule["cd_published_factor"]}


def test_existing_vehicles_are_unchanged(records):
    """The 136 EPA presets of before issue 27 and the two shipped ones: same count, same order, same values."""
    lib = [e for e in catalog() if not e.shipped]
    old = [e for e in lib if e.info.get("market") != "europe" and e.key != "bmw-i3-60-ah-2015"]
    assert len(old) == 136 and len(lib) == 152 and [e.key for e in lib[:136]] == [e.key for e in old]
    v = load_vehicle("ioniq 5")
    assert v.name == "Hyundai Ioniq 5 Long Range RWD (2022)" and v.battery_kwh == 72.6 and v.dc_max_kw == 232.0
    i3s = records["bmw-i3s-120-ah-2020"]
    assert i3s["fit"]["epa_abc"] == [29.0, 0.297, 0.0178] and i3s["vehicle"]["m_kg"] == round(3375 * LB_KG, 1)
    assert load_vehicle("model3-pino").Cd == 0.235
    # every record of the library before issue 27 (136 EPA presets, commit 9a191af) is the same JSON as it was:
    # their sha256, sorted by key, taken from that commit's assets/vehicles/library.json
    import hashlib

    old = sorted((r for r in records.values() if "market" not in r and r["key"] != "bmw-i3-60-ah-2015"),
                 key=lambda r: r["key"])
    assert len(old) == 136
    assert hashlib.sha256(json.dumps(old, sort_keys=True).encode()).hexdigest() == OLD_LIBRARY_SHA256
