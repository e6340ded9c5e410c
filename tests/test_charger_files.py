"""Issue 26 item 6: a charger file any user can bring, for any region (``--chargers FILE``), and its bad-input rules.

Real data only: the files are written from the mirror's 2026 EU and US Supercharger lists and the IRVE file, in
VEGA's own schema, the US DOE AFDC station layout and Open Charge Map's POI layout, with a few bad rows added.
"""

from __future__ import annotations

import csv
import gzip
import json
import math

import numpy as np
import pytest

from vega_core.data import charger_files as cf
from vega_core.data.chargers import (
    DEFAULT_CHARGERS,
    load_chargers,
    read_charger_file,
    read_sites_json,
    resolve_chargers,
)
from vega_core.data.irve import CCS2, CHADEMO, NACS, OTHER, TYPE2, TYPE_EF, read_irve
from vega_core.graph import build as gb
from vega_core.graph import load_region

#: the real AFDC export's leading columns (the reader needs a few of them)
AFDC_HEADER = ["Fuel Type Code", "Station Name", "Street Address", "City", "State", "ZIP", "Status Code",
               "Groups With Access Code", "EV Level1 EVSE Num", "EV Level2 EVSE Num", "EV DC Fast Count",
               "EV Network", "Latitude", "Longitude", "ID", "Open Date", "EV Connector Types", "Country",
               "Access Code"]
#: sites of the 2026 EU list's 263 French ones that attach to the fr graph (tests/test_data_irve_graph.py)
SC_FR_ATTACHED = 247
VEGA_HEADER = ["lat", "lon", "name", "network", "kw", "stalls", "connectors", "id"]


def _counts(sites) -> dict:
    return sites.info["file"]["counts"]


def _write_csv(path, header, rows):
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return path


@pytest.fixture(scope="module")
def eu_fr(mirror):
    return read_sites_json(mirror / "chargers/eu_superchargers_2026-08-03.json").in_country("FR")


@pytest.fixture(scope="module")
def us_sc(mirror):
    return json.loads((mirror / "chargers/us_superchargers_2026-07-24.json").read_text())["sites"]


@pytest.fixture(scope="module")
def fr_csv(eu_fr, tmp_path_factory):
    """The 263 French sites of the 2026 EU list in VEGA's CSV schema (ids 'eu:<n>', plugs CCS2)."""
    rows = [[f"{la:.6f}", f"{lo:.6f}", n, "Tesla", f"{k:g}", int(s), "CCS2", f"eu:{i}"]
            for i, (la, lo, n, k, s) in enumerate(zip(eu_fr.lat_deg, eu_fr.lon_deg, eu_fr.name, eu_fr.kw,
                                                      eu_fr.stalls, strict=True))]
    return _write_csv(tmp_path_factory.mktemp("chargers") / "fr_superchargers.csv", VEGA_HEADER, rows)


@pytest.fixture(scope="module")
def graph_file(fr_csv, mirror):
    return load_region("fr", chargers=str(fr_csv), quiet=True)


