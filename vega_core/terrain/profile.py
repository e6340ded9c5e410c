"""Terrain profile of every edge of a road graph: node elevations, sub-segment rises, climb and descent.

Edge geometry: every edge of a built graph is a straight chord between its end nodes, straight in lat/lon
(Travel Mapping / MLIT / OSM segments join consecutive waypoints; an edge split at a charger's attach point
is split along that chord; an access leg to a site is the straight line times a detour factor, see
:mod:`vega_core.graph.stations`). Its ``length_km`` is the chord's haversine length (times the detour factor
on access legs).

Sampling: edge ``e`` of length ``L`` is split into ``n`` equal sub-segments, ``n = ceil(L / max_seg_km)`` (at
least 1, and the larger of the two directions' counts on a two-way pair), so each is at most
:data:`MAX_SEG_KM` long; the terrain is sampled at the ``n + 1`` points ``k / n`` along the chord
(linear in lat/lon, the longitude difference wrapped). The end samples *are* the node elevations, so the
rises of an edge sum to ``elev_m[head] - elev_m[tail]``. Both directions of a two-way pair are sampled at the
same points (computed once from the lower node id to the higher), so a reverse edge is an exact mirror: the
same sub-segment lengths reversed and the rises reversed and negated. Elevations are rounded to float32 (as
stored) before the rises are taken.

Travel Mapping waypoints are often km apart and passes lie between them: the 1 km samples find the terrain
between waypoints (as well as the DEM resolves it; the 5' grid smooths a pass over ~9 km).

Road grade limit (``max_grade``, the builds use :data:`MAX_ROAD_GRADE`): the DEM is the ground surface, so a
tunnel reads as the mountain above it (the Mont-Blanc tunnel's border waypoint: 3,314 m on GLOBE, the road is
at ~1,300 m) and a chord cutting across a hillside as a hump. Roads of this graph do not climb steeper than a
few per cent over kilometres, so the profile is limited to ``max_grade``: node elevations become the largest
surface below the DEM that no road path climbs faster than ``max_grade`` (``z'(v) = min_u z(u) + g d(u, v)``
over road distance ``d``: one multi-source Dijkstra), and the interior samples of each edge become the same
envelope along the edge with the end nodes fixed (``z'_k = min_j z_j + g |x_k - x_j|``). Humps (tunnels, cut hillsides) go; ground below the road
(a viaduct over a valley) is kept, and lowers its approaches to the same grade: a smaller error, documented.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

#: longest sub-segment of a terrain profile, km (each edge is split into ceil(length / this) equal parts)
MAX_SEG_KM = 1.0
#: steepest sustained grade of the road profile in built graphs (rise / run): motorway design limits are 4-7 %
#: (AASHTO: 6 % on mountain Interstates; French autoroutes 7 %); 8 % leaves room for steeper trunk roads
MAX_ROAD_GRADE = 0.08
#: everything the profile depends on besides the DEM and the graph (part of the graph cache key)
PROFILE_PARAMS: dict = {"max_seg_km": MAX_SEG_KM, "geometry": "straight chord in lat/lon", "dtype": "float32",
                        "pair": "shared samples, n = max of both directions", "max_grade": MAX_ROAD_GRADE,
                        "grade_limit": "lower Lipschitz envelope over the sample chains, nodes shared"}


@dataclass
class TerrainProfile:
    """The terrain arrays of a graph (see :class:`vega_core.graph.road_graph.RoadGraph` for the fields)."""

    elev_m: np.ndarray
    """(N,) float32 node elevation, m"""
    seg_ptr: np.ndarray
    """(E+1,) int64 CSR pointer of the sub-segments of each edge"""
    seg_len_km: np.ndarray
    """(S,) float32 sub-segment length, km"""
    seg_rise_m: np.ndarray
    """(S,) float32 sub-segment rise, m (> 0 uphill)"""
    edge_climb_m: np.ndarray
    """(E,) float32 sum of the positive rises of each edge, m"""
    edge_descent_m: np.ndarray
    """(E,) float32 minus the sum of the negative rises of each edge, m (>= 0)"""
    node_grid: np.ndarray
    """(N,) int8 index of the DEM grid that served each node"""
    sample_grid: np.ndarray
    """(Q,) int8 index of the DEM grid that served each interior sample point (Q = S - E)"""


def _wrap_deg(d: np.ndarray) -> np.ndarray:
    return (d + 180.0) % 360.0 - 180.0


def lipschitz_envelope_m(z_m: np.ndarray, u: np.ndarray, v: np.ndarray, run_m: np.ndarray) -> np.ndarray:
    """(P,) the largest values ``<= z_m`` that differ by at most ``run_m[i]`` across every link ``u[i] - v[i]``
    (links taken both ways; the shorter of parallel ones): ``z'(p) = min_q z(q) + d(q, p)`` with ``d`` the
    shortest-path distance over the links, m. One Dijkstra from a virtual source joined to every point ``q``
    at ``z(q) - min z``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    z = np.asarray(z_m, np.float64)
    n = z.size
    if n == 0:
        return z
    zmin = float(z.min())
    u = np.asarray(u, np.int64)
    v = np.asarray(v, np.int64)
    run = np.asarray(run_m, np.float64)
    src, dst, w = np.r_[u, v], np.r_[v, u], np.r_[run, run]
    order = np.lexsort((w, dst, src))
    src, dst, w = src[order], dst[order], w[order]
    first = np.ones(src.size, bool)
    first[1:] = (src[1:] != src[:-1]) | (dst[1:] != dst[:-1])
    src = np.r_[src[first], np.full(n, n)]
    dst = np.r_[dst[first], np.arange(n)]
    w = np.r_[w[first], z - zmin] + 1e-9  # > 0: scipy's sparse graphs drop explicit zeros
    m = coo_matrix((w, (src, dst)), shape=(n + 1, n + 1)).tocsr()
    d = dijkstra(m, directed=True, indices=n)[:n]
    return np.minimum(z, d + zmin)


