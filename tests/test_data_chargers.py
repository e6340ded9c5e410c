"""Supercharger readers (all four schemas), the per-region / per-year choice of list, and snapping."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vega_core.data.chargers import (
    DEFAULT_CHARGERS,
    SNAP_MAX_KM,
    ChargerSites,
    load_chargers,
    read_allsites_json,
    read_csv_2022,
    read_sites_json,
    repair_names,
    resolve_chargers,
    snap_to_graph,
)


def test_readers_keep_open_sites(mirror):
    c = mirror / "chargers"
    a = read_allsites_json(c / "supercharge_info_allSites_2021-12-09.json")
    assert len(a.in_country("US")) == 1223  # 1,452 US sites, 1,223 with status OPEN
    v = read_csv_2022(c / "supercharge_locations_2022-09.csv")
    assert len(v.in_country("US")) == 1791  # 2,264 US rows, 1,791 with an Open Date
    assert len(v.in_country("FR")) == 145 and len(v.in_country("JP")) == 71
    us = read_sites_json(c / "us_superchargers_2026-07-24.json")
    assert len(us) == 3167 and set(us.country) == {"US"}
    eu = read_sites_json(c / "eu_superchargers_2026-08-03.json")
    assert len(eu.in_country("FR")) == 263
    for s in (a, v, us, eu):
        assert np.all(np.abs(s.lat_deg) <= 90) and s.stalls.dtype == np.int32
        assert (s.stalls > 0).mean() > 0.9 and (s.kw > 0).mean() > 0.9


def test_default_is_the_most_recent_list_and_years_resolve():
    assert DEFAULT_CHARGERS["us"] == DEFAULT_CHARGERS["us-core"] == "sc-us-2026"
    assert DEFAULT_CHARGERS["fr"] == "irve-fr+sc-eu-2026"  # every DC network (issue 26)
    assert resolve_chargers("fr", "tesla") == "sc-eu-2026" and resolve_chargers("us", "TESLA") == "sc-us-2026"
    assert resolve_chargers("jp", "tesla") == "sc-csv-2022"
    assert DEFAULT_CHARGERS["jp"] == DEFAULT_CHARGERS["jp-mlit"] == DEFAULT_CHARGERS["osm"] == "sc-csv-2022"
    for region in ("us", "us-core", "fr", "jp", "jp-mlit", "osm", "osm:/x/y.osm.pbf"):
        assert resolve_chargers(region, None) == DEFAULT_CHARGERS["osm" if region.startswith("osm") else region]
        assert resolve_chargers(region, "2022") == resolve_chargers(region, 2022) == "sc-csv-2022"
        assert resolve_chargers(region, "none") is None
        assert resolve_chargers(region, "sc-allsites-2021") == "sc-allsites-2021"
    assert resolve_chargers("us", "2026") == resolve_chargers("us-core", " 2026 ") == "sc-us-2026"
    assert resolve_chargers("fr", "2026") == "sc-eu-2026"
    with pytest.raises(ValueError, match="no 2026 charger list covers jp; use 2022"):
        resolve_chargers("jp", "2026")
    with pytest.raises(ValueError, match="unknown charger source"):
        resolve_chargers("us", "2030")
    # paper: 2,011 US Superchargers; open US sites: csv-2022 1,791, allSites-2021 1,223, 2026 3,167:
    # the 2022 list ('--chargers 2022') stays the closest to the paper
    assert abs(1791 - 2011) < min(abs(1223 - 2011), abs(3167 - 2011))


def test_charger_year_spellings_share_one_graph(graph_fr, graph_fr_tesla):
    from vega_core.graph import build as gb
    from vega_core.graph import load_region

    assert load_region("fr", chargers="2026") is graph_fr_tesla is load_region("fr", chargers="sc-eu-2026")
    assert load_region("fr", chargers="all") is graph_fr is load_region("fr")
    assert gb.cache_path("fr", "2022") == gb.cache_path("fr", "sc-csv-2022") != gb.cache_path("fr")
    g22 = load_region("fr", chargers="2022", quiet=True)
    assert g22 is load_region("fr", chargers="sc-csv-2022")
    assert g22.meta["charger_source"] == "sc-csv-2022" and g22.meta["charger_sites_considered"] == 145
    with pytest.raises(ValueError, match="no 2026 charger list covers jp"):
        load_region("jp", chargers="2026")


def test_bad_charger_files(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        read_allsites_json(p)
    p.write_text(json.dumps({"sites": 3}))
    with pytest.raises(ValueError, match="'sites' list"):
        read_sites_json(p)
    q = tmp_path / "x.csv"
    q.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="missing CSV columns"):
        read_csv_2022(q)


def test_snap_threshold_and_unsnapped_count():
    sites = ChargerSites(["near", "far"], np.array([45.0, 46.0]), np.array([5.0, 5.0]),
                         np.array([8, 4], np.int32), np.array([250, 150], np.float32), ["FR", "FR"])
    nodes_lat = np.array([45.01, 44.0])
    nodes_lon = np.array([5.0, 5.0])
    r = snap_to_graph(sites, nodes_lat, nodes_lon)
    assert r.unsnapped == 1 and r.sites.name == ["near"] and r.node.tolist() == [0]
    assert r.dist_km[0] == pytest.approx(1.112, abs=0.01) and r.dist_km[0] <= SNAP_MAX_KM


def test_csv_names_repaired_from_reference_lists(mirror):
    raw = read_csv_2022(mirror / "chargers" / "supercharge_locations_2022-09.csv")
    counts = {"FR": 145, "JP": 71, "US": 1791}
    for cc, n in counts.items():
        sites = load_chargers("sc-csv-2022", (cc,))
        assert len(sites) == n == len(raw.in_country(cc))  # repair never adds or drops a site
        assert np.array_equal(sites.lat_deg, raw.in_country(cc).lat_deg)
        assert not [x for x in sites.name if "??" in x or "\ufffd" in x], cc
    fr = load_chargers("sc-csv-2022", ("FR",))
    assert "Choteauroux, France" in raw.in_country("FR").name
    assert "Châteauroux, France" in fr.name and "Choteauroux, France" not in fr.name
    assert {"Orléans, France", "Besançon, France", "Évry-Courcouronnes, France"} <= set(fr.name)
    assert int((fr.name_fix == 1).sum()) == 23
    jp = load_chargers("sc-csv-2022", ("JP",))
    assert "Hamamatsu 浜松, Japan" in jp.name
    us = load_chargers("sc-csv-2022", ("US",))
    assert "Chicago - O’Hare, IL" in us.name
    # a name is either kept or taken verbatim from a reference site / with its '?' words dropped
    kept = fr.name_fix == 0
    assert [n for n, k in zip(fr.name, kept, strict=True) if k] == \
        [n for n, k in zip(raw.in_country("FR").name, kept, strict=True) if k]
    assert load_chargers("sc-csv-2022", ("FR",), repair=False).name == raw.in_country("FR").name


def test_repair_rules_never_invent_names():
    def sites(names, lat):
        k = len(names)
        return ChargerSites(list(names), np.asarray(lat, float), np.full(k, 5.0), np.ones(k, np.int32),
                            np.ones(k, np.float32), ["FR"] * k)

    ref = sites(["Châteauroux, France", "Mâcon, France", "Hamamatsu 浜松, Japan", "Chalon-sur-Saône, France",
                 "Nagano 長野, Japan"], [45.0, 46.0, 47.0, 48.0, 49.0])
    csv = sites(["Choteauroux, France",  # one ASCII char per lost character
                 "Macon, France",  # ASCII-folded, but 1.1 km away: too far
                 "Hamamatsu ??, Japan", "Chalon-sur-Saone, France", "Nagano, Japan",  # deleted characters
                 "Tokyo ??, Japan",  # no reference: the '?' word is dropped
                 "Oto?ac, Croatia",  # no reference, '?' inside a word: kept
                 "Somewhere, France"],
                [45.001, 46.01, 47.0, 48.0, 49.0, 50.0, 51.0, 45.0])
    r = repair_names(csv, [ref])
    assert r.name == ["Châteauroux, France", "Macon, France", "Hamamatsu 浜松, Japan", "Chalon-sur-Saône, France",
                      "Nagano 長野, Japan", "Tokyo, Japan", "Oto?ac, Croatia", "Somewhere, France"]
    assert r.name_fix.tolist() == [1, 0, 1, 1, 1, 2, 0, 0]
    assert r.select(np.array([0, 0, 0, 0, 0, 1, 0, 0], bool)).name_fix.tolist() == [2]


def test_graph_meta_reports_repaired_names(graph_fr_tesla, graph_jp, graph_us):
    graph_fr = graph_fr_tesla
    from vega_core.graph import load_region

    fr22 = load_region("fr", chargers="2022", quiet=True)  # only the 2022 CSV lost its non-ASCII characters
    assert "Châteauroux, France" in fr22.charger_name and "Châteauroux, France" in graph_fr.charger_name
    assert fr22.meta["charger_names_repaired"] >= 20 and graph_fr.meta["charger_names_repaired"] == 0
    assert graph_jp.meta["charger_source"] == "sc-csv-2022"
    assert graph_jp.meta["charger_names_repaired"] >= 1 and "Hamamatsu 浜松, Japan" in graph_jp.charger_name
    us22 = load_region("us", chargers="2022", quiet=True)
    assert us22.meta["charger_names_repaired"] >= 1
    for g in (graph_fr, graph_jp, graph_us, fr22, us22):
        assert not [n for n in g.charger_name if "??" in n]
