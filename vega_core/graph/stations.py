"""Charging stations as their own graph nodes, joined to the road network by access legs.

Every charger site becomes a node at its *own* raw coordinate (a site node is at distance 0 from the
site), connected in both directions to the nearest point of the road network:

1. **Nearest edge.** Edges are straight segments between their end nodes. Candidates come from a KD-tree
   (unit-sphere xyz) over points sampled along every undirected edge every :data:`SAMPLE_KM` (end nodes
   included); the :data:`K_CANDIDATES` samples nearest a site name its candidate edges, and the site's
   point-to-segment projection onto each candidate is taken in a local equirectangular tangent plane at the
   site's latitude (a segment straight in lat/lon is straight in that plane, so the projection and the
   samples describe the same segment). The minimum over the candidates is exact unless a better edge has
   none of the ``k`` nearest samples; then it is at most ``SAMPLE_KM / 2`` farther than the true nearest
   edge (the true edge has a sample within ``SAMPLE_KM / 2`` of its foot point, and every returned sample is
   closer than that one). Everything is vectorised numpy: no Python loop runs over edges or sites.
2. **Threshold.** A site whose foot point P is farther than :data:`ATTACH_MAX_KM` (haversine) is not
   attached and only counted (``chargers_unattached``): it is off the region's road network.
3. **Attach point.** With P at fraction ``t`` along edge A-B: when P is within :data:`ATTACH_NODE_KM` of an
   end node, that node is the attach point (no split). Otherwise the edge is split at P: a new road node at
   P; ``A->B`` (length L) becomes ``A->P`` (``t*L``) and ``P->B`` (``(1-t)*L``), same speed and class, and
   the reverse edge ``B->A`` (its own length L'), when it exists, is split at the same P (``B->P`` =
   ``(1-t)*L'``, ``P->A`` = ``t*L'``). Lengths are fractions of the original *edge length* so the sum is
   preserved exactly (up to float rounding). Several sites on one edge split it at all their points, in
   order of ``t``; split points closer than :data:`ATTACH_NODE_KM` along the edge (sorted neighbours, chained)
   share one node, at the first of them, so no edge of the split chain is shorter than that.
4. **Legs.** A site node at the raw site coordinate, and two access legs ``attach->site`` and
   ``site->attach`` of length ``max(haversine(site, attach) * LEG_DETOUR_FACTOR, LEG_MIN_KM)``, speed
   :data:`LEG_SPEED_KMH`, road class :data:`ACCESS_CLASS` (appended to ``meta["road_classes"]``). A site
   exactly on a node still gets its own node and a :data:`LEG_MIN_KM` leg. Two sites at one coordinate get
   two site nodes.
5. **CSR.** The augmented edge list goes through :func:`vega_core.graph.finish.finish_graph` again. No edge
   can be dropped there: every new edge touches a new node (so no parallel edge), has a positive length and
   each new node lies on a two-way leg or on the split chain of an edge whose ends are in the strongly
   connected graph; :func:`attach_stations` checks it and raises ``RuntimeError`` otherwise. Node ids of the
   input graph are unchanged; split nodes come next, then site nodes (in site order).

Constants
---------
:data:`ATTACH_MAX_KM` = 5.0 km
    the snap threshold used so far (``SNAP_MAX_KM``): a Supercharger is at an exit or in town, a site
    farther than 5 km from every graph road is served by roads the graph does not have.
:data:`ATTACH_NODE_KM` = 0.05 km
    50 m: below the coordinate precision of the site lists (supercharge.info positions a site's parking lot,
    not its stalls) and far below an edge; splitting closer than that would only add tiny edges.
:data:`LEG_DETOUR_FACTOR` = 1.3
    road distance over straight-line distance for the last metres to the site: the network circuity factor
    measured for road networks is about 1.2-1.4 (Ballou, Rahardja & Sakai 2002, "Selected country circuity
    factors for road travel distance estimation", Transportation Research Part A 36(9); Boscoe, Henry &
    Zdeb 2012 find ~1.4 for short urban trips); 1.3 is the middle.
:data:`LEG_SPEED_KMH` = 30.0 km/h
    urban access / parking-approach speed: the 30 km/h zone limit common in European towns and the
    25-30 mph (40-48 km/h) of US local streets lowered for turns, lot entry and parking.
:data:`LEG_MIN_KM` = 0.01 km
    10 m: every edge must have a positive length (the graph drops zero-length edges).
:data:`SAMPLE_KM` = 0.5 km, :data:`K_CANDIDATES` = 16
    candidate search (see 1.): 0.5 km bounds the worst case at 0.25 km and keeps the US sample set at about
    2 million points; 16 candidates cover the edges meeting at a junction several times over.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vega_core.data.chargers import ChargerSites
from vega_core.geo import EARTH_RADIUS_KM, haversine_km, unit_xyz
from vega_core.graph.finish import finish_graph
from vega_core.graph.road_graph import RoadGraph

#: a site whose nearest road point is farther than this is not attached (km)
ATTACH_MAX_KM = 5.0
#: a foot point this close to an end node attaches to that node instead of splitting the edge (km)
ATTACH_NODE_KM = 0.05
#: access leg length = straight-line distance times this (network circuity, Ballou et al. 2002)
LEG_DETOUR_FACTOR = 1.3
#: speed on access legs (urban access / parking approach), km/h
LEG_SPEED_KMH = 30.0
#: shortest access leg (km): a site on its attach point still gets a positive-length leg
LEG_MIN_KM = 0.01
#: spacing of the candidate sample points along every edge (km)
SAMPLE_KM = 0.5
#: number of nearest sample points whose edges are candidates for a site
K_CANDIDATES = 16
#: name of the road class of access legs (appended to ``meta["road_classes"]``)
ACCESS_CLASS = "access"
#: how sites are attached (graph meta ``charger_attach_mode``)
ATTACH_MODE = "edge-split"

#: every parameter of the attachment (part of the graph cache key)
ATTACH_PARAMS: dict = {"mode": ATTACH_MODE, "max_km": ATTACH_MAX_KM, "node_km": ATTACH_NODE_KM,
                       "detour": LEG_DETOUR_FACTOR, "leg_kmh": LEG_SPEED_KMH, "leg_min_km": LEG_MIN_KM,
                       "sample_km": SAMPLE_KM, "k": K_CANDIDATES, "class": ACCESS_CLASS}


@dataclass
class NearestEdges:
    """The nearest road edge of each site (undirected edge ``a < b``)."""

    a: np.ndarray
    """(C,) int64 first end node (the smaller id)"""
    b: np.ndarray
    """(C,) int64 second end node"""
    t: np.ndarray
    """(C,) float64 fraction of the foot point P along a -> b, in [0, 1]"""
    lat_deg: np.ndarray
    """(C,) float64 latitude of P"""
    lon_deg: np.ndarray
    """(C,) float64 longitude of P"""
    dist_km: np.ndarray
    """(C,) float64 haversine distance site -> P, km"""
    seg_km: np.ndarray
    """(C,) float64 straight length of segment a-b in the site's tangent plane, km"""


