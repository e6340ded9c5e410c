"""Charger sites as their own graph nodes (vega_core.graph.stations): synthetic roads, the real fr graph."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

from vega_core.data.chargers import ChargerSites
from vega_core.geo import EARTH_RADIUS_KM, haversine_km
from vega_core.graph.build import finish_graph
from vega_core.graph.stations import (
    ACCESS_CLASS,
    ATTACH_MAX_KM,
    ATTACH_NODE_KM,
    LEG_DETOUR_FACTOR,
    LEG_MIN_KM,
    LEG_SPEED_KMH,
    attach_stations,
    nearest_edges,
    undirected_edges,
)

KM_LAT = 180.0 / np.pi / EARTH_RADIUS_KM  # degrees of latitude per km


def _road(lon=(5.0, 5.1, 5.3), lat=45.0, oneway=False):
    """A straight east-west road through nodes at ``lon`` (two-way unless ``oneway``)."""
    lon = np.asarray(lon, float)
    la = np.full(lon.size, lat)
    a = np.arange(lon.size - 1)
    u, v = (a, a + 1) if oneway else (np.concatenate([a, a + 1]), np.concatenate([a + 1, a]))
    if oneway:  # close the loop so the graph stays strongly connected: a return road north of it
        la = np.concatenate([la, [lat + 0.2]])
        lon = np.concatenate([lon, [lon.mean()]])
        u = np.concatenate([u, [a[-1] + 1, lon.size - 1]])
        v = np.concatenate([v, [lon.size - 1, 0]])
    length = haversine_km(la[u], lon[u], la[v], lon[v])
    g, _ = finish_graph("t", la, lon, u, v, length, np.full(u.size, 90.0), np.zeros(u.size, np.int8))
    return g


def _sites(lat, lon):
    k = len(lat)
    return ChargerSites([f"s{i}" for i in range(k)], np.asarray(lat, float), np.asarray(lon, float),
                        np.arange(1, k + 1, dtype=np.int32), np.full(k, 250, np.float32), ["FR"] * k)


def _edges(g):
    return {(int(a), int(b)): (float(length), float(s), int(c)) for a, b, length, s, c in
            zip(g.edge_source, g.indices, g.length_km, g.speed_kmh, g.road_class, strict=True)}


def _check_graph(g, road_km_before: float, access: int):
    assert np.all(g.length_km > 0)
    assert not np.any(g.edge_source == g.indices)
    pair = g.edge_source.astype(np.int64) * g.n_nodes + g.indices
    assert np.unique(pair).size == pair.size
    assert connected_components(g.to_scipy(), directed=True, connection="strong")[0] == 1
    # splits keep the road length
    assert g.length_km[g.road_class != access].sum() == pytest.approx(road_km_before, rel=1e-12)


def test_site_beside_an_edge_splits_it_and_gets_its_own_node():
    g0 = _road()
    total = g0.length_km.sum()
    site_lat, site_lon = 45.0 + 1.0 * KM_LAT, 5.05  # 1 km north of the middle of edge 0-1
    r = attach_stations(g0, _sites([site_lat], [site_lon]), ["road"], {"road": 90.0})
    g = r.graph
    access = r.road_classes.index(ACCESS_CLASS)
    assert r.road_classes == ["road", ACCESS_CLASS] and r.class_speed_kmh[ACCESS_CLASS] == LEG_SPEED_KMH
    _check_graph(g, total, access)
    assert g.n_nodes == 3 + 2  # one split node, one site node
    site = int(g.charger_node[0])
    assert (g.lat_deg[site], g.lon_deg[site]) == (site_lat, site_lon)
    assert (g.charger_lat_deg[0], g.charger_lon_deg[0]) == (site_lat, site_lon)
    p = 3  # the split node, at the foot point
    assert g.lat_deg[p] == pytest.approx(45.0, abs=1e-9) and g.lon_deg[p] == pytest.approx(5.05, abs=1e-9)
    e = _edges(g)
    l01 = haversine_km(45.0, 5.0, 45.0, 5.1)
    assert (0, 1) not in e and (1, 0) not in e
    assert e[(0, p)][0] + e[(p, 1)][0] == pytest.approx(l01, rel=1e-12)
    assert e[(1, p)][0] + e[(p, 0)][0] == pytest.approx(l01, rel=1e-12)
    assert e[(0, p)][0] == pytest.approx(l01 / 2, rel=1e-6)
    assert e[(0, p)][1:] == e[(p, 1)][1:] == (90.0, 0)
    leg = haversine_km(site_lat, site_lon, g.lat_deg[p], g.lon_deg[p]) * LEG_DETOUR_FACTOR
    assert leg == pytest.approx(1.3, rel=1e-4)
    for k in ((p, site), (site, p)):
        assert e[k] == (pytest.approx(leg, rel=1e-12), LEG_SPEED_KMH, access)
    assert g.charger_attach_km[0] == pytest.approx(1.0, rel=1e-4)
    m = r.meta
    assert m["chargers"] == 1 and m["chargers_unattached"] == 0 and m["charger_edges_split"] == 1
    assert m["charger_attach_mode"] == "edge-split" and m["charger_attach_max_km"] == ATTACH_MAX_KM


def test_site_near_an_end_node_attaches_to_it():
    g0 = _road()
    site_lat, site_lon = 45.0 + 0.3 * KM_LAT, 5.1 + 0.02 / 78.7  # 0.3 km off the road, 20 m from node 1
    r = attach_stations(g0, _sites([site_lat], [site_lon]), ["road"])
    g = r.graph
    assert g.n_nodes == 4 and r.meta["charger_edges_split"] == 0 and r.meta["charger_attached_at_node"] == 1
    site = int(g.charger_node[0])
    e = _edges(g)
    assert (1, site) in e and (site, 1) in e and {(0, 1), (1, 0), (1, 2), (2, 1)} <= set(e)
    assert e[(1, site)][0] == pytest.approx(haversine_km(site_lat, site_lon, 45.0, 5.1) * LEG_DETOUR_FACTOR)
    # a site exactly on a node still gets its own node and a LEG_MIN_KM leg
    r = attach_stations(g0, _sites([45.0], [5.1]), ["road"])
    site = int(r.graph.charger_node[0])
    assert site == 3 and _edges(r.graph)[(1, site)][0] == LEG_MIN_KM and r.graph.charger_attach_km[0] == 0.0


def test_two_sites_on_one_edge_split_it_twice_in_order():
    g0 = _road()
    total = g0.length_km.sum()
    # listed east first: the split chain must still run 0 -> west point -> east point -> 1
    r = attach_stations(g0, _sites([45.0 + 0.5 * KM_LAT, 45.0 - 0.7 * KM_LAT], [5.075, 5.025]), ["road"])
    g = r.graph
    access = r.road_classes.index(ACCESS_CLASS)
    _check_graph(g, total, access)
    assert r.meta["charger_edges_split"] == 1 and r.meta["charger_split_nodes"] == 2
    west = 3 + int(np.argmin(g.lon_deg[3:5]))
    east = 3 + int(np.argmax(g.lon_deg[3:5]))
    assert g.lon_deg[west] == pytest.approx(5.025) and g.lon_deg[east] == pytest.approx(5.075)
    e = _edges(g)
    l01 = haversine_km(45.0, 5.0, 45.0, 5.1)
    chain = [(0, west), (west, east), (east, 1)]
    assert all(k in e for k in chain) and all(k[::-1] in e for k in chain)
    assert [e[k][0] for k in chain] == pytest.approx([l01 / 4, l01 / 2, l01 / 4], rel=1e-6)
    assert sum(e[k][0] for k in chain) == pytest.approx(l01, rel=1e-12)
    # each site hangs off its own foot point, in input order
    assert (east, int(g.charger_node[0])) in e and (west, int(g.charger_node[1])) in e
    assert g.charger_name == ["s0", "s1"]


def test_sites_closer_than_the_node_threshold_share_a_split_node():
    g0 = _road()
    d = ATTACH_NODE_KM / 2 / 78.7  # 25 m apart along the road
    r = attach_stations(g0, _sites([45.001, 44.999], [5.05, 5.05 + d]), ["road"])
    g = r.graph
    assert r.meta["charger_split_nodes"] == 1 and g.n_nodes == 3 + 1 + 2
    e = _edges(g)
    assert (3, int(g.charger_node[0])) in e and (3, int(g.charger_node[1])) in e


def test_far_site_is_not_attached_and_counted():
    g0 = _road()
    r = attach_stations(g0, _sites([45.0 + 10.0 * KM_LAT, 45.0 + 0.2 * KM_LAT], [5.2, 5.2]), ["road"])
    m = r.meta
    assert m["chargers"] == 1 and m["chargers_unattached"] == 1 and m["charger_sites_considered"] == 2
    assert r.graph.charger_name == ["s1"] and r.graph.charger_attach_km[0] == pytest.approx(0.2, rel=1e-3)
    r = attach_stations(g0, _sites([], []), ["road"])
    assert r.graph.n_nodes == 3 and r.meta["chargers"] == 0 and r.meta["charger_attach_mean_km"] is None


def test_one_way_edge_is_split_in_its_own_direction_only():
    g0 = _road(lon=(5.0, 5.1), oneway=True)
    total = g0.length_km.sum()
    r = attach_stations(g0, _sites([45.0 + 0.5 * KM_LAT], [5.05]), ["road"])
    g = r.graph
    _check_graph(g, total, 1)
    e = _edges(g)
    p = 3
    assert (0, p) in e and (p, 1) in e and (1, p) not in e and (p, 0) not in e and (0, 1) not in e


def test_nearest_edge_is_the_true_minimum_over_all_edges():
    rng = np.random.default_rng(3)
    lat = 45.0 + rng.uniform(0, 1.0, 400)
    lon = 5.0 + rng.uniform(0, 1.4, 400)
    ea = rng.integers(0, 400, 900)
    eb = rng.integers(0, 400, 900)
    keep = ea != eb
    ea, eb = np.minimum(ea, eb)[keep], np.maximum(ea, eb)[keep]
    slat = 45.0 + rng.uniform(0, 1.0, 300)
    slon = 5.0 + rng.uniform(0, 1.4, 300)
    ne = nearest_edges(lat, lon, ea, eb, slat, slon, sample_km=0.5, k=16)
    # brute force in the same tangent plane
    c = np.cos(np.radians(slat))[:, None]
    r = np.pi / 180 * EARTH_RADIUS_KM
    ax, ay = (lon[ea] - slon[:, None]) * c * r, (lat[ea] - slat[:, None]) * r
    dx, dy = (lon[eb] - lon[ea]) * c * r, (lat[eb] - lat[ea]) * r
    t = np.clip(-(ax * dx + ay * dy) / (dx * dx + dy * dy), 0, 1)
    best = np.sqrt((ax + t * dx) ** 2 + (ay + t * dy) ** 2).min(axis=1)
    got = np.hypot((ne.lon_deg - slon) * c[:, 0] * r, (ne.lat_deg - slat) * r)
    assert np.all(got <= best + 0.25 + 1e-9)  # the documented bound: SAMPLE_KM / 2
    assert np.mean(np.isclose(got, best, atol=1e-9)) > 0.95
    assert np.all((ne.t >= 0) & (ne.t <= 1)) and np.all(ne.a < ne.b)


# ---------------------------------------------------------------------------------------------- real graph
def test_fr_sites_are_nodes_at_their_raw_coordinates(graph_fr_tesla, mirror):
    from vega_core.data.chargers import load_chargers

    g = graph_fr_tesla
    m = g.meta
    assert m["charger_source"] == "sc-eu-2026" and m["charger_attach_mode"] == "edge-split"
    assert m["chargers"] + m["chargers_unattached"] == m["charger_sites_considered"] == 263
    assert m["chargers"] == g.charger_node.size > 200
    assert m["road_classes"][-1] == ACCESS_CLASS and m["class_speed_kmh"][ACCESS_CLASS] == LEG_SPEED_KMH
    access = m["road_classes"].index(ACCESS_CLASS)
    # every charger node is at the raw site coordinate, and the raw list is the source's FR sites
    assert np.array_equal(g.lat_deg[g.charger_node], g.charger_lat_deg)
    assert np.array_equal(g.lon_deg[g.charger_node], g.charger_lon_deg)
    raw = load_chargers("sc-eu-2026", ("FR",))
    raw_xy = set(zip(raw.lat_deg.tolist(), raw.lon_deg.tolist(), strict=True))
    assert set(zip(g.charger_lat_deg.tolist(), g.charger_lon_deg.tolist(), strict=True)) <= raw_xy
    # exactly one in- and one out-edge per site node, both access legs to the same attach point
    src = g.edge_source
    node = g.charger_node
    assert np.unique(node).size == node.size
    assert np.array_equal(np.diff(g.indptr)[node], np.ones(node.size))
    assert np.array_equal(np.bincount(g.indices, minlength=g.n_nodes)[node], np.ones(node.size))
    out_e = g.indptr[node]
    assert np.all(g.road_class[out_e] == access)
    in_e = np.flatnonzero(np.isin(g.indices, node))
    assert np.all(g.road_class[in_e] == access)
    assert np.array_equal(np.sort(src[in_e]), np.sort(g.indices[out_e]))
    # access legs only touch site nodes; their lengths follow the rule
    is_site = np.zeros(g.n_nodes, bool)
    is_site[node] = True
    legs = g.road_class == access
    assert np.all(is_site[src[legs]] ^ is_site[g.indices[legs]])
    attach = g.indices[out_e]
    d = haversine_km(g.charger_lat_deg, g.charger_lon_deg, g.lat_deg[attach], g.lon_deg[attach])
    assert np.allclose(g.charger_attach_km, d)
    assert np.allclose(g.length_km[out_e], np.maximum(d * LEG_DETOUR_FACTOR, LEG_MIN_KM))
    assert np.all(g.speed_kmh[legs] == LEG_SPEED_KMH)
    assert g.charger_attach_km.max() <= ATTACH_MAX_KM
    assert m["charger_attach_mean_km"] == pytest.approx(g.charger_attach_km.mean())
    assert m["charger_edges_split"] > 100
    # the splits keep the road length: road edges sum to the network before attaching
    assert g.length_km[~legs].sum() == pytest.approx(2 * m["road_km"], rel=1e-3)
    assert m["charger_access_km"] == pytest.approx(g.length_km[legs].sum())
    assert np.all(g.length_km > 0) and not np.any(src == g.indices)


def test_fr_attach_keeps_the_road_network(graph_fr_tesla, mirror):
    from vega_core.data.chargers import load_chargers
    from vega_core.graph.build import REGIONS, _tm_edges

    edges, info = _tm_edges(REGIONS["fr"], lambda k: None)
    g0, _ = finish_graph("fr", *edges)
    sites = load_chargers("sc-eu-2026", ("FR",))
    r = attach_stations(g0, sites, info["road_classes"], info["class_speed_kmh"])
    access = r.road_classes.index(ACCESS_CLASS)
    _check_graph(r.graph, g0.length_km.sum(), access)
    # the old road nodes keep their ids and coordinates; the cached graph is the same graph (with the terrain,
    # the build's last step)
    assert np.array_equal(r.graph.lat_deg[:g0.n_nodes], g0.lat_deg)
    from vega_core.terrain import add_terrain

    add_terrain(r.graph)
    assert r.graph.content_hash() == graph_fr_tesla.content_hash()
    assert undirected_edges(r.graph)[0].size > undirected_edges(g0)[0].size