def _grade_limited(z, z_node, first, n_seg, k, interior, edge_of, tail, head, flip, rev, length_km, max_grade):
    """The samples ``z`` (all edges, ends included) and node elevations as one grade-limited surface: the lower
    Lipschitz envelope (:func:`lipschitz_envelope_m`) over the chain of samples of every road, nodes shared,
    each sub-segment allowing ``max_grade`` x its length. A two-way pair is one chain (the edge from the
    lower node id; its reverse reads the same points), so reverse edges stay exact mirrors."""
    n_nodes = z_node.size
    pair_km = length_km.copy()  # a pair's sub-segments: the shorter of its two lengths
    has = rev >= 0
    pair_km[has] = np.minimum(length_km[has], length_km[rev[has]])
    canon = ~flip | ~has
    vid = np.full(z.size, -1, np.int64)  # the surface point of every sample position
    vid[first] = tail
    vid[first + n_seg] = head
    ci = interior & canon[edge_of]
    vid[ci] = n_nodes + np.arange(int(ci.sum()))
    fi = interior & ~canon[edge_of]
    e_f = edge_of[fi]
    vid[fi] = vid[first[rev[e_f]] + (n_seg[e_f] - k[fi])]  # sample k of e is sample n - k of its reverse
    zv = np.r_[z_node, z[ci]]
    link = np.flatnonzero(canon[edge_of] & (k < n_seg[edge_of]))  # position i -> i + 1 within a chain
    run_m = max_grade * 1000.0 * pair_km[edge_of[link]] / n_seg[edge_of[link]]
    env = lipschitz_envelope_m(zv, vid[link], vid[link + 1], run_m)
    return env[vid], env[:n_nodes].astype(np.float32)


