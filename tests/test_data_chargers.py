"""Supercharger readers (all four schemas) and snapping."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vega_core.data.chargers import (
    DEFAULT_CHARGERS,
    SNAP_MAX_KM,
    ChargerSites,
    read_allsites_json,
    read_csv_2022,
    read_sites_json,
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
