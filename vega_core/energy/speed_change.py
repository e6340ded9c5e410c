"""Speed-change energy on the planner's edges: the acceleration a steady-speed edge price leaves out.

The edge energy of :func:`~vega_core.energy.physics.edge_energy_kwh` drives each edge at one constant speed.
Real driving also accelerates: where the road's speed rises (a national road joining an autoroute, the end of an
urban section), out of a charging stop back onto the road, and in towns from every traffic light. This module
adds, per edge, the battery energy those accelerations lose
(:func:`~vega_core.energy.physics.speed_change_loss_kwh`, ``(1/eta - mu) x m/2 x [v^2 - v_before^2]+``):

- **speed changes**: from the speed of the edge the car comes from, taken as the in-edge that continues it
  most straight (the smallest change of bearing at the node; a U-turn and the station access legs are never
  that edge): :func:`predecessor_speed_kmh`;
- **charger exits**: the access leg out of a station accelerates from rest to the speed of the road it joins
  (the fastest road out of its attach point), once per stop;
- **stop-and-go**: on urban streets (OpenStreetMap's classes of :data:`URBAN_CLASSES` with a speed of at most
  :data:`URBAN_MAX_KMH`), :data:`URBAN_STOPS_PER_KM` stops per km, each from rest to the road's speed. The
  highway graphs of Travel Mapping (fr, us, jp) have no such class: which of their sections run through towns is
  not known to them, so they get none.

Every term is >= 0 and belongs to one edge, so a plan's energy is still a sum over its edges and the exact
search stays exact (its bounds need no change). Decelerations are charged nothing: each acceleration is charged
its loss, so a drive's sum is right (module docstring of the physics function). The start of a trip (from rest)
and its end are not charged (one acceleration per trip, the same for every plan's first road). One place: the
edge model (:func:`vega_core.planners.simulate.edge_model`) adds :func:`speed_change_kwh` to every edge.
"""

from __future__ import annotations

import numpy as np

#: stop-and-go stops per km on urban roads: the EPA UDDS city cycle's (17 stops in 11.99 km; the cycle file of
#: the mirror, ``cycles/udds.csv``, as shipped in ``fastsim``); its accelerations peak at 50 km/h (root mean square)
URBAN_STOPS_PER_KM = 17.0 / 11.99
#: urban roads: a speed at most this (km/h; the urban limit is 50 km/h in France and Japan, 25-45 mph in US towns)
URBAN_MAX_KMH = 60.0
#: the road classes of town streets with traffic lights (OpenStreetMap ``highway`` values)
URBAN_CLASSES = frozenset({"primary", "primary_link", "secondary", "secondary_link", "tertiary", "tertiary_link",
                           "residential", "unclassified", "living_street"})
#: the station access legs' road class (:mod:`vega_core.graph.stations`)
ACCESS_CLASS = "access"


def _bearing(la1, lo1, la2, lo2):
    """Initial bearing from point 1 to point 2, radians (degrees in; arrays)."""
    p1, p2 = np.radians(la1), np.radians(la2)
    dl = np.radians(lo2 - lo1)
    return np.arctan2(np.sin(dl) * np.cos(p2), np.cos(p1) * np.sin(p2) - np.sin(p1) * np.cos(p2) * np.cos(dl))