def edge_profiles(lat_deg: np.ndarray, lon_deg: np.ndarray, tail: np.ndarray, head: np.ndarray,
                  length_km: np.ndarray, sample, max_seg_km: float = MAX_SEG_KM,
                  max_grade: float | None = None) -> TerrainProfile:
    """Terrain profile of directed straight edges (module docstring), vectorised over all edges.

    Parameters
    ----------
    lat_deg, lon_deg : (N,) float64
        Node coordinates, degrees.
    tail, head : (E,) int
        End nodes of each directed edge.
    length_km : (E,) float64
        Edge lengths, km (> 0).
    sample : callable
        ``sample(lat_deg, lon_deg) -> (elev_m, grid)`` on (P,) arrays, e.g.
        :meth:`vega_core.terrain.dem.DemStack.sample` (``grid``: int index of the grid serving each point).
    max_seg_km : float
        Longest sub-segment, km.
    max_grade : float or None
        Limit the profile to this grade (rise / run; module docstring); None: the DEM as it is.

    Returns
    -------
    TerrainProfile
    """
    if not max_seg_km > 0:
        raise ValueError(f"max_seg_km must be > 0, got {max_seg_km}")
    lat_deg = np.asarray(lat_deg, np.float64)
    lon_deg = np.asarray(lon_deg, np.float64)
    tail = np.asarray(tail, np.int64)
    head = np.asarray(head, np.int64)
    length_km = np.asarray(length_km, np.float64)
    n_nodes, n_edges = lat_deg.size, tail.size
    if np.any(~(length_km > 0)):
        raise ValueError("every edge needs a positive length_km")
    if max_grade is not None and not max_grade > 0:
        raise ValueError(f"max_grade must be > 0 (rise / run), got {max_grade}")
    z_node, node_grid = sample(lat_deg, lon_deg)
    z_node = np.asarray(z_node, np.float64)
    elev = z_node.astype(np.float32)
    # sub-segments per edge: the larger count of the two directions of a two-way pair
    n_seg = np.maximum(1, np.ceil(length_km / max_seg_km)).astype(np.int64)
    key = tail * n_nodes + head
    order = np.argsort(key, kind="stable")
    skey = key[order]
    pos = np.minimum(np.searchsorted(skey, head * n_nodes + tail), max(n_edges - 1, 0))
    rev = np.full(n_edges, -1, np.int64)
    if n_edges:
        has = skey[pos] == head * n_nodes + tail
        rev[has] = order[pos[has]]
        n_seg[has] = np.maximum(n_seg[has], n_seg[rev[has]])
    seg_ptr = np.zeros(n_edges + 1, np.int64)
    np.cumsum(n_seg, out=seg_ptr[1:])
    # samples k = 0..n of every edge; interior ones (0 < k < n) from the DEM, at the canonical fraction
    # m / n along a -> b (a = lower node id), m = k forward or n - k when the edge runs from b to a
    edge_of = np.repeat(np.arange(n_edges), n_seg + 1)
    first = seg_ptr[:-1] + np.arange(n_edges)  # index of sample k = 0 of each edge
    k = np.arange(edge_of.size) - first[edge_of]
    n_e = n_seg[edge_of]
    interior = (k > 0) & (k < n_e)
    flip = tail > head
    a, b = np.minimum(tail, head), np.maximum(tail, head)
    ei = edge_of[interior]
    m = np.where(flip[ei], n_e[interior] - k[interior], k[interior])
    frac = m / n_e[interior]
    la, lo = lat_deg[a[ei]], lon_deg[a[ei]]
    q_lat = la + frac * (lat_deg[b[ei]] - la)
    q_lon = _wrap_deg(lo + frac * _wrap_deg(lon_deg[b[ei]] - lo))
    z_q, sample_grid = sample(q_lat, q_lon)
    z_q = np.asarray(z_q, np.float64)
    z = np.empty(edge_of.size, np.float64)
    z[interior] = z_q
    z[first] = elev[tail]
    z[first + n_seg] = elev[head]
    if max_grade is not None and n_edges:
        z, elev = _grade_limited(z, z_node, first, n_seg, k, interior, edge_of, tail, head, flip, rev, length_km,
                                 max_grade)
    z[interior] = z[interior].astype(np.float32)
    # rises between consecutive samples of one edge (drop the pairs that straddle two edges)
    d = np.diff(z)
    keep = np.ones(d.size, bool)
    keep[first[1:] - 1] = False
    rise = d[keep].astype(np.float32)
    seg_len = np.repeat(length_km / n_seg, n_seg).astype(np.float32)
    if n_edges:
        climb = np.add.reduceat(np.maximum(rise.astype(np.float64), 0.0), seg_ptr[:-1])
        descent = -np.add.reduceat(np.minimum(rise.astype(np.float64), 0.0), seg_ptr[:-1])
    else:
        climb = descent = np.zeros(0)
    return TerrainProfile(elev_m=elev, seg_ptr=seg_ptr, seg_len_km=seg_len, seg_rise_m=rise,
                          edge_climb_m=climb.astype(np.float32), edge_descent_m=descent.astype(np.float32),
                          node_grid=np.asarray(node_grid, np.int8), sample_grid=np.asarray(sample_grid, np.int8))


