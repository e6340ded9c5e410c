"""Region graphs built from the real sources: invariants, route distances, chargers, caching, errors."""

from __future__ import annotations

import json
import shutil
import time

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components, dijkstra

from vega_core.graph import REGIONS, GraphCacheError, RoadGraph, build_region, load_region
from vega_core.graph import build as gb
from vega_core.places import resolve_place


def _shortest_km(g: RoadGraph, a: str, b: str) -> float:
    s, _ = resolve_place(g, a)
    t, _ = resolve_place(g, b)
    return float(dijkstra(g.to_scipy(), indices=[s])[0][t])


def _check_invariants(g: RoadGraph):
    assert g.indptr[0] == 0 and g.indptr[-1] == g.n_edges and np.all(np.diff(g.indptr) >= 0)
    assert np.all(g.length_km > 0)
    assert np.all((g.speed_kmh >= 5) & (g.speed_kmh <= 140))
    src = g.edge_source
    assert not np.any(src == g.indices), "self-loops"
    pair = src.astype(np.int64) * g.n_nodes + g.indices
    assert np.unique(pair).size == pair.size, "duplicate parallel edges"
    assert g.road_class.max() < len(g.meta["road_classes"])
    ncomp, _ = connected_components(g.to_scipy(), directed=True, connection="strong")
    assert ncomp == 1
    assert g.charger_node.size == len(g.charger_name) == g.charger_kw.size == g.charger_stalls.size
    if g.charger_node.size:  # each site is its own node, at the raw site coordinate, off a road point
        assert np.array_equal(g.lat_deg[g.charger_node], g.charger_lat_deg)
        assert np.array_equal(g.lon_deg[g.charger_node], g.charger_lon_deg)
        assert g.charger_attach_km.size == g.charger_node.size
        assert g.charger_attach_km.max() <= g.meta["charger_attach_max_km"]
        assert g.meta["chargers"] + g.meta["chargers_unattached"] == g.meta["charger_sites_considered"]
    for k in ("nodes", "edges", "chargers", "bbox", "total_km", "build_s", "components_dropped",
              "chargers_unattached", "content_hash", "road_classes", "source"):
        assert k in g.meta, k


def test_regions_table():
    assert {"us", "us-core", "fr", "jp"} <= set(REGIONS)


def test_fr(graph_fr):
    _check_invariants(graph_fr)
    assert 600 <= _shortest_km(graph_fr, "Paris", "Toulouse") <= 720
    assert graph_fr.meta["road_classes"] == ["autoroute", "voie_rapide", "nationale", "access"]
    assert graph_fr.charger_node.size > 100
    assert graph_fr.meta["tm_commit"] == "3d7993c9cb603f57706bf3bcf705eb25895e8526"


def test_jp(graph_jp):
    _check_invariants(graph_jp)
    assert 1000 <= _shortest_km(graph_jp, "Tokyo", "Fukuoka") <= 1200
    assert graph_jp.charger_node.size > 50


def test_us(graph_us):
    _check_invariants(graph_us)
    assert graph_us.n_nodes > 200_000
    assert 4500 <= _shortest_km(graph_us, "San Francisco", "New York") <= 5000
    assert graph_us.charger_node.size > 1500
    assert graph_us.meta["charger_source"] == "sc-us-2026"  # the most recent US list
    lat0, lon0, lat1, lon1 = graph_us.bbox
    assert lat0 > 24 and lat1 < 49.5 and lon0 > -125 and lon1 < -66  # contiguous 48 + DC
    assert set(graph_us.meta["road_classes"]) >= {"interstate", "us_route", "state_highway"}


def test_us_core():
    g = load_region("us-core", quiet=True)
    _check_invariants(g)
    assert 70_000 < g.n_nodes < 90_000
    assert 4500 <= _shortest_km(g, "sf", "nyc") <= 5000


def test_jp_mlit_expressways():
    g = load_region("jp-mlit", quiet=True)
    _check_invariants(g)
    assert g.n_nodes > 100_000 and g.meta["road_classes"] == ["expressway", "access"]
    assert 1000 <= _shortest_km(g, "Tokyo", "Fukuoka") <= 1200
    # haversine along the dense geometry agrees with MLIT's own section lengths within 1 %
    assert g.meta["geometry_km"] == pytest.approx(g.meta["mlit_length_km"], rel=0.01)