def _predecessor_speed(src, dst, n_nodes, lat, lon, speed, excluded):
    """(E,) speed (km/h) of the in-edge that continues each edge most straight (itself where none); of equally
    straight ones the first in-edge in edge order. Plain numpy (no compiled kernel: a first plan compiles
    nothing here, so a server's warm-up stays interruptible)."""
    n_e = dst.size
    bearing = _bearing(lat[src], lon[src], lat[dst], lon[dst])
    order_in = np.argsort(dst, kind="stable")  # in-edges of each node, in edge order
    in_ptr = np.zeros(n_nodes + 1, np.int64)
    np.cumsum(np.bincount(dst, minlength=n_nodes), out=in_ptr[1:])
    cnt = np.diff(in_ptr)[src]  # candidates of each edge: the in-edges of its tail
    e_rep = np.repeat(np.arange(n_e), cnt)
    pos = np.arange(e_rep.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    cand = order_in[np.repeat(in_ptr[src], cnt) + pos]
    ok = ~excluded[cand] & (src[cand] != dst[e_rep])  # never a station leg, never the U-turn
    e_rep, pos, cand = e_rep[ok], pos[ok], cand[ok]
    d = np.abs(bearing[cand] - bearing[e_rep])
    d = np.where(d > np.pi, 2.0 * np.pi - d, d)
    order = np.lexsort((pos, d, e_rep))
    first = order[np.r_[True, e_rep[order][1:] != e_rep[order][:-1]]] if order.size else order
    out = speed.astype(np.float64).copy()
    out[e_rep[first]] = speed[cand[first]]
    return out


def _classes(graph) -> list[str]:
    return list(graph.meta.get("road_classes") or [])


def _class_mask(graph, names) -> np.ndarray:
    """(E,) bool: the edges whose road class is one of ``names``."""
    cls = _classes(graph)
    ids = [k for k, c in enumerate(cls) if c in names]
    rc = getattr(graph, "road_class", None)
    if rc is None or not len(rc) or not ids:
        return np.zeros(graph.indices.size, np.bool_)
    return np.isin(np.asarray(rc), ids)


#: :func:`predecessor_speed_kmh` by the arrays it reads: the graph's views (flat, steady-speed, charger filters)
#: share them, so one computation serves all of them (0.5 s on the US graph); the entries hold those arrays, so
#: their ids stay theirs
_PRED: dict[tuple, tuple[tuple, np.ndarray]] = {}
_PRED_KEEP = 8


def predecessor_speed_kmh(graph) -> np.ndarray:
    """(E,) the speed (km/h) of the edge each edge is entered from: the in-edge of its tail node that continues it
    most straight, the access legs and the edge's own reverse never; its own speed where there is none. Cached by
    the arrays it depends on (geometry, speeds and road classes), so a view of the graph that keeps them reuses it."""
    arrays = (graph.indptr, graph.indices, graph.lat_deg, graph.lon_deg, graph.speed_kmh, graph.road_class)
    key = (*(id(a) for a in arrays), tuple(_classes(graph)))
    hit = _PRED.get(key)
    if hit is None:
        if len(_PRED) >= _PRED_KEEP:
            _PRED.pop(next(iter(_PRED)))
        hit = _PRED[key] = (arrays, _predecessor_speed(
            np.asarray(graph.edge_source, np.int64), np.asarray(graph.indices, np.int64), int(graph.n_nodes),
            np.asarray(graph.lat_deg, np.float64),
            np.asarray(graph.lon_deg, np.float64), np.asarray(graph.speed_kmh, np.float64),
            _class_mask(graph, {ACCESS_CLASS})))
    return hit[1]


def speed_change_kwh(graph, vehicle) -> np.ndarray:
    """(E,) battery energy (kWh, >= 0) each edge adds for the accelerations the module docstring lists."""
    from vega_core.energy.physics import speed_change_loss_kwh

    speed = np.asarray(graph.speed_kmh, np.float64)
    access = _class_mask(graph, {ACCESS_CLASS})
    out = np.asarray(speed_change_loss_kwh(vehicle, predecessor_speed_kmh(graph), speed), np.float64)
    out[access] = 0.0
    if access.any():  # a leg out of a station: from rest to the fastest road out of its attach point
        src, dst = np.asarray(graph.edge_source, np.int64), np.asarray(graph.indices, np.int64)
        road_out = np.zeros(graph.n_nodes)
        np.maximum.at(road_out, src[~access], speed[~access])
        leaving = access & np.asarray(graph.is_site_node, bool)[src]
        out[leaving] = speed_change_loss_kwh(vehicle, 0.0, road_out[dst[leaving]])
    urban = (speed <= URBAN_MAX_KMH) & _class_mask(graph, URBAN_CLASSES)
    if urban.any():
        stops = URBAN_STOPS_PER_KM * np.asarray(graph.length_km, np.float64)[urban]
        out[urban] += stops * speed_change_loss_kwh(vehicle, 0.0, speed[urban])
    return out
