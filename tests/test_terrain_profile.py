"""Terrain profiles of graph edges (vega_core.terrain.profile): synthetic edges over known functions, and the
real region graphs (rises sum to node differences, reverse edges mirror, sub-segments <= 1 km, the DEM in
the cache key and the meta)."""

from __future__ import annotations

import numpy as np
import pytest

from vega_core.geo import haversine_km
from vega_core.terrain import MAX_SEG_KM, edge_profiles


def _hill(lat, lon):
    """A known terrain: 100 m + a 500 m Gaussian hill at lat 0.03 (sigma 0.01 deg), + 1 m per 0.001 deg east."""
    lat, lon = np.asarray(lat, float), np.asarray(lon, float)
    z = 100.0 + 500.0 * np.exp(-0.5 * ((lat - 0.03) / 0.01) ** 2) + 1000.0 * lon
    return z, np.zeros(z.shape, np.int8)


def _edges(lat, lon, pairs, length=None):
    lat, lon = np.asarray(lat, float), np.asarray(lon, float)
    u = np.array([p[0] for p in pairs])
    v = np.array([p[1] for p in pairs])
    L = haversine_km(lat[u], lon[u], lat[v], lon[v]) if length is None else np.asarray(length, float)
    return lat, lon, u, v, L


def test_straight_edge_over_a_known_function():
    # a 6.67 km edge due north over the hill, and back; a 0.3 km edge; a 2.0 km edge (exactly 2 sub-segments)
    lat = [0.0, 0.06, 0.0, 0.0, 0.0]
    lon = [0.0, 0.0, 0.01, 0.01 + 0.3 / 111.195, 0.02]
    pairs = [(0, 1), (1, 0), (2, 3), (2, 4)]
    lat, lon, u, v, L = _edges(lat, lon, pairs, length=None)
    L[3] = 2.0
    p = edge_profiles(lat, lon, u, v, L, _hill)
    n = np.diff(p.seg_ptr)
    assert list(n) == [int(np.ceil(L[0])), int(np.ceil(L[0])), 1, 2]
    assert np.all(p.seg_len_km <= MAX_SEG_KM * (1 + 1e-6))
    # node elevations = the function at the nodes; samples at k/n along the chord
    assert np.allclose(p.elev_m, _hill(lat, lon)[0].astype(np.float32))
    k = np.arange(n[0] + 1)
    want = _hill(lat[0] + k / n[0] * (lat[1] - lat[0]), np.zeros(k.size))[0]
    want = want.astype(np.float32).astype(float)
    r0 = p.seg_rise_m[p.seg_ptr[0]:p.seg_ptr[1]]
    assert np.allclose(r0, np.diff(want), atol=1e-3)
    assert p.edge_climb_m[0] == pytest.approx(want.max() - want[0], abs=1e-2)  # up the hill ...
    assert p.edge_descent_m[0] == pytest.approx(want.max() - want[-1], abs=1e-2)  # ... and down
    assert p.edge_climb_m[0] > 450 and p.edge_descent_m[0] > 450  # the hill is between the nodes
    # the reverse edge is the exact mirror
    r1 = p.seg_rise_m[p.seg_ptr[1]:p.seg_ptr[2]]
    assert np.array_equal(r1, -r0[::-1])
    assert p.edge_climb_m[1] == p.edge_descent_m[0] and p.edge_descent_m[1] == p.edge_climb_m[0]
    # the short edge: one sub-segment, its rise the node difference (1 m per 0.001 deg east)
    assert p.seg_rise_m[p.seg_ptr[2]] == pytest.approx(1000 * (lon[3] - lon[2]), abs=1e-3)
    assert np.allclose(p.seg_len_km[p.seg_ptr[3]:p.seg_ptr[4]], 1.0)


def test_two_way_pair_with_different_lengths_shares_the_samples():
    lat, lon, u, v, _ = _edges([0.0, 0.05], [0.0, 0.0], [(0, 1), (1, 0)])
    p = edge_profiles(lat, lon, u, v, np.array([5.2, 6.4]), _hill)
    assert list(np.diff(p.seg_ptr)) == [7, 7]  # max(ceil(5.2), ceil(6.4))
    a, b = p.seg_rise_m[:7], p.seg_rise_m[7:]
    assert np.array_equal(b, -a[::-1])
    assert p.seg_len_km[:7].sum() == pytest.approx(5.2, rel=1e-6)
    assert p.seg_len_km[7:].sum() == pytest.approx(6.4, rel=1e-6)