# ------------------------------------------------------------------------------------------------ VEGA schema
def test_vega_csv_reads_the_real_list_and_counts_every_bad_row(eu_fr, fr_csv, tmp_path):
    s = read_charger_file(fr_csv)
    assert cf.detect_format(fr_csv) == "vega" and len(s) == 263
    assert _counts(s) == {"rows": 263, "sites": 263}
    assert np.array_equal(s.kw, eu_fr.kw) and np.array_equal(s.stalls, eu_fr.stalls)
    assert np.allclose(s.lat_deg, eu_fr.lat_deg, atol=1e-6) and s.name == eu_fr.name
    assert set(s.network) == {"Tesla"} and set(s.connectors.tolist()) == {CCS2} and s.station_id[0] == "eu:0"

    lines = fr_csv.read_text().splitlines()
    bad = [
        "abc,2.35,bad lat,,,,,x1",                      # not a number
        "95.0,2.35,lat out of range,,,,,x2",
        "0,0,null island,,,,,x3",
        "nan,2.35,nan lat,,,,,x4",
        "48.85,2.35,Paris NaN kW,Ionity,nan,4,CCS2;CHAdeMO,x5",
        "48.86,2.36,Paris negative kW,IONITY GmbH,-50,4,ccs2,x6",
        "48.87,2.37,Paris kW in W,Fastned,300000,8,\"CCS2, Type 2\",x7",
        "48.88,2.38,,,,,,x8",                           # no name, no power, no stalls, no plugs
        "48.89,2.39,Paris bad stalls,,150,-3,CSS2;CHAdeMO,x9",   # a misspelt plug
        "48.90,2.40,Paris CCS1,,150,2,CCS1;CHAdeMO,x10",
        "48.91,2.41,duplicate,,150,2,CCS2,eu:0",
    ]
    p = tmp_path / "mixed.csv"
    p.write_text("\n".join([*lines, *bad]) + "\n", encoding="utf-8")
    m = read_charger_file(p)
    c = _counts(m)
    assert c["rows"] == 263 + len(bad) and c["sites"] == 263 + 6
    assert c["skipped_bad_coords"] == 4 and c["skipped_duplicate_id"] == 1
    assert c["fixed_kw_invalid"] == 2 and c["fixed_w_as_kw"] == 1 and c["kw_unknown"] == 1
    assert c["fixed_stalls_invalid"] == 1 and c["stalls_unknown"] == 1 and c["fixed_name_missing"] == 1
    assert c["connector_names_unknown"] == 1 and m.info["file"]["unknown_connectors"] == {"CSS2": 1}
    assert c["fixed_connectors_unknown_ccs1"] == 1
    k = {sid: i for i, sid in enumerate(m.station_id)}
    assert m.kw[k["x5"]] == 0 and m.kw[k["x6"]] == 0 and m.kw[k["x7"]] == 300.0  # unknown -> DEFAULT_SITE_KW
    assert m.network[k["x5"]] == m.network[k["x6"]] == "Ionity"
    assert m.connectors[k["x5"]] == CCS2 | CHADEMO and m.connectors[k["x7"]] == CCS2 | TYPE2
    assert m.connectors[k["x8"]] == 0 and m.name[k["x8"]] == "x8" and m.stalls[k["x9"]] == 0
    assert m.connectors[k["x9"]] == CHADEMO and m.connectors[k["x10"]] == 0  # CCS1 has no bit: unknown
    assert "x1" not in k and m.name[k["eu:0"]] == eu_fr.name[0]  # the first of a duplicate id is kept


def test_vega_json_list_and_sites_object_and_the_mirror_lists(eu_fr, mirror, tmp_path):
    recs = [{"lat": float(la), "lon": float(lo), "name": n, "kw": float(k), "stalls": int(s),
             "connectors": ["CCS2", "Type 2"] if i % 2 else "NACS; CHAdeMO", "network": "Tesla", "id": i}
            for i, (la, lo, n, k, s) in enumerate(zip(eu_fr.lat_deg, eu_fr.lon_deg, eu_fr.name, eu_fr.kw,
                                                      eu_fr.stalls, strict=True))]
    (tmp_path / "a.json").write_text(json.dumps(recs))
    with gzip.open(tmp_path / "b.json.gz", "wt") as f:
        json.dump({"sites": recs}, f)
    for name in ("a.json", "b.json.gz"):
        s = read_charger_file(tmp_path / name)
        assert s.info["file"]["format"] == "vega" and _counts(s) == {"rows": 263, "sites": 263}
        assert s.connectors[0] == NACS | CHADEMO and s.connectors[1] == CCS2 | TYPE2
        assert np.array_equal(s.kw, eu_fr.kw) and s.station_id[:2] == ["0", "1"]
    # the mirror's 2026 lists are VEGA-schema files too (their extra fields listed, never silently dropped)
    eu = read_charger_file(mirror / "chargers/eu_superchargers_2026-08-03.json")
    assert len(eu) == 668 and eu.country.count("FR") == 263
    assert {"address", "city", "street"} <= set(eu.info["file"]["columns_ignored"])


# ------------------------------------------------------------------------------------------------ AFDC
def _afdc_rows(us_sc):
    rows = []
    for i, s in enumerate(us_sc):
        plugs = "J1772COMBO TESLA" if i % 10 == 0 else "TESLA"  # some sites have a CCS1 Magic Dock
        rows.append(["ELEC", s["name"], "", s["city"], s["state"], "", "E", "Public", "", "", s["stalls"], "Tesla",
                     s["lat"], s["lon"], 100000 + i, "2020-01-01", plugs, "US", "public"])
    base = rows[0]

    def bad(**kw):
        r = list(base)
        for k, v in kw.items():
            r[AFDC_HEADER.index(k)] = v
        return r

    extra = [
        bad(**{"Status Code": "P", "ID": 1}),                       # planned
        bad(**{"Status Code": "T", "ID": 2}),                       # temporarily unavailable
        bad(**{"Fuel Type Code": "CNG", "ID": 3}),
        bad(**{"EV DC Fast Count": "", "EV Connector Types": "J1772", "ID": 4}),   # Level 2 only
        bad(**{"EV DC Fast Count": "NONE", "ID": 5}),
        bad(**{"Access Code": "private", "ID": 6}),
        bad(**{"Latitude": "", "ID": 7}),
        bad(**{"Longitude": "-200", "ID": 8}),
        bad(**{"ID": 100001}),                                      # duplicate of the second site
        bad(**{"EV Network": "Electrify America", "EV Connector Types": "CHADEMO NEMA520", "ID": 9,
               "Station Name": "EA test"}),
    ]
    return rows, extra