def add_terrain(graph, dem=None, max_seg_km: float = MAX_SEG_KM, max_grade: float | None = MAX_ROAD_GRADE) -> dict:
    """Fill the terrain arrays of ``graph`` in place (``elev_m``, ``seg_*``, ``edge_climb_m``, ``edge_descent_m``).

    Parameters
    ----------
    graph : vega_core.graph.road_graph.RoadGraph
        A graph whose edges are straight chords (every built graph, site nodes and access legs included).
    dem : vega_core.terrain.dem.DemStack, optional
        Default :func:`vega_core.terrain.dem.load_dem`.
    max_seg_km : float
        Longest sub-segment, km.
    max_grade : float or None
        Road grade limit of the profile (default :data:`MAX_ROAD_GRADE`; None: the raw DEM).

    Returns
    -------
    dict
        The ``meta["terrain"]`` record: the grids (name, source, sha256, resolution, nodes and samples each
        served), the missing optional grids, the sub-segment count, the elevation range (m), the total climb
        and descent over all directed edges (m; a two-way road counts its ascent and its descent once each),
        the profile parameters and the time taken (s).
    """
    from vega_core.terrain.dem import load_dem

    t0 = time.perf_counter()
    dem = load_dem() if dem is None else dem
    p = edge_profiles(graph.lat_deg, graph.lon_deg, graph.edge_source, graph.indices, graph.length_km,
                      dem.sample, max_seg_km=max_seg_km, max_grade=max_grade)
    graph.elev_m, graph.seg_ptr, graph.seg_len_km, graph.seg_rise_m = p.elev_m, p.seg_ptr, p.seg_len_km, p.seg_rise_m
    graph.edge_climb_m, graph.edge_descent_m = p.edge_climb_m, p.edge_descent_m
    info = dem.describe(p.node_grid, "nodes")
    samples = np.bincount(p.sample_grid.astype(np.int64), minlength=len(dem.grids))
    for r, c in zip(info["grids"], samples, strict=True):
        r["interior_samples"] = int(c)
    info.update({
        "params": dict(PROFILE_PARAMS, max_seg_km=max_seg_km, max_grade=max_grade),
        "sub_segments": int(p.seg_len_km.size),
        "elev_m_range": [float(p.elev_m.min()), float(p.elev_m.max())] if p.elev_m.size else None,
        "climb_m_total": float(p.edge_climb_m.sum(dtype=np.float64)),
        "descent_m_total": float(p.edge_descent_m.sum(dtype=np.float64)),
        "terrain_s": round(time.perf_counter() - t0, 3),
    })
    return info
