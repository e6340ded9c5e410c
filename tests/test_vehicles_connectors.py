"""Plugs per car (issue 26, part 3, the vehicle side): ``VehicleParams.connectors``, the library's plugs (chargeprice
DC ports or the rule), the market and NACS adapter rules (``accepted_connectors``) and the ``--connectors`` parser.

Only the shipped assets are read (the library, the presets): no graph, no mirror."""

from __future__ import annotations

import json

import pytest

from vega_core.cli import main
from vega_core.energy.physics import VehicleParams
from vega_core.vehicles.connectors import (
    CONNECTORS,
    DC_CONNECTORS,
    NACS_ADAPTER_MAKES,
    accepted_connectors,
    market_of,
    market_version,
    parse_connectors,
)
from vega_core.vehicles.library import catalog, resolve
from vega_core.vehicles.load import load_vehicle

T1, T2 = "Type 1 (AC)", "Type 2 (AC)"


def _plug_sources(e) -> list[dict]:
    return [s for s in e.sources if any("connectors" in f for f in s.get("fields", []))]


def test_every_library_car_has_its_plugs_and_their_source():
    lib = [e for e in catalog() if not e.shipped and e.info.get("market") != "europe"]
    assert len(lib) == 137  # the EPA-tested cars (136 + the BMW i3 60 Ah of issue 27); European ones: test_vehicles_eu
    for e in lib:
        c = e.vehicle.connectors
        assert c and set(c) <= set(CONNECTORS) and len([p for p in c if p in DC_CONNECTORS]) == 1, e.key
        assert "CCS2" not in c and T2 not in c, e.key  # North American (EPA-tested) cars
        assert _plug_sources(e), e.key
        assert (c == ("NACS",)) == (e.make == "Tesla"), e.key
    counts: dict[tuple, int] = {}
    for e in lib:
        counts[e.vehicle.connectors] = counts.get(e.vehicle.connectors, 0) + 1
    assert counts == {("CCS1", T1): 112, ("NACS",): 23, ("CHAdeMO", T1): 2}  # docs/vehicles.md, "Plugs"


def test_nissan_leaf_is_chademo_from_the_data():
    leafs = [e for e in catalog() if e.model == "Leaf"]
    assert len(leafs) == 2
    for e in leafs:
        assert e.vehicle.connectors == ("CHAdeMO", T1)
        src = _plug_sources(e)
        assert any(s.get("source") == "charging-chargeprice" and "chademo" in s["key"] for s in src)
        assert accepted_connectors(e, "us") == ("CHAdeMO", T1)
        assert accepted_connectors(e, "us", adapters=True) == ("CHAdeMO", T1)  # not a CCS1 car: no NACS adapter
        assert accepted_connectors(e, "fr") == ("CHAdeMO", T2)
        assert accepted_connectors(e, "jp") == ("CHAdeMO", T1)


@pytest.mark.parametrize("name", ["tesla model 3", "model3-pino", "model3-factory"])
def test_tesla_model_3_is_nacs_in_the_us_and_ccs2_in_europe(name):
    e = resolve(name)
    assert e.vehicle.connectors == ("NACS",)
    assert load_vehicle(name).connectors == ("NACS",)
    for region in ("us", "us-core", "US", "north-america"):
        assert accepted_connectors(e, region) == ("NACS",)
        assert accepted_connectors(e, region, adapters=True) == ("NACS",)
    assert accepted_connectors(e, "fr") == ("CCS2", T2) == accepted_connectors(e, "DE", adapters=True)
    assert accepted_connectors(e.vehicle, "jp") == ("NACS",)


def test_ioniq_5_is_ccs_and_takes_nacs_with_the_adapter_in_the_us():
    e = resolve("ioniq 5")
    assert e.vehicle.connectors == ("CCS1", T1)
    assert any(s.get("source") == "charging-chargeprice" for s in _plug_sources(e))
    assert accepted_connectors(e, "us") == ("CCS1", T1)
    assert accepted_connectors(e, "us", adapters=True) == ("CCS1", "NACS", T1)
    assert accepted_connectors(e, "fr") == ("CCS2", T2) == accepted_connectors(e, "fr", adapters=True)
    assert accepted_connectors(e, "jp-mlit") == ("CHAdeMO", T1)
    assert accepted_connectors(e, "osm:/tmp/x.osm.pbf") == ("CCS1", T1)  # no market: the car as listed
    # the make from the vehicle's name when only VehicleParams is given; a make not in the list: no adapter
    assert "Hyundai" in NACS_ADAPTER_MAKES and "Tesla" not in NACS_ADAPTER_MAKES
    assert accepted_connectors(e.vehicle, "us", adapters=True) == ("CCS1", "NACS", T1)
    assert accepted_connectors(e.vehicle, "us", adapters=True, make="Fiat") == ("CCS1", T1)
    fiat = resolve("fiat 500e")
    assert accepted_connectors(fiat, "us", adapters=True) == ("CCS1", T1)