def test_afdc_export_from_real_us_superchargers(us_sc, tmp_path):
    rows, extra = _afdc_rows(us_sc)
    p = _write_csv(tmp_path / "alt_fuel_stations (Jul 24 2026).csv", AFDC_HEADER, rows + extra)
    assert cf.detect_format(p) == "afdc"
    s = read_charger_file(p)
    c = _counts(s)
    n = len(us_sc)
    assert c["rows"] == n + len(extra) and c["sites"] == n + 1
    assert (c["skipped_not_open"], c["skipped_not_electric"], c["skipped_not_dc"], c["skipped_private"],
            c["skipped_bad_coords"], c["skipped_duplicate_id"]) == (2, 1, 2, 1, 2, 1)
    assert c["kw_unknown"] == n + 1 and not s.kw.any() and s.info["file"]["kw_column"] is None
    assert c["fixed_connectors_unknown_ccs1"] == (n + 9) // 10
    assert np.array_equal(s.stalls[:n], [x["stalls"] for x in us_sc])
    assert s.connectors[0] == 0 and s.connectors[1] == NACS and (s.connectors[:n] == NACS).sum() == n - (n + 9) // 10
    assert s.connectors[-1] == CHADEMO | OTHER and s.network[-1] == "Electrify America"
    assert set(s.network[:n]) == {"Tesla"} and s.station_id[1] == "afdc:100001" and set(s.country) == {"US"}
    # a DC power column, where an export has one, gives the kW
    hdr = [*AFDC_HEADER, "EV DC Fast Power (kW)"]
    q = _write_csv(tmp_path / "alt_fuel_stations_kw.csv", hdr, [r + [250] for r in rows[:20]])
    t = read_charger_file(q)
    assert t.info["file"]["kw_column"] == "EV DC Fast Power (kW)" and set(t.kw.tolist()) == {250.0}
    assert "kw_unknown" not in _counts(t)


def test_afdc_file_on_an_osm_extract(us_sc, tmp_path, mirror):
    """Any region: the AFDC sites of the whole US offered to the Harrisburg PA extract; the ones near its roads
    attach (the reader's counts and the attached number in the meta)."""
    rows, _ = _afdc_rows(us_sc)
    p = _write_csv(tmp_path / "alt_fuel_stations.csv", AFDC_HEADER, rows)
    g = load_region(f"osm:{mirror / 'osm/valhalla_harrisburg.osm.pbf'}", chargers=str(p), quiet=True)
    f = g.meta["charger_file"]
    assert f["format"] == "afdc" and f["counts"]["sites"] == len(us_sc)
    assert f["considered"] == g.meta["charger_sites_considered"] < 20 and 0 < f["attached"] == g.charger_node.size
    assert any(n.startswith("Harrisburg, PA") for n in g.charger_name)
    assert set(g.charger_network) == {"Tesla"} and all(i.startswith("afdc:") for i in g.charger_station_id)