@dataclass
class Attachment:
    """Result of :func:`attach_stations`."""

    graph: RoadGraph
    """the augmented graph, its charger arrays set (meta not filled: the builder does that)"""
    sites: ChargerSites
    """the attached sites, in the order of ``graph.charger_node``"""
    road_classes: list[str]
    """road class names, :data:`ACCESS_CLASS` appended"""
    class_speed_kmh: dict[str, float]
    """class speeds, :data:`ACCESS_CLASS` added"""
    meta: dict
    """the ``charger_*`` meta fields (counts, parameters, attach distances)"""


def _wrap_deg(d: np.ndarray) -> np.ndarray:
    return (d + 180.0) % 360.0 - 180.0


def undirected_edges(graph: RoadGraph) -> tuple[np.ndarray, np.ndarray]:
    """Distinct undirected edges ``(a, b)``, ``a < b``, of the graph (int64 arrays, sorted by ``a, b``)."""
    src = graph.edge_source.astype(np.int64)
    dst = graph.indices.astype(np.int64)
    a, b = np.minimum(src, dst), np.maximum(src, dst)
    key = np.unique(a * graph.n_nodes + b)
    return key // graph.n_nodes, key % graph.n_nodes


def nearest_edges(lat_deg: np.ndarray, lon_deg: np.ndarray, ea: np.ndarray, eb: np.ndarray,
                  site_lat: np.ndarray, site_lon: np.ndarray, sample_km: float = SAMPLE_KM,
                  k: int = K_CANDIDATES) -> NearestEdges:
    """Nearest straight edge ``ea[i]-eb[i]`` of each site (vectorised KD-tree candidates + exact projection).

    Parameters
    ----------
    lat_deg, lon_deg : (N,) float64
        Node coordinates, degrees.
    ea, eb : (M,) int
        Undirected edges (end nodes), M >= 1.
    site_lat, site_lon : (C,) float64
        Site coordinates, degrees.
    """
    from scipy.spatial import cKDTree

    ea = np.asarray(ea, np.int64)
    eb = np.asarray(eb, np.int64)
    site_lat = np.asarray(site_lat, np.float64)
    site_lon = np.asarray(site_lon, np.float64)
    # sample points: fractions j / n_e, j = 0..n_e, of every edge
    glen = haversine_km(lat_deg[ea], lon_deg[ea], lat_deg[eb], lon_deg[eb])
    n_e = np.maximum(1, np.ceil(glen / sample_km)).astype(np.int64)
    per = n_e + 1
    edge_of = np.repeat(np.arange(ea.size), per)
    start = np.cumsum(per) - per
    j = np.arange(edge_of.size) - np.repeat(start, per)
    f = j / n_e[edge_of]
    la, lo = lat_deg[ea[edge_of]], lon_deg[ea[edge_of]]
    s_lat = la + f * (lat_deg[eb[edge_of]] - la)
    s_lon = lo + f * _wrap_deg(lon_deg[eb[edge_of]] - lo)
    # built once for few queries: the unbalanced, non-compact tree builds about twice as fast
    tree = cKDTree(unit_xyz(s_lat, s_lon), balanced_tree=False, compact_nodes=False)
    kk = int(min(k, edge_of.size))
    _, idx = tree.query(unit_xyz(site_lat, site_lon), k=kk)
    idx = np.asarray(idx).reshape(site_lat.size, kk)
    cand = edge_of[idx]  # (C, k) candidate edges
    # projection in the tangent plane at each site (km, site at the origin)
    cphi = np.cos(np.radians(site_lat))[:, None]
    rad = np.pi / 180.0 * EARTH_RADIUS_KM
    ca, cb = ea[cand], eb[cand]
    ax = _wrap_deg(lon_deg[ca] - site_lon[:, None]) * cphi * rad
    ay = (lat_deg[ca] - site_lat[:, None]) * rad
    dx = _wrap_deg(lon_deg[cb] - lon_deg[ca]) * cphi * rad
    dy = (lat_deg[cb] - lat_deg[ca]) * rad
    den = dx * dx + dy * dy
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(den > 0, -(ax * dx + ay * dy) / den, 0.0)
    t = np.clip(t, 0.0, 1.0)
    d2 = (ax + t * dx) ** 2 + (ay + t * dy) ** 2
    best = np.argmin(d2, axis=1)
    rows = np.arange(site_lat.size)
    e = cand[rows, best]
    tb = t[rows, best]
    a, b = ea[e], eb[e]
    p_lat = lat_deg[a] + tb * (lat_deg[b] - lat_deg[a])
    p_lon = _wrap_deg(lon_deg[a] + tb * _wrap_deg(lon_deg[b] - lon_deg[a]))
    return NearestEdges(a=a, b=b, t=tb, lat_deg=p_lat, lon_deg=p_lon,
                        dist_km=haversine_km(site_lat, site_lon, p_lat, p_lon),
                        seg_km=np.sqrt(den[rows, best]))


