"""The graph core: a directed edge list cleaned into a :class:`~vega_core.graph.road_graph.RoadGraph` (largest
strongly connected component, CSR, no self-loops or parallel edges), used by the region build
(:mod:`vega_core.graph.build`) and again after the chargers are attached (:mod:`vega_core.graph.stations`)."""

from __future__ import annotations

import numpy as np

from vega_core.graph.road_graph import RoadGraph

SPEED_MIN_KMH, SPEED_MAX_KMH = 5.0, 140.0


def finish_graph(region: str, lat: np.ndarray, lon: np.ndarray, u: np.ndarray, v: np.ndarray,
                 length_km: np.ndarray, speed_kmh: np.ndarray, road_class: np.ndarray) -> tuple[RoadGraph, dict]:
    """Clean directed edges into a :class:`RoadGraph` (largest SCC, CSR, no self-loops or parallel edges).

    Parameters
    ----------
    lat, lon : (N,) float64
        Node coordinates, degrees.
    u, v : (E,) int
        Directed edge tails/heads.
    length_km : (E,) float64
        Edge lengths, km.
    speed_kmh : (E,) float
        Speeds, km/h (clipped to [5, 140]).
    road_class : (E,) int8

    Returns
    -------
    graph, stats : RoadGraph without chargers, and counts of what was dropped.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    n = lat.shape[0]
    u = np.asarray(u, np.int64)
    v = np.asarray(v, np.int64)
    keep = (u != v) & (length_km > 0)
    stats = {"self_loops_dropped": int((u == v).sum()), "zero_length_dropped": int(((u != v) & ~(length_km > 0)).sum())}
    u, v, length_km, speed_kmh, road_class = u[keep], v[keep], length_km[keep], speed_kmh[keep], road_class[keep]
    speed_kmh = np.clip(speed_kmh, SPEED_MIN_KMH, SPEED_MAX_KMH)
    # dedupe parallel edges: shortest first, then fastest
    order = np.lexsort((-speed_kmh, length_km, v, u))
    u, v, length_km, speed_kmh, road_class = u[order], v[order], length_km[order], speed_kmh[order], road_class[order]
    first = np.ones(u.size, bool)
    first[1:] = (u[1:] != u[:-1]) | (v[1:] != v[:-1])
    stats["parallel_dropped"] = int((~first).sum())
    u, v, length_km, speed_kmh, road_class = u[first], v[first], length_km[first], speed_kmh[first], road_class[first]
    # largest strongly connected component
    a = csr_matrix((np.ones(u.size, np.int8), (u, v)), shape=(n, n))
    ncomp, labels = connected_components(a, directed=True, connection="strong")
    sizes = np.bincount(labels)
    big = int(np.argmax(sizes))
    in_big = labels == big
    stats.update(components=int(ncomp), components_dropped=int(ncomp - 1), nodes_dropped=int((~in_big).sum()))
    ek = in_big[u] & in_big[v]
    stats["edges_dropped"] = int((~ek).sum())
    new_id = np.full(n, -1, np.int64)
    new_id[in_big] = np.arange(int(in_big.sum()))
    u, v = new_id[u[ek]], new_id[v[ek]]
    length_km, speed_kmh, road_class = length_km[ek], speed_kmh[ek], road_class[ek]
    # CSR (sorted by tail, then head)
    order = np.lexsort((v, u))
    u, v, length_km, speed_kmh, road_class = u[order], v[order], length_km[order], speed_kmh[order], road_class[order]
    nn = int(in_big.sum())
    indptr = np.zeros(nn + 1, np.int64)
    np.cumsum(np.bincount(u, minlength=nn), out=indptr[1:])
    g = RoadGraph(region=region, lat_deg=np.ascontiguousarray(lat[in_big], np.float64),
                  lon_deg=np.ascontiguousarray(lon[in_big], np.float64), indptr=indptr,
                  indices=v.astype(np.int32), length_km=length_km.astype(np.float64),
                  speed_kmh=speed_kmh.astype(np.float32), road_class=road_class.astype(np.int8))
    # undirected road length: each two-way pair counted once
    key = u * nn + v
    rkey = v * nn + u
    twoway = np.isin(rkey, key, assume_unique=True)
    stats["road_km"] = float(length_km[~twoway].sum() + 0.5 * length_km[twoway].sum())
    stats["oneway_edges"] = int((~twoway).sum())
    return g, stats