# ------------------------------------------------------------------------------------------------ Open Charge Map
def _ocm_poi(i, la, lo, title, net, kw, stalls, conn) -> dict:
    """One POI in Open Charge Map's layout from a real IRVE site."""
    conns = []
    dc = [(33, "CCS (Type 2)")] * bool(conn & CCS2) + [(2, "CHAdeMO")] * bool(conn & CHADEMO)
    for j, (tid, t) in enumerate(dc):  # the stalls split over the DC plug types (OCM counts per type)
        q = max(int(stalls) - len(dc) + 1, 1) if j == 0 else None  # None: 1
        conns.append({"ConnectionTypeID": tid, "ConnectionType": {"ID": tid, "Title": t}, "CurrentTypeID": 30,
                      "PowerKW": float(kw), "Quantity": q})
    if conn & TYPE2:
        conns.append({"ConnectionTypeID": 25, "ConnectionType": {"Title": "Type 2 (Socket Only)"},
                      "CurrentTypeID": 20, "PowerKW": 22.0, "Quantity": 2})
    if conn & TYPE_EF:
        conns.append({"ConnectionType": {"Title": "CEE 7/4 - Schuko - Type F"}, "CurrentTypeID": 10,
                      "PowerKW": 3.7})
    if not dc:  # a >= 50 kW site that names no DC socket: DC by its power
        conns.append({"ConnectionTypeID": 25, "ConnectionType": {"Title": "Type 2 (Socket Only)"},
                      "PowerKW": float(kw), "Quantity": int(stalls)})
    return {"ID": 900000 + i, "AddressInfo": {"Title": title, "Latitude": float(la), "Longitude": float(lo),
                                              "Country": {"ISOCode": "FR"}},
            "OperatorInfo": {"Title": net}, "StatusType": {"IsOperational": True, "Title": "Operational"},
            "Connections": conns}


def test_ocm_json_from_real_irve_sites(mirror, tmp_path):
    irve = read_irve(mirror / "chargers/fr_irve_statique_2026-04-09.csv.gz")
    pick = np.flatnonzero(irve.connectors & ~OTHER == irve.connectors)[:1500]  # no 'other' socket (no OCM type)
    pois = [_ocm_poi(int(i), irve.lat_deg[i], irve.lon_deg[i], irve.name[i], irve.network[i], irve.kw[i],
                     irve.stalls[i], int(irve.connectors[i])) for i in pick]
    good = len(pois)
    ac = _ocm_poi(1, 48.85, 2.35, "AC only", "Izivia", 22.0, 1, TYPE2)
    ac["Connections"] = [c | {"CurrentTypeID": 20, "PowerKW": 22.0} for c in ac["Connections"]]
    pois += [
        dict(pois[0]),                                                                   # duplicate ID
        pois[1] | {"ID": 1, "StatusType": {"IsOperational": False}},                     # not operational
        pois[2] | {"ID": 2, "AddressInfo": {"Title": "no coordinates", "Latitude": None}},
        ac | {"ID": 3},                                                                  # AC only
        pois[3] | {"ID": 4, "Connections": [{"ConnectionType": {"Title": "CCS (Type 2)"}, "PowerKW": "NaN"}]},
        pois[4] | {"ID": 5, "OperatorInfo": {"Title": "(Unknown Operator)"},
                   "Connections": [{"ConnectionTypeID": 27, "Quantity": 6, "PowerKW": 250},
                                   {"ConnectionTypeID": 30, "CurrentTypeID": 10, "PowerKW": 11}]},
        "not an object",
    ]
    p = tmp_path / "poi.json"
    p.write_text(json.dumps(pois))
    assert cf.detect_format(p) == "ocm"
    s = read_charger_file(p)
    c = _counts(s)
    assert c["rows"] == good + 7 and c["sites"] == good + 2
    assert (c["skipped_duplicate_id"], c["skipped_not_open"], c["skipped_bad_coords"], c["skipped_not_dc"],
            c["skipped_not_an_object"]) == (1, 1, 1, 1, 1)
    n_dc = [bool(m & CCS2) + bool(m & CHADEMO) for m in irve.connectors[pick]]
    want = [max(int(st), k) for st, k in zip(irve.stalls[pick], n_dc, strict=True)]
    assert np.allclose(s.kw[:good], irve.kw[pick]) and np.array_equal(s.stalls[:good], want)
    assert np.array_equal(s.connectors[:good], irve.connectors[pick])
    same = np.mean([a == b for a, b in zip(s.network[:good], [irve.network[i] for i in pick], strict=True)])
    assert same > 0.99  # the IRVE network names survive the normalisation
    assert s.station_id[0] == f"ocm:{900000 + pick[0]}" and s.country[0] == "FR"
    nan_kw, tesla = len(s) - 2, len(s) - 1
    assert s.kw[nan_kw] == 0 and c["fixed_kw_invalid"] == 1 and s.connectors[nan_kw] == CCS2
    assert s.kw[tesla] == 250 and s.stalls[tesla] == 6 and s.connectors[tesla] == NACS and s.network[tesla] == ""