def test_unknown_plugs_accept_any_and_markets():
    vp = load_vehicle("model3-pino").with_(connectors=())
    assert accepted_connectors(vp, "fr") == CONNECTORS == accepted_connectors(vp, "us", adapters=True)
    assert market_of("fr") == "europe" and market_of("jp-mlit") == "japan" and market_of("osm:x") is None
    assert market_version(("CCS2", T2), "north-america") == ("CCS1", T1)
    with pytest.raises(ValueError, match=r"unknown region 'mars'.*us, us-core, fr, jp"):
        accepted_connectors(vp, "mars")


def test_parse_connectors_aliases_and_errors():
    assert parse_connectors("CCS2,CHAdeMO") == ("CCS2", "CHAdeMO")
    assert parse_connectors("chademo, ccs2") == ("CCS2", "CHAdeMO")  # the canonical order, whatever the input
    assert parse_connectors("ccs") == ("CCS1", "CCS2") == parse_connectors("Combo")
    assert parse_connectors("combo1") == ("CCS1",) and parse_connectors("CCS Combo 2") == ("CCS2",)
    assert parse_connectors("tesla") == ("NACS",) == parse_connectors("NACS") == parse_connectors("j3400")
    assert parse_connectors("type2,TYPE 1") == (T1, T2) == parse_connectors("Type 1 (AC),mennekes,j1772")
    assert parse_connectors("Type 2 (AC)") == (T2,) and parse_connectors("type-2") == (T2,)
    assert parse_connectors(["nacs", "CCS1", "ccs1"]) == ("CCS1", "NACS")
    with pytest.raises(ValueError, match=r"unknown plug name\(s\) 'GB/T'.*valid: CCS1, CCS2, CHAdeMO, NACS"):
        parse_connectors("CCS2,GB/T")
    with pytest.raises(ValueError, match=r"'schuko', 'xx'.*aliases: .*chademo"):
        parse_connectors("schuko,xx")
    for empty in ("", " , ", None, []):
        with pytest.raises(ValueError, match="no plug given"):
            parse_connectors(empty)


def test_old_vehicle_files_load_and_round_trip_unchanged(tmp_path):
    old = {"name": "old car", "Cd": 0.23, "Crr": 0.0096, "m_kg": 1844.0, "A_m2": 2.22, "P_aux_w": 1046.0,
           "eta": 0.83, "mu": 0.741, "battery_kwh": 75.0, "dc_max_kw": 250.0, "charge_curve": None,
           "charger_efficiency": None}
    f = tmp_path / "old.json"
    f.write_text(json.dumps(old))
    vp = load_vehicle(f)
    assert vp.connectors == () and vp.to_dict() == old  # no new key: the dict it gave before the field
    assert VehicleParams.from_dict(vp.to_dict()) == vp
    (tmp_path / "wrapped.json").write_text(json.dumps({"vehicle": old, "notes": "x"}))
    assert load_vehicle(tmp_path / "wrapped.json") == vp
    assert VehicleParams.from_dict({**old, "connectors": None}) == vp
    # a preset with other parameters keeps its plugs; a file may give its own
    (tmp_path / "p.json").write_text(json.dumps({"preset": "model3-pino", "eta": 0.85}))
    assert load_vehicle(tmp_path / "p.json").connectors == ("NACS",)
    (tmp_path / "c.json").write_text(json.dumps({**old, "connectors": ["Type 2 (AC)", "CCS2"]}))
    c = load_vehicle(tmp_path / "c.json")
    assert c.connectors == ("CCS2", T2) and hash(c) and c != vp
    assert VehicleParams.from_dict(json.loads(json.dumps(c.to_dict()))) == c
    assert c.with_(connectors=["CHAdeMO"]).connectors == ("CHAdeMO",)
    for bad in (["CCS3"], "CCS2", [1], {"a": 1}):
        with pytest.raises(ValueError, match="connectors: .*(unknown plug name|expected a list)"):
            VehicleParams.from_dict({**old, "connectors": bad})
    with pytest.raises(ValueError, match="unknown plug name"):
        vp.with_(connectors=("ccs2",))  # a file holds the exact names (the parser takes aliases)


def test_library_rows_carry_plugs_in_the_vehicle_record():
    from vega_core.vehicles.library import load_library

    lib = load_library()
    assert all(p["vehicle"]["connectors"] for p in lib["presets"]) and lib["build_version"] == 3  # 3: issue 27


def test_vehicles_show_and_list_print_the_plugs(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "300")  # the rich table unwrapped
    assert main(["vehicles", "show", "leaf 40", "--json"]) == 0
    show = json.loads(capsys.readouterr().out)
    assert show["connectors"] == ["CHAdeMO", T1]
    assert main(["vehicles", "show", "ioniq 5"]) == 0
    out = capsys.readouterr().out
    assert "CCS1, Type 1 (AC)" in out and "europe: CCS2, Type 2 (AC)" in out and "NACS with the maker" in out
    assert main(["vehicles", "list", "--search", "leaf"]) == 0  # captured = piped: one vehicle a line
    lines = capsys.readouterr().out.splitlines()
    head = lines[0].split()
    assert head[:3] == ["key", "year", "drive"] and "plugs" in head and len(lines) == 3
    assert all(ln.split()[head.index("plugs")] == "CHAdeMO+T1" for ln in lines[1:])