def test_load_is_memoised_and_cache_is_fast(graph_fr):
    assert load_region("fr") is graph_fr
    assert load_region(" FR ") is graph_fr
    t = time.perf_counter()
    g = RoadGraph.load(gb.cache_path("fr"))
    assert time.perf_counter() - t < 2.0
    assert g.content_hash() == graph_fr.meta["content_hash"]
    assert g.n_edges == graph_fr.n_edges


def test_bad_region_and_points_outside(graph_fr):
    with pytest.raises(ValueError, match="unknown region"):
        load_region("atlantis")
    with pytest.raises(ValueError, match="non-empty"):
        load_region("")
    with pytest.raises(ValueError, match="is it inside the region"):
        resolve_place(graph_fr, "Tokyo")
    with pytest.raises(ValueError, match="is it inside the region"):
        resolve_place(graph_fr, "40.0,-30.0")
    node, label = resolve_place(graph_fr, "48.8566,2.3522")
    assert 0 <= node < graph_fr.n_nodes and label.startswith("48.85")


def test_corrupt_cache_rebuilds_with_warning(tmp_cache):
    g = build_region("fr", quiet=True)
    path = gb.cache_path("fr")
    assert path.is_file() and path.parent == tmp_cache / "graphs"
    # flip bytes inside an array: the zip stays readable, the content hash fails
    raw = bytearray(path.read_bytes())
    i = raw.find(b"lat_deg.npy") + 200
    raw[i:i + 8] = b"\x00\x01\x02\x03\x04\x05\x06\x07"
    path.write_bytes(bytes(raw))
    with pytest.raises(GraphCacheError):
        RoadGraph.load(path)
    gb.clear_memo()
    with pytest.warns(UserWarning, match="rebuilding"):
        g2 = load_region("fr", quiet=True)
    assert g2.content_hash() == g.meta["content_hash"]
    path.write_bytes(b"garbage")
    with pytest.raises(GraphCacheError, match="unreadable"):
        RoadGraph.load(path)


def test_corrupt_source_leaves_no_cache(tmp_cache, tmp_path, monkeypatch, mirror):
    bad = tmp_path / "mirror"
    shutil.copytree(mirror / "chargers", bad / "chargers")
    (bad / "roads" / "travelmapping").mkdir(parents=True)
    src = mirror / "roads/travelmapping/tm_core_usa_fra_jpn.tar.xz"
    (bad / "roads/travelmapping/tm_core_usa_fra_jpn.tar.xz").write_bytes(src.read_bytes()[:500_000])
    monkeypatch.setenv("VEGA_MIRROR", str(bad))
    with pytest.raises(ValueError, match="bytes, expected"):
        build_region("jp", quiet=True)
    # a corrupt file already in the data dir (right size, wrong content) fails its sha256 and is removed
    (bad / "roads/travelmapping/tm_core_usa_fra_jpn.tar.xz").unlink()
    data = tmp_cache / "data" / "tm-core"
    data.mkdir(parents=True, exist_ok=True)
    (data / "tm_core_usa_fra_jpn.tar.xz").write_bytes(b"\xfd7zXZ\x00" + b"\x00" * (src.stat().st_size - 6))
    with pytest.raises(ValueError, match="not in VEGA_MIRROR"):
        build_region("jp", quiet=True)
    assert not (data / "tm_core_usa_fra_jpn.tar.xz").exists()
    assert not list((tmp_cache / "graphs").glob("*.npz")) and not list((tmp_cache / "graphs").glob("*.tmp"))


def test_cli_info_json(graph_fr, capsys):
    from vega_core.cli import main

    assert main(["data", "info", "fr", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    for k in ("nodes", "edges", "chargers", "bbox", "total_km", "chargers_unattached", "charger_sites_considered",
              "charger_attach_max_km", "charger_attach_mean_km", "charger_leg_detour_factor",
              "charger_leg_speed_kmh", "charger_edges_split", "charger_attach_mode"):
        assert k in info
        assert info[k] == graph_fr.meta[k]
    assert not [k for k in info if "snap" in k]
    assert info["charger_attach_mode"] == "edge-split" and info["charger_source"] == "irve-fr+sc-eu-2026"
    assert info["nodes"] == graph_fr.n_nodes and len(info["bbox"]) == 4
    assert info["bbox"][0] < info["bbox"][2] and info["bbox"][1] < info["bbox"][3]
    assert main(["data", "info", "nowhere"]) == 2
    assert main(["data", "sources", "--json"]) == 0
    assert "tm-usa" in json.loads(capsys.readouterr().out)
