"""Small graphs for planner tests: random synthetic road graphs and cut-outs of real region graphs.

These are test helpers (also handy for the RL code); real graphs come from :mod:`vega_core.graph`.
"""

from __future__ import annotations

import numpy as np

from vega_core.geo import haversine_km
from vega_core.graph.road_graph import RoadGraph


def random_graph(n_nodes: int = 30, seed: int = 0, n_chargers: int = 5, span_deg: float = 2.0,
                 k_near: int = 3, speeds_kmh=(70.0, 90.0, 110.0, 130.0)) -> RoadGraph:
    """A random strongly connected road-like graph.

    Nodes are uniform in a ``span_deg`` square near 45N 2E; each node links both ways to its ``k_near``
    nearest neighbours and along a random Hamiltonian cycle (so the graph is strongly connected). Edge
    length = chord x U(1, 1.25) km (always >= the haversine chord), speed drawn from ``speeds_kmh``.
    """
    if n_nodes < 2:
        raise ValueError("random_graph needs at least 2 nodes")
    rng = np.random.default_rng(seed)
    lat = 45.0 + rng.uniform(0, span_deg, n_nodes)
    lon = 2.0 + rng.uniform(0, span_deg, n_nodes)
    d = haversine_km(lat[:, None], lon[:, None], lat[None, :], lon[None, :])
    pairs = set()
    for i in range(n_nodes):
        for j in np.argsort(d[i])[1:k_near + 1]:
            pairs.add((i, int(j)))
            pairs.add((int(j), i))
    perm = rng.permutation(n_nodes)
    for a, b in zip(perm, np.roll(perm, -1), strict=True):
        pairs.add((int(a), int(b)))
        pairs.add((int(b), int(a)))
    src, dst = np.array(sorted(pairs)).T
    length = d[src, dst] * rng.uniform(1.0, 1.25, src.size)
    speed = rng.choice(np.asarray(speeds_kmh, dtype=np.float32), src.size)
    chargers = np.sort(rng.choice(n_nodes, size=min(n_chargers, n_nodes), replace=False)).astype(np.int32)
    return from_edges("synthetic", lat, lon, src, dst, length, speed, chargers)


def from_edges(region: str, lat, lon, src, dst, length_km, speed_kmh, charger_nodes,
               charger_names: list[str] | None = None, charger_kw=None) -> RoadGraph:
    """Build a :class:`RoadGraph` from an edge list (sorted into CSR order); chargers rated ``charger_kw``
    (kW, one per charger node or a scalar; default 250)."""
    src = np.asarray(src, np.int64)
    order = np.lexsort((np.asarray(dst), src))
    n = len(lat)
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
    ch = np.asarray(charger_nodes, np.int32)
    lat = np.asarray(lat, np.float64)
    lon = np.asarray(lon, np.float64)
    return RoadGraph(region, lat, lon, indptr, np.asarray(dst, np.int32)[order],
                     np.asarray(length_km, np.float64)[order], np.asarray(speed_kmh, np.float32)[order],
                     np.zeros(src.size, np.int8), charger_node=ch, charger_lat_deg=lat[ch], charger_lon_deg=lon[ch],
                     charger_stalls=np.ones(ch.size, np.int32), charger_kw=np.broadcast_to(np.asarray(250.0 if charger_kw is None else charger_kw,
                                                                   np.float32), ch.shape).copy(),
                     charger_name=charger_names or [f"charger {int(c)}" for c in ch])


def cutout(graph: RoadGraph, lat_deg: float, lon_deg: float, radius_km: float) -> tuple[RoadGraph, np.ndarray]:
    """The subgraph induced by nodes within ``radius_km`` of a point.

    Returns
    -------
    (subgraph, old_ids) : ``old_ids[k]`` is the original id of subgraph node ``k``.
    """
    d = haversine_km(graph.lat_deg, graph.lon_deg, lat_deg, lon_deg)
    keep = np.flatnonzero(d <= radius_km)
    new = np.full(graph.n_nodes, -1, np.int64)
    new[keep] = np.arange(keep.size)
    src, dst = graph.edge_source, graph.indices
    m = (new[src] >= 0) & (new[dst] >= 0)
    ch_sites = np.flatnonzero(new[graph.charger_node] >= 0)
    sub = from_edges(f"{graph.region}:cutout", graph.lat_deg[keep], graph.lon_deg[keep], new[src[m]], new[dst[m]],
                     graph.length_km[m], graph.speed_kmh[m], new[graph.charger_node[ch_sites]],
                     [graph.charger_name[s] for s in ch_sites] if graph.charger_name else None)
    return sub, keep


def with_profile(graph: RoadGraph, elev_m, crest_m=None, n_sub: int = 4) -> RoadGraph:
    """``graph`` with a synthetic terrain profile (for tests): node elevations ``elev_m`` (N,) m, and on every
    edge ``n_sub`` equal sub-segments whose elevation runs linearly from tail to head plus a bump of
    ``crest_m`` (E,) m (default 0) peaking mid-edge (a pass between two waypoints). The bump of an edge and of
    its reverse edge are taken as their mean, so a road climbs the same pass both ways."""
    from dataclasses import replace

    elev = np.asarray(elev_m, np.float64)
    src = graph.edge_source.astype(np.int64)
    dst = graph.indices.astype(np.int64)
    crest = np.zeros(graph.n_edges) if crest_m is None else np.asarray(crest_m, np.float64).copy()
    key = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(src, dst, strict=True))}
    rev = np.array([key.get((int(b), int(a)), k) for k, (a, b) in enumerate(zip(src, dst, strict=True))])
    crest = 0.5 * (crest + crest[rev])
    f = np.linspace(0.0, 1.0, n_sub + 1)  # sample positions along each edge
    z = elev[src, None] + (elev[dst] - elev[src])[:, None] * f + crest[:, None] * np.sin(np.pi * f)
    rise = np.diff(z, axis=1)
    seg_ptr = np.arange(graph.n_edges + 1, dtype=np.int64) * n_sub
    seg_len = np.repeat(graph.length_km / n_sub, n_sub)
    return replace(graph, elev_m=elev.astype(np.float32), seg_ptr=seg_ptr, seg_len_km=seg_len.astype(np.float32),
                   seg_rise_m=rise.ravel().astype(np.float32),
                   edge_climb_m=np.clip(rise, 0, None).sum(axis=1).astype(np.float32),
                   edge_descent_m=np.clip(-rise, 0, None).sum(axis=1).astype(np.float32))