# ------------------------------------------------------------------------------------------------ graph, plans, CLI
def test_graph_from_a_file_plans_and_charges_at_its_sites(graph_file, fr_csv):
    from vega_core.planners.api import plan_places
    from vega_core.planners.options import PlanOptions

    g = graph_file
    assert g.meta["charger_source"] == f"file:{fr_csv.resolve()}" and "charger_irve" not in g.meta
    f = g.meta["charger_file"]
    assert f["format"] == "vega" and f["sha256"] == cf.sha256_file(fr_csv) and f["counts"]["sites"] == 263
    # the sites of the 2026 list: 247 of its 263 French sites lie within 5 km of the graph's roads, as with the list
    assert f["considered"] == 263 and f["attached"] == g.charger_node.size == SC_FR_ATTACHED
    assert set(g.charger_station_id) <= {f"eu:{i}" for i in range(263)}
    trip = plan_places("fr", "Paris", "Toulouse", "astar", options=PlanOptions(chargers=str(fr_csv)))
    assert trip.feasible and trip.charges()
    for c in trip.charges():  # every stop is a site of the file
        i = g.charger_site_of_node[c["node"]]
        assert c["name"] == g.charger_name[i] and c["network"] == "Tesla"
        assert g.charger_station_id[i].startswith("eu:") and c.get("station_id", g.charger_station_id[i]) \
            == g.charger_station_id[i]