def test_edges_across_the_antimeridian_sample_the_short_way():
    seen = []

    def flat(lat, lon):
        seen.append(np.asarray(lon, float).copy())
        return np.zeros(np.shape(lat)), np.zeros(np.shape(lat), np.int8)

    lat, lon, u, v, L = _edges([0.0, 0.0], [179.99, -179.99], [(0, 1)])
    edge_profiles(lat, lon, u, v, L, flat)
    interior = seen[1]
    assert interior.size == int(np.ceil(L[0])) - 1 and np.all(np.abs(interior) > 179.98)


def test_bad_input_is_refused():
    lat, lon, u, v, _ = _edges([0.0, 0.01], [0.0, 0.0], [(0, 1)])
    with pytest.raises(ValueError, match="positive length"):
        edge_profiles(lat, lon, u, v, np.array([0.0]), _hill)
    with pytest.raises(ValueError, match="max_seg_km"):
        edge_profiles(lat, lon, u, v, np.array([1.0]), _hill, max_seg_km=0.0)


# ---------------------------------------------------------------------------------------------- real graphs
def _check_terrain(g, two_way_min: float = 0.9, dem_equal_min: float = 0.9):
    assert g.has_terrain
    E = g.n_edges
    n = np.diff(g.seg_ptr)
    assert g.seg_ptr[0] == 0 and g.seg_ptr[-1] == g.seg_len_km.size == g.seg_rise_m.size and np.all(n >= 1)
    assert np.all(g.seg_len_km > 0) and g.seg_len_km.max() <= MAX_SEG_KM * (1 + 1e-6)
    assert np.allclose(np.add.reduceat(g.seg_len_km.astype(float), g.seg_ptr[:-1]), g.length_km, rtol=1e-6)
    net = g.elev_m[g.indices].astype(float) - g.elev_m[g.edge_source].astype(float)
    rises = np.add.reduceat(g.seg_rise_m.astype(float), g.seg_ptr[:-1])
    assert np.allclose(rises, net, atol=1e-2)
    assert np.all(g.edge_climb_m >= 0) and np.all(g.edge_descent_m >= 0)
    assert np.allclose(g.edge_climb_m.astype(float) - g.edge_descent_m, net, atol=1e-2)
    assert np.all(g.edge_climb_m >= np.maximum(net, 0) - 1e-2)
    # reverse edges: exact mirrors (same sample points)
    src = g.edge_source.astype(np.int64)
    dst = g.indices.astype(np.int64)
    key = src * g.n_nodes + dst
    order = np.argsort(key)
    pos = np.searchsorted(key[order], dst * g.n_nodes + src)
    pos = np.minimum(pos, E - 1)
    has = key[order][pos] == dst * g.n_nodes + src
    rev = order[pos]
    assert has.mean() > two_way_min  # Travel Mapping roads are two-way; OSM has one-way ways
    assert np.array_equal(n[has], n[rev[has]])
    for e in np.flatnonzero(has)[:: max(1, int(has.sum()) // 2000)]:  # a spread sample of pairs
        r = rev[e]
        assert np.array_equal(g.seg_rise_m[g.seg_ptr[e]:g.seg_ptr[e + 1]],
                              -g.seg_rise_m[g.seg_ptr[r]:g.seg_ptr[r + 1]][::-1])
    assert np.array_equal(g.edge_climb_m[has], g.edge_descent_m[rev[has]])
    # node elevations are the DEM at the nodes, grade-limited: never above it, equal to it almost everywhere
    from vega_core.terrain import elevation_m

    idx = np.linspace(0, g.n_nodes - 1, 500).astype(int)
    dem = elevation_m(g.lat_deg[idx], g.lon_deg[idx]).astype(np.float32)
    assert np.all(g.elev_m[idx] <= dem + 1e-2)
    assert np.isclose(g.elev_m[idx], dem, atol=1e-2).mean() > dem_equal_min
    t = g.meta["terrain"]
    assert t["sub_segments"] == g.seg_len_km.size
    assert sum(r["nodes"] for r in t["grids"]) == g.n_nodes
    assert t["climb_m_total"] == pytest.approx(float(g.edge_climb_m.sum(dtype=np.float64)))
    return t


def test_fr_graph_has_terrain(graph_fr):
    t = _check_terrain(graph_fr)
    grids = {r["grid"]: r for r in t["grids"]}
    # east of 0 E the GLOBE 30" grid serves most of France's nodes; Brittany, the west and the north: 5'
    assert grids["globe-30s"]["nodes"] > 0.6 * graph_fr.n_nodes and grids["itu-5min"]["nodes"] > 500
    assert grids["srtm3-n44w072"]["nodes"] == 0
    lo, hi = t["elev_m_range"]
    assert -5 < lo < 20 and hi > 1500  # the coast, and Alpine / Pyrenean roads
    assert graph_fr.meta["build_version"] >= 7


def test_us_graph_terrain(graph_us):
    g = graph_us
    t = _check_terrain(g)
    grids = {r["grid"]: r for r in t["grids"]}
    assert grids["srtm3-n44w072"]["nodes"] > 50  # New Hampshire's roads in the SRTM tile
    assert grids["itu-5min"]["nodes"] > 0.99 * g.n_nodes
    # I-70 at the Eisenhower Tunnel (3,400 m): the nodes around it are the high ground of the route
    near = haversine_km(g.lat_deg, g.lon_deg, 39.68, -105.91) < 5.0
    assert near.sum() >= 3 and g.elev_m[near].max() > 3300
    # Denver ~1,610 m; Donner Pass ~2,160 m (I-80 crosses 3 km north of the old pass, at ~2,200 m)
    for (lat, lon), (lo, hi) in {(39.7392, -104.9903): (1550, 1700), (39.3158, -120.3280): (2050, 2300)}.items():
        node, km = g.nearest_node(lat, lon)
        assert km < 4 and lo <= g.elev_m[node] <= hi
    assert 3500 < t["elev_m_range"][1] < 4000


def test_cache_key_includes_the_dem(monkeypatch, mirror):
    from vega_core.graph import build as gb
    from vega_core.terrain import dem

    k0 = gb.cache_key("fr")
    monkeypatch.setattr(dem, "dem_identity", lambda: ["dem-itu-5min/x.npy:1:00"])
    assert gb.cache_key("fr") != k0


def test_jp_and_osm_graphs_have_terrain(graph_jp, mirror):
    from vega_core.graph import load_region

    t = _check_terrain(graph_jp)
    assert [r["grid"] for r in t["grids"] if r["nodes"]] == ["itu-5min"] and t["elev_m_range"][1] > 800
    g = load_region("osm:monaco_osrm.osm.pbf", quiet=True)
    t = _check_terrain(g, two_way_min=0.3, dem_equal_min=0.5)  # Monaco: roads on cliffs of 1 km DEM cells
    assert 0 <= t["elev_m_range"][0] and t["elev_m_range"][1] < 800  # Monaco: the coast to the hills


def test_data_info_prints_the_terrain(graph_fr, capsys):
    import json

    from vega_core.cli import main

    assert main(["data", "info", "fr", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["terrain"] == graph_fr.meta["terrain"]
    assert main(["data", "info", "fr"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "globe-30s" in out and "itu-5min" in out and "elevation" in out and "climb" in out


def test_grade_limit_removes_a_tunnel_hump():
    """A 3-node line whose middle node reads 1,500 m above its neighbours (the DEM over a tunnel): with the
    grade limit the node and the samples are capped at 8 % from the ends, rises still sum, pairs mirror."""
    from vega_core.terrain.profile import MAX_ROAD_GRADE, lipschitz_envelope_m

    lat = np.array([0.0, 0.0, 0.0])
    lon = np.array([0.0, 0.05, 0.10])  # ~5.6 km apart

    def spike(la, lo):
        la, lo = np.asarray(la, float), np.asarray(lo, float)
        z = 1000.0 + 1500.0 * np.exp(-0.5 * ((lo - 0.05) / 0.01) ** 2)
        return z, np.zeros(z.shape, np.int8)

    lat, lon, u, v, L = _edges(lat, lon, [(0, 1), (1, 0), (1, 2), (2, 1)])
    raw = edge_profiles(lat, lon, u, v, L, spike)
    cap = edge_profiles(lat, lon, u, v, L, spike, max_grade=MAX_ROAD_GRADE)
    assert raw.elev_m[1] > 2400
    # the largest surface under the DEM that no sub-segment climbs faster than the limit: by brute force over
    # the samples of the edge 0 -> 1 (min_j z_j + g |x_j - x_1|)
    n0 = int(cap.seg_ptr[1] - cap.seg_ptr[0])
    x = np.linspace(0.0, 1000.0 * L[0], n0 + 1)
    zj = spike(np.zeros(n0 + 1), np.linspace(lon[0], lon[1], n0 + 1))[0]
    assert cap.elev_m[1] == pytest.approx(float(np.min(zj + MAX_ROAD_GRADE * (x[-1] - x))), abs=0.5)
    assert 1000.0 < cap.elev_m[1] <= 1000.0 + MAX_ROAD_GRADE * 1000.0 * L[0] + 0.5
    assert cap.elev_m[0] == raw.elev_m[0] and cap.elev_m[2] == raw.elev_m[2]
    for e in range(4):
        r = cap.seg_rise_m[cap.seg_ptr[e]:cap.seg_ptr[e + 1]].astype(float)
        assert r.sum() == pytest.approx(float(cap.elev_m[v[e]] - cap.elev_m[u[e]]), abs=1e-3)
        # up to the tunnel's midpoint and down from it at the limit, no hump above (the DEM reads 2,500 m)
        z = cap.elev_m[u[e]] + np.r_[0.0, np.cumsum(r)]
        assert z.max() <= max(cap.elev_m[u[e]], cap.elev_m[v[e]]) + 1e-2
        assert np.all(np.abs(r) <= MAX_ROAD_GRADE * 1000.0 * cap.seg_len_km[cap.seg_ptr[e]] + 1e-2)
    assert np.array_equal(cap.seg_rise_m[cap.seg_ptr[1]:cap.seg_ptr[2]],
                          -cap.seg_rise_m[cap.seg_ptr[0]:cap.seg_ptr[1]][::-1])
    # the envelope: never above the DEM, never steeper than the limit along an edge, the DEM where it complies
    z = np.array([100.0, 900.0, 150.0, 160.0])
    t, h, km = np.array([0, 1, 2]), np.array([1, 2, 3]), np.array([2.0, 2.0, 2.0])
    env = lipschitz_envelope_m(z, t, h, 0.08 * 1000.0 * km)
    assert np.allclose(env, [100.0, 260.0, 150.0, 160.0])
    with pytest.raises(ValueError, match="max_grade"):
        edge_profiles(lat, lon, u, v, L, spike, max_grade=0.0)


def test_fr_tunnels_no_longer_read_as_mountains(graph_fr):
    """The Mont-Blanc tunnel's border waypoint (45.86 N, 6.93 E) reads 3,314 m on the 30'' DEM; the road is at
    ~1,300 m: the built graph's profile is grade-limited."""
    from vega_core.terrain.profile import MAX_ROAD_GRADE

    g = graph_fr
    assert g.meta["terrain"]["params"]["max_grade"] == MAX_ROAD_GRADE
    d = haversine_km(g.lat_deg, g.lon_deg, 45.86, 6.93)
    near = d < 3.0
    assert near.any() and float(g.elev_m[near].max()) < 2100.0  # raw DEM 3,314 m; its portals read high
    # steep sub-segments are rare (a grade limit removes humps; ground below the road, e.g. a valley under
    # a viaduct, is kept, so a few steep dips remain)
    grade = np.abs(g.seg_rise_m) / (1000.0 * g.seg_len_km)
    steep = float(g.seg_len_km[grade > 0.10].sum() / g.seg_len_km.sum())
    assert steep < 0.005, steep


def test_no_elevation_model_builds_flat_and_says_so(tmp_cache, monkeypatch):
    """Without the 5' grid (no mirror copy, no itur wheel) a region still builds, loudly, without terrain;
    grade-aware plans then refuse with what to do, and --flat plans work."""
    import vega_core.terrain as terrain
    from vega_core.data.sources import SourceError
    from vega_core.graph import load_region
    from vega_core.planners.api import plan_places
    from vega_core.planners.trip import PlanOptions

    def no_dem(graph, *a, **k):
        raise SourceError("the elevation grid itu-5min is required for terrain: not installed")

    monkeypatch.setattr(terrain, "add_terrain", no_dem)
    with pytest.warns(RuntimeWarning, match="WITHOUT terrain"):
        g = load_region("fr", quiet=True)
    assert not g.has_terrain and "not installed" in g.meta["terrain"]["error"]
    with pytest.raises(ValueError, match="--flat"):
        plan_places(g, "Paris", "Toulouse", planner="optimal")
    trip = plan_places(g, "Paris", "Toulouse", planner="optimal", options=PlanOptions(terrain=False))
    assert trip.feasible and trip.metrics()["climb_m"] == 0.0
