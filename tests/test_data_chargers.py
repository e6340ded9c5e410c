"""Supercharger readers (all four schemas) and snapping."""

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


def test_default_set_is_closest_to_the_paper():
    # paper: 2,011 US Superchargers; open US sites: csv-2022 1,791, allSites-2021 1,223, 2026 3,167
    assert DEFAULT_CHARGERS["us"] == "sc-csv-2022"
    assert abs(1791 - 2011) < min(abs(1223 - 2011), abs(3167 - 2011))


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


def test_graph_meta_reports_repaired_names(graph_fr, graph_jp, graph_us):
    assert "Châteauroux, France" in graph_fr.charger_name
    assert graph_fr.meta["charger_names_repaired"] >= 20
    assert graph_jp.meta["charger_names_repaired"] >= 1 and "Hamamatsu 浜松, Japan" in graph_jp.charger_name
    assert graph_us.meta["charger_names_repaired"] >= 1
    for g in (graph_fr, graph_jp, graph_us):
        assert not [n for n in g.charger_name if "??" in n]
