"""Dense charging networks: the few chargers a corridor search looks at when a trip has thousands.

France's IRVE file puts ~5,000 DC sites in the ellipse of an 800 km trip. The corridor searches of ``vega``'s
repair (the charging-station graph, :mod:`vega_core.planners.station_graph`, and the chain of
:func:`~vega_core.planners.corridors.charger_hops`) cost one search tree per charger, so on such a network they keep
the most powerful charger of each square cell (:func:`thin_nodes`), the cells growing until the count fits. A
corridor is not a plan: the stops on it are then chosen among every charger along it and off it
(:func:`~vega_core.planners.fastest_stops.best_charging`, :func:`~vega_core.planners.corridors.detour_options`).
"""

from __future__ import annotations

import numpy as np

from vega_core.geo import EARTH_RADIUS_KM, haversine_km

#: :func:`is_dense`: more chargers than this per 1,000 km² of a trip's ellipse make a dense network. Measured on
#: the trips' ellipses (x 1.3 + 50 km): France with every DC network 4-11 (10 random 300-1,000 km pairs), France's
#: CHAdeMO sites (a Nissan Leaf) 1.8-4.4, median 3.5; the US Supercharger list at most 1.4 on the trips whose
#: ellipse holds more than 300 of them (where thinning starts; 200 random 100-3,000 km pairs), and Japan's below 1
DENSE_PER_1000_KM2 = 2.0
#: :func:`is_dense_band`: the same for the band along a road path (chargers cluster along roads)
DENSE_BAND_PER_1000_KM2 = 10.0
#: :func:`thin_nodes`: the first cell size tried, km
THIN_START_KM = 5.0
#: :func:`thin_nodes`: the factor of each growth step of the cells
THIN_GROWTH = 1.25


def in_ellipse(graph, nodes: np.ndarray, start: int, goal: int, factor: float, pad_km: float) -> np.ndarray:
    """(len(nodes),) bool: ``d(start, v) + d(v, goal) <= factor x d(start, goal) + pad_km`` (straight lines, km)."""
    lat, lon = graph.lat_deg, graph.lon_deg
    d_sg = float(haversine_km(lat[start], lon[start], lat[goal], lon[goal]))
    ell = (haversine_km(lat[nodes], lon[nodes], lat[start], lon[start])
           + haversine_km(lat[nodes], lon[nodes], lat[goal], lon[goal]))
    return ell <= factor * d_sg + pad_km


def is_dense(graph, count: int, start: int, goal: int, factor: float, pad_km: float) -> bool:
    """Whether ``count`` chargers in the trip's ellipse (:func:`in_ellipse` with ``factor`` and ``pad_km``) are
    more than :data:`DENSE_PER_1000_KM2` per 1,000 km² of it."""
    d = float(haversine_km(graph.lat_deg[start], graph.lon_deg[start], graph.lat_deg[goal], graph.lon_deg[goal]))
    a = 0.5 * (factor * d + pad_km)  # semi-axes of the ellipse, km
    b = float(np.sqrt(max(a * a - 0.25 * d * d, 0.0)))
    return count > DENSE_PER_1000_KM2 * np.pi * a * b / 1000.0


def is_dense_band(count: int, length_km: float, half_width_km: float) -> bool:
    """Whether ``count`` chargers within ``half_width_km`` of a road path ``length_km`` long are more than
    :data:`DENSE_BAND_PER_1000_KM2` per 1,000 km² of that band (``2 x half_width x length``)."""
    return count > DENSE_BAND_PER_1000_KM2 * 2.0 * float(half_width_km) * float(length_km) / 1000.0


def thin_nodes(graph, nodes: np.ndarray, power: np.ndarray, max_count: int) -> np.ndarray:
    """At most ``max_count`` of the graph ``nodes``: the one of highest ``power`` (kW; then the lower node id) of
    each square cell of an equirectangular projection about their mean latitude, the cells growing from
    :data:`THIN_START_KM` by :data:`THIN_GROWTH` until the count fits. Returns the kept nodes, ascending (all of
    them when there are no more than ``max_count``; at least one)."""
    nodes, max_count = np.asarray(nodes, np.int64), max(1, int(max_count))
    if nodes.size <= max_count:
        return np.sort(nodes)
    lat, lon = np.radians(graph.lat_deg[nodes]), np.radians(graph.lon_deg[nodes])
    x = EARTH_RADIUS_KM * lon * np.cos(float(np.mean(lat)))
    y = EARTH_RADIUS_KM * lat
    order = np.lexsort((nodes, -np.asarray(power, np.float64)))  # the most powerful first, then the lower node id
    size = THIN_START_KM
    while True:
        ix, iy = np.floor(x / size).astype(np.int64), np.floor(y / size).astype(np.int64)
        cell = ((ix - ix.min()) * (iy.max() - iy.min() + 1) + (iy - iy.min()))[order]
        _, first = np.unique(cell, return_index=True)  # (stable: the first of each cell in ``order``)
        if first.size <= max_count:
            return np.sort(nodes[order[first]])
        size *= THIN_GROWTH