def attach_stations(graph: RoadGraph, sites: ChargerSites, road_classes: list[str],
                    class_speed_kmh: dict[str, float] | None = None, *, max_km: float = ATTACH_MAX_KM,
                    node_km: float = ATTACH_NODE_KM, detour: float = LEG_DETOUR_FACTOR,
                    leg_speed_kmh: float = LEG_SPEED_KMH, leg_min_km: float = LEG_MIN_KM,
                    sample_km: float = SAMPLE_KM, k: int = K_CANDIDATES) -> Attachment:
    """Give every site within ``max_km`` of a road its own node, joined by two access legs (module doc).

    Parameters
    ----------
    graph : RoadGraph
        A cleaned graph (output of :func:`~vega_core.graph.finish.finish_graph`: CSR, one SCC, no parallel
        edges), without chargers.
    sites : ChargerSites
    road_classes : list[str]
        Names of the graph's road classes (``road_class`` indexes it).
    class_speed_kmh : dict, optional
        Class speeds (copied, :data:`ACCESS_CLASS` added).

    Returns
    -------
    Attachment
        The augmented graph (charger arrays set, ``charger_attach_km`` included), the attached sites and the
        meta fields.
    """
    classes = list(road_classes)
    if ACCESS_CLASS in classes:
        raise ValueError(f"graph already has a road class {ACCESS_CLASS!r}")
    classes.append(ACCESS_CLASS)
    access = len(classes) - 1
    if access > np.iinfo(np.int8).max:
        raise ValueError("too many road classes for int8")
    speeds = dict(class_speed_kmh or {})
    speeds[ACCESS_CLASS] = float(leg_speed_kmh)
    n = graph.n_nodes
    considered = len(sites)
    u = graph.edge_source.astype(np.int64)
    v = graph.indices.astype(np.int64)
    length = graph.length_km.astype(np.float64)
    speed = graph.speed_kmh.astype(np.float64)
    cls = graph.road_class.astype(np.int8)
    lat, lon = graph.lat_deg, graph.lon_deg

    if considered and graph.n_edges:
        ea, eb = undirected_edges(graph)
        ne = nearest_edges(lat, lon, ea, eb, sites.lat_deg, sites.lon_deg, sample_km=sample_km, k=k)
        ok = ne.dist_km <= max_km
    else:
        ok = np.zeros(considered, bool)
    att = sites.select(ok)
    c = len(att)
    n_split_nodes = 0
    edges_split = 0
    at_node = 0
    new_lat = [lat]
    new_lon = [lon]
    new_u, new_v, new_len, new_speed, new_cls = [u], [v], [length], [speed], [cls]
    attach = np.zeros(c, np.int64)
    if c:
        a, b, t = ne.a[ok], ne.b[ok], ne.t[ok]
        seg = ne.seg_km[ok]
        p_lat, p_lon = ne.lat_deg[ok], ne.lon_deg[ok]
        da, db = t * seg, (1.0 - t) * seg
        to_a = (da <= node_km) & (da <= db)
        to_b = ~to_a & (db <= node_km)
        split = ~(to_a | to_b)
        attach[to_a], attach[to_b] = a[to_a], b[to_b]
        at_node = int((to_a | to_b).sum())
        si = np.flatnonzero(split)
        if si.size:
            # sort the split points by edge, then t; chain points closer than node_km into one node
            order = si[np.lexsort((t[si], b[si], a[si]))]
            ekey = a[order] * n + b[order]
            gap = np.diff(t[order]) * seg[order][1:]
            new_edge = np.concatenate([[True], ekey[1:] != ekey[:-1]])
            new_group = new_edge.copy()
            new_group[1:] |= gap > node_km
            gid = np.cumsum(new_group) - 1
            first = np.flatnonzero(new_group)  # representative (first) point of each group
            n_split_nodes = first.size
            attach[order] = n + gid
            g_a, g_b, g_t = a[order][first], b[order][first], t[order][first]
            g_key = ekey[first]
            g_first = new_edge[first]  # first split node of its edge
            g_last = np.concatenate([g_key[1:] != g_key[:-1], [True]])
            g_node = n + np.arange(n_split_nodes)
            prev_node = np.where(g_first, g_a, np.concatenate([[-1], g_node[:-1]]))
            prev_t = np.where(g_first, 0.0, np.concatenate([[0.0], g_t[:-1]]))
            new_lat.append(p_lat[order][first])
            new_lon.append(p_lon[order][first])
            # the directed edges a->b and b->a of each split edge (either may be missing: one-way roads)
            ckey = u * n + v
            corder = np.argsort(ckey, kind="stable")
            ckey_sorted = ckey[corder]
            sk = np.unique(g_key)
            edges_split = sk.size
            drop = np.zeros(u.size, bool)
            for fwd in (True, False):
                want = g_a * n + g_b if fwd else g_b * n + g_a
                pos = np.minimum(np.searchsorted(ckey_sorted, want), ckey.size - 1)
                has = ckey_sorted[pos] == want
                pos = corder[pos]
                drop[pos[has]] = True
                L = length[pos]
                frac = g_t - prev_t
                if fwd:  # prev -> P (frac * L), and on the last group P -> b ((1 - t) * L)
                    su = [prev_node[has], g_node[has & g_last]]
                    sv = [g_node[has], g_b[has & g_last]]
                else:  # P -> prev, and b -> P
                    su = [g_node[has], g_b[has & g_last]]
                    sv = [prev_node[has], g_node[has & g_last]]
                sl = [frac[has] * L[has], (1.0 - g_t[has & g_last]) * L[has & g_last]]
                sp = [speed[pos[has]], speed[pos[has & g_last]]]
                sc = [cls[pos[has]], cls[pos[has & g_last]]]
                new_u += su
                new_v += sv
                new_len += sl
                new_speed += sp
                new_cls += sc
            keep = ~drop
            new_u[0], new_v[0], new_len[0] = u[keep], v[keep], length[keep]
            new_speed[0], new_cls[0] = speed[keep], cls[keep]
        site_node = n + n_split_nodes + np.arange(c)
        all_lat = np.concatenate(new_lat)
        all_lon = np.concatenate(new_lon)
        attach_km = haversine_km(att.lat_deg, att.lon_deg, all_lat[attach], all_lon[attach])
        leg = np.maximum(attach_km * detour, leg_min_km)
        new_u += [attach, site_node]
        new_v += [site_node, attach]
        new_len += [leg, leg]
        new_speed += [np.full(2 * c, float(leg_speed_kmh))]
        new_cls += [np.full(2 * c, access, np.int8)]
        new_lat.append(att.lat_deg)
        new_lon.append(att.lon_deg)
    else:
        site_node = np.zeros(0, np.int64)
        attach_km = np.zeros(0)
    all_lat = np.concatenate(new_lat)
    all_lon = np.concatenate(new_lon)
    g, st = finish_graph(graph.region, all_lat, all_lon, np.concatenate(new_u), np.concatenate(new_v),
                         np.concatenate(new_len), np.concatenate(new_speed), np.concatenate(new_cls))
    lost = {key: st[key] for key in ("self_loops_dropped", "zero_length_dropped", "parallel_dropped",
                                     "nodes_dropped", "edges_dropped") if st[key]}
    if lost:
        raise RuntimeError(f"attaching charger sites lost part of the graph: {lost}")
    g.charger_node = site_node.astype(np.int32)
    g.charger_lat_deg = att.lat_deg.astype(np.float64)
    g.charger_lon_deg = att.lon_deg.astype(np.float64)
    g.charger_stalls = att.stalls
    g.charger_kw = att.kw
    g.charger_name = list(att.name)
    g.charger_attach_km = attach_km.astype(np.float64)
    # what the sites say of themselves (network, connectors, id, power per plug): carried when the reader gives them
    if att.network is not None:
        g.charger_network = list(att.network)
    if att.connectors is not None:
        g.charger_connectors = np.asarray(att.connectors, np.int32)
    if att.station_id is not None:
        g.charger_station_id = list(att.station_id)
    if att.kw_ccs is not None and att.kw_chademo is not None:  # power per plug (IRVE sites)
        g.charger_kw_ccs = np.asarray(att.kw_ccs, np.float32)
        g.charger_kw_chademo = np.asarray(att.kw_chademo, np.float32)
    meta = {
        "chargers": c, "chargers_unattached": considered - c, "charger_sites_considered": considered,
        "charger_attach_mode": ATTACH_MODE, "charger_attach_max_km": max_km,
        "charger_attach_node_km": node_km,
        "charger_attach_mean_km": float(attach_km.mean()) if c else None,
        "charger_attach_worst_km": float(attach_km.max()) if c else None,
        "charger_attached_at_node": at_node, "charger_edges_split": int(edges_split),
        "charger_split_nodes": int(n_split_nodes),
        "charger_leg_detour_factor": detour, "charger_leg_speed_kmh": float(leg_speed_kmh),
        "charger_leg_min_km": leg_min_km,
        "charger_access_km": float(g.length_km[g.road_class == access].sum()),
    }
    return Attachment(graph=g, sites=att, road_classes=classes, class_speed_kmh=speeds, meta=meta)