def test_cli_plan_and_info_with_a_file(graph_file, fr_csv, capsys):
    from vega_core.cli import main

    rc = main(["plan", "--region", "fr", "--from", "Paris", "--to", "Lyon", "--chargers", str(fr_csv), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["feasible"]
    assert main(["data", "info", "fr", "--chargers", str(fr_csv), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["charger_file"]["counts"] == {"rows": 263, "sites": 263}
    assert info["charger_file"]["attached"] == info["chargers"]
    assert main(["data", "info", "fr", "--chargers", str(fr_csv)]) == 0
    assert "of 263 sites attached" in " ".join(capsys.readouterr().out.split())


def test_an_edited_file_builds_a_new_graph(fr_csv, tmp_path, monkeypatch):
    p = tmp_path / "mine.csv"
    p.write_text(fr_csv.read_text())
    k1, m1 = gb.cache_key("fr", str(p)), gb._memo_key("fr", str(p))
    monkeypatch.chdir(tmp_path)
    assert gb.cache_key("fr", "mine.csv") == k1  # a relative path is the same file
    lines = p.read_text().splitlines()
    p.write_text("\n".join(lines[:-1]) + "\n")
    assert gb.cache_key("fr", str(p)) != k1 and gb._memo_key("fr", str(p)) != m1
    assert gb.cache_key("fr", "2026") == gb.cache_key("fr", "sc-eu-2026")  # the lists' keys are untouched


def test_resolve_takes_paths_and_leaves_the_choices_alone(fr_csv, tmp_path, monkeypatch):
    assert resolve_chargers("fr", None) == DEFAULT_CHARGERS["fr"]
    assert resolve_chargers("fr", "2026") == "sc-eu-2026" and resolve_chargers("fr", "irve") == "irve-fr"
    assert resolve_chargers("fr", "all") == "irve-fr+sc-eu-2026" and resolve_chargers("us", "2022") == "sc-csv-2022"
    for region in ("us", "fr", "jp", "osm"):
        assert resolve_chargers(region, str(fr_csv)) == f"file:{fr_csv.resolve()}"
    monkeypatch.chdir(fr_csv.parent)
    assert resolve_chargers("jp", fr_csv.name) == f"file:{fr_csv.resolve()}"
    assert resolve_chargers("fr", f"file:{fr_csv}") == f"file:{fr_csv.resolve()}"
    with pytest.raises(ValueError, match="does not exist"):
        resolve_chargers("fr", "missing.csv")
    with pytest.raises(ValueError, match="does not exist"):
        resolve_chargers("fr", "some/dir/sites")
    with pytest.raises(ValueError, match="not a regular file"):
        resolve_chargers("fr", str(tmp_path) + "/")
    with pytest.raises(ValueError, match="unknown charger source 'every'.*charger file"):
        resolve_chargers("fr", "every")
    assert len(load_chargers(resolve_chargers("fr", str(fr_csv)), ("DE",))) == 263  # files: no country filter


# ------------------------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("name, text, words", [
    ("nolon.csv", "lat,name\n48.8,Paris\n", ["missing the columns ['lon']", "lat, lon (degrees, required)"]),
    ("nolat.json", '[{"lon": 2.3, "name": "x"}]', ["lack the fields ['lat']", "VEGA's charger schema"]),
    ("empty.csv", "", ["is empty"]),
    ("blank.json", "  \n", ["is empty"]),
    ("emptylist.json", "[]", ["no sites"]),
    ("header_only.csv", "lat,lon,name\n", ["no usable site", "0 rows"]),
    ("allbad.csv", "lat,lon\nx,y\n0,0\n91,0\n", ["no usable site", "skipped_bad_coords 3"]),
    ("nan_kw_only.json", '[{"lat": "NaN", "lon": 2, "kw": "NaN"}]', ["no usable site"]),
    ("dict.json", '{"type": "FeatureCollection", "features": []}', ["unknown JSON layout", "type, features"]),
    ("numbers.json", "42", ["unknown JSON layout"]),
    ("broken.json", '[{"lat": 1,', ["not valid JSON"]),
    ("stations.txt", "Supercharger,Country\nA,FR\n", ["unknown CSV format", "Supercharger, Country"]),
    ("afdc_nocount.csv", "Fuel Type Code,Latitude,Longitude\nELEC,40,-76\n", ["lacks the columns",
                                                                              "EV DC Fast Count"]),
])
def test_bad_files_give_one_clear_error(tmp_path, name, text, words):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError) as e:
        read_charger_file(p)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_spreadsheet_semicolon_csv_gzip_and_aliases(eu_fr, tmp_path):
    rows = [f"{la:.6f};{lo:.6f};{n};{k:g};CCS2, Type 2" for la, lo, n, k
            in zip(eu_fr.lat_deg[:30], eu_fr.lon_deg[:30], eu_fr.name[:30], eu_fr.kw[:30], strict=True)]
    p = tmp_path / "sites.csv.gz"
    with gzip.open(p, "wt", encoding="utf-8") as f:
        f.write("\ufeffLatitude;Longitude;Name;kW;Connectors\n" + "\n".join(rows) + "\n")
    s = read_charger_file(p)
    assert len(s) == 30 and s.name == eu_fr.name[:30] and np.array_equal(s.kw, eu_fr.kw[:30])
    assert set(s.connectors.tolist()) == {CCS2 | TYPE2} and _counts(s)["stalls_unknown"] == 30


def test_not_utf8_and_duplicate_only_files(tmp_path):
    p = tmp_path / "latin1.csv"
    p.write_bytes("lat,lon,name\n48.8,2.3,Ch\xe2teauroux\n".encode("latin-1"))
    with pytest.raises(ValueError, match="not UTF-8"):
        read_charger_file(p)
    q = _write_csv(tmp_path / "dup.csv", ["lat", "lon", "id"], [[48.8, 2.3, "a"], [48.9, 2.4, "a"]])
    s = read_charger_file(q)
    assert len(s) == 1 and _counts(s) == {"rows": 2, "sites": 1, "skipped_duplicate_id": 1, "kw_unknown": 1,
                                          "stalls_unknown": 1, "fixed_name_missing": 1}
    assert not math.isnan(float(s.kw[0]))


@pytest.mark.parametrize("argv_tail, text, words", [
    (["plan", "--region", "fr", "--from", "Paris", "--to", "Lyon"], "lat,name\n1,x\n", ["missing the columns"]),
    (["data", "info", "fr"], "", ["is empty"]),
    (["data", "build", "fr"], '{"a": 1}', ["unknown JSON layout"]),
    (["plan", "--region", "fr", "--from", "Paris", "--to", "Lyon"], "lat,lon\nabc,2\n", ["no usable site"]),
])
def test_cli_bad_files_exit_2_without_traceback(tmp_path, capsys, monkeypatch, argv_tail, text, words, mirror):
    from vega_core.cli import main

    monkeypatch.delenv("VEGA_DEBUG", raising=False)
    p = tmp_path / ("bad.json" if text.startswith("{") else "bad.csv")
    p.write_text(text)
    rc = main([*argv_tail, "--chargers", str(p)])
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]  # after the build's progress line, when the graph was being built
    assert rc == 2 and "Traceback" not in err and last.startswith("vega: error: charger file"), err
    for w in words:
        assert w in last, err
    rc = main(["plan", "--region", "fr", "--from", "Paris", "--to", "Lyon", "--chargers", str(tmp_path / "no.csv")])
    err = capsys.readouterr().err
    assert rc == 2 and "does not exist" in err and "Traceback" not in err
