"""The repair's other corridors (step 5 of :func:`vega_core.planners.repair.repair`): road paths to the goal built
around chargers, each then given its fastest stops (:mod:`.fastest_stops`).

- :func:`detour_options`: chargers up to :data:`DETOUR_KM` off the fastest roads, reached by the fastest roads
  there and back, as extra stop options of a path;
- :func:`fastest_corridor`: the walk: from each point the fastest roads to the goal as far as the charge carries
  the car, broken at the last charger on that stretch, else at a charger off them (:data:`CORRIDOR_REACH_FRACTIONS`,
  :data:`INSERT_TRIES`);
- :func:`charger_hops`: the chain: Dijkstra over the chargers, each hop the fastest roads one charge covers
  (:data:`HOPS_MAX_EXPANSIONS`).

The fifth corridor, the charging-station graph with exact charging, is :mod:`vega_core.planners.station_graph`.
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit

from vega_core.energy.charging import SiteCharging
from vega_core.energy.physics import VehicleParams
from vega_core.geo import EARTH_RADIUS_KM, haversine_km, unit_xyz
from vega_core.graph.road_graph import RoadGraph
from vega_core.planners import dense
from vega_core.planners.fastest_stops import _hub_mask, _leaving_nodes, _site_options
from vega_core.planners.kernels import tcum_interp
from vega_core.planners.road_paths import (
    _charge_tree,
    _heuristic_scale,
    _reach,
    _Workspace,
    fastest_path,
    tree_path,
)
from vega_core.planners.simulate import (
    charging_table,
    edge_model,
)
from vega_core.planners.trip import PlanOptions

#: :func:`detour_options`: the farthest a candidate lies off the path (straight line, km; jp tuning set 5 / 15 / 30 km:
#: 11.684 / 11.647 / 11.624 h with one corridor; 15 kept)
DETOUR_KM = 15.0
#: :func:`detour_options`: on a dense network (more chargers within :data:`DETOUR_KM` of the path than this, and
#: more than :data:`~vega_core.planners.dense.DENSE_BAND_PER_1000_KM2` per 1,000 km² of that band: France's IRVE file) the
#: detours go to the most powerful charger of each cell (:func:`~vega_core.planners.dense.thin_nodes`), this many: the
#: stops on the path are all still candidates
DETOUR_THIN_TO = 60
#: :func:`fastest_corridor`: off the fastest roads, the walk tries this many chargers per ring
INSERT_TRIES = 4
#: :func:`fastest_corridor`: off the fastest roads, chargers within these fractions of the distance the charge
#: covers (straight line) are tried, nearest the goal first
CORRIDOR_REACH_FRACTIONS = (0.8, 0.6, 0.4)
#: :func:`fastest_corridor`: the most stops its walk makes before it gives up
CORRIDOR_MAX_STOPS = 200
#: :func:`charger_hops`: the most chargers its search expands before it gives up
HOPS_MAX_EXPANSIONS = 400
#: :func:`charger_hops`: where the trip's ellipse (:data:`HOPS_ELLIPSE`) holds more chargers than
#: :data:`HOPS_MAX_EXPANSIONS` and they are dense (:func:`~vega_core.planners.dense.is_dense`: France's IRVE file),
#: the chain is searched over the most powerful of each cell (:func:`~vega_core.planners.dense.thin_nodes`), at most
#: this many (on the US Supercharger list, thinning the chain made one of six tracked trips 0.4 % slower)
HOPS_THIN_TO = 300
#: ... the ellipse ``d(start, c) + d(c, goal) <= HOPS_ELLIPSE x d(start, goal) + HOPS_ELLIPSE_PAD_KM`` (that of the
#: station graph, :data:`~vega_core.planners.station_graph.STATIONS_ELLIPSE`)
HOPS_ELLIPSE = 1.3
HOPS_ELLIPSE_PAD_KM = 50.0


def _node_xyz(graph: RoadGraph) -> np.ndarray:
    """(N, 3) unit vectors of the nodes (:func:`vega_core.geo.unit_xyz`: chord distances order like great-circle
    ones); cached on the graph."""
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    if "unit_xyz" not in c:
        c["unit_xyz"] = unit_xyz(graph.lat_deg, graph.lon_deg)
    return c["unit_xyz"]


def detour_options(graph: RoadGraph, vehicle: VehicleParams, start: int, edges: list[int],
                   max_km: float | None = None, work: _Workspace | None = None, fastest=None,
                   power_kw: np.ndarray | None = None) -> list:
    """Stops off the road path ``edges`` for :func:`best_charging`: every road node with stop options within
    ``max_km`` (straight line; default :data:`DETOUR_KM`) of the path and not on it, reached from its nearest path
    node by the fastest roads there and back (``fastest(u, v)``, default :func:`fastest_path` on the car's edge
    times; a caller with several paths passes a remembering one). With ``power_kw`` ((N,) kW the car gets at each
    road node with stop options), on a dense network only the most powerful of each cell (:data:`DETOUR_THIN_TO`).
    Returns ``[(position, roads out, site option row, roads back), ...]``."""
    from scipy.spatial import cKDTree

    max_km = DETOUR_KM if max_km is None else float(max_km)
    if fastest is None:
        em, work = edge_model(graph, vehicle), work or _Workspace.of(graph)

        def fastest(u, v):
            return fastest_path(graph, em.time_h, u, v, work)
    ptr, _ = _site_options(graph)
    nodes = _leaving_nodes(graph, np.asarray(edges, np.int64), start)
    if not nodes.size:
        return []
    hubs = np.flatnonzero(_hub_mask(graph))
    hubs = hubs[~np.isin(hubs, nodes)]
    xyz = _node_xyz(graph)
    chord = 2.0 * np.sin(max_km / (2.0 * EARTH_RADIUS_KM))
    d, k = cKDTree(xyz[nodes]).query(xyz[hubs], distance_upper_bound=chord)
    near, k = hubs[np.isfinite(d)], k[np.isfinite(d)]
    if (power_kw is not None and near.size > DETOUR_THIN_TO
            and dense.is_dense_band(near.size, float(graph.length_km[np.asarray(edges, np.int64)].sum()), max_km)):
        keep = np.isin(near, dense.thin_nodes(graph, near, power_kw[near], DETOUR_THIN_TO))
        near, k = near[keep], k[keep]
    out = []
    for h, p in zip(near, k, strict=True):
        a = int(nodes[p])
        there = fastest(a, int(h))
        back = fastest(int(h), a) if there is not None else None
        if back is not None:
            out += [(int(p), there, r, back) for r in range(int(ptr[h]), int(ptr[h + 1]))]
    return out


def hub_power_kw(graph: RoadGraph, table: SiteCharging) -> np.ndarray:
    """(N,) the power cap (kW, ``inf``: the car's curve alone) of the first stop option of each road node with
    stop options (0 elsewhere): the ranking of :func:`detour_options`' thinning."""
    ptr, rows = _site_options(graph)
    hub = _hub_mask(graph)
    out = np.zeros(graph.n_nodes)
    out[hub] = table.cap_kw[table.curve_of[rows[ptr[:-1][hub], 0]]]
    return out


def fastest_corridor(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions, start: int, goal: int,
                     work: _Workspace | None = None) -> list[int] | None:
    """A road path along the fastest roads to ``goal`` that a schedule can drive: from each point, the fastest roads
    to the goal as far as the charge carries the car (leaving every stop at the cap), broken at the last charger
    on that stretch; where the stretch passes none, to a charger off them: within each ring of
    :data:`CORRIDOR_REACH_FRACTIONS` of the straight-line range, the :data:`INSERT_TRIES` nearest the goal are tried
    and the first the car reaches is taken. The stops themselves are left to :func:`best_charging`. None when this
    walk finds no way (e.g. a charger desert off the fastest roads)."""
    em = edge_model(graph, vehicle)
    work = work or _Workspace.of(graph)
    hub = _hub_mask(graph)
    hubs = np.flatnonzero(hub)
    reserve, cap = float(options.reserve_pct), float(options.charge_cap_pct)
    floor = float(options.arrive_floor_pct)
    lat, lon = graph.lat_deg, graph.lon_deg
    d_goal = haversine_km(lat[hubs], lon[hubs], lat[goal], lon[goal])  # km, straight line, each charger's
    cur, soc, out, seg = int(start), float(options.initial_soc_pct), [], None
    seen = {cur}
    for _ in range(CORRIDOR_MAX_STOPS):
        if hub[cur]:
            soc = max(soc, cap)
        if seg is None:  # (the rest of a fastest path is the fastest path from any node on it)
            seg = fastest_path(graph, em.time_h, cur, int(goal), work)
            if seg is None:
                return None
        arr = np.asarray(seg, np.int64)
        k, end_soc = _reach(arr, em.dsoc_pct, em.peak_pct, soc, reserve)
        if k == arr.size and end_soc >= floor - 1e-9:
            return out + seg
        heads = np.asarray(graph.indices[arr[:k]], np.int64)
        on = np.flatnonzero(hub[heads])
        if on.size and int(heads[on[-1]]) not in seen:
            p = int(on[-1])
            out += seg[:p + 1]
            seg = seg[p + 1:]
        else:  # no charger on the stretch the charge covers: the reachable chargers nearest the goal
            reach_km = float(graph.length_km[arr[:k]].sum()) if k else 0.0
            d_cur = haversine_km(lat[cur], lon[cur], lat[hubs], lon[hubs])
            step = None
            for f in CORRIDOR_REACH_FRACTIONS:  # the roads run longer than the straight line: ever closer rings
                ring = d_cur <= f * reach_km
                near = hubs[ring][np.argsort(d_goal[ring], kind="stable")]
                for c in [c for c in near if int(c) not in seen][:INSERT_TRIES]:
                    leg = fastest_path(graph, em.time_h, cur, int(c), work)
                    if leg is not None and _reach(np.asarray(leg, np.int64), em.dsoc_pct, em.peak_pct, soc,
                                                  reserve)[0] == len(leg):
                        step = leg
                        break
                if step is not None:
                    break
            if step is None:
                return None
            out += step
            seg = None
        cur = int(graph.indices[out[-1]])
        seen.add(cur)
        soc = cap
    return None


def charger_hops(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions, start: int, goal: int,
                 table: SiteCharging | None = None) -> list[int] | None:
    """A road path to ``goal`` from charger to charger: Dijkstra over the chargers, each hop the fastest roads one
    charge covers (leaving at the cap; from the start at its SoC), priced as its driving plus the overhead and the
    minutes back to the cap at the charger it reaches (that charger's own curve); A* with the straight-line driving
    time as the bound, at most :data:`HOPS_MAX_EXPANSIONS` chargers expanded. On a dense network (more chargers in
    the trip's ellipse than that, and :func:`~vega_core.planners.dense.is_dense`) the chain goes over the most powerful
    of each cell (:data:`HOPS_THIN_TO`, :func:`~vega_core.planners.dense.thin_nodes`). The corridor a planner built on a
    charging-station graph would take; the stops on it are left to :func:`best_charging`. None: no such chain."""
    em = edge_model(graph, vehicle)
    table = table or charging_table(graph, vehicle, options)
    ptr, rows = _site_options(graph)
    is_hub = _hub_mask(graph)
    reserve, cap = float(options.reserve_pct), float(options.charge_cap_pct)
    floor = float(options.arrive_floor_pct)
    ovh = float(options.stop_overhead_min)
    n = graph.n_nodes  # this call's own arrays (planners run in threads on one graph)
    dist, pedge, soc, touched = np.full(n, np.inf), np.full(n, -1, np.int64), np.zeros(n), np.zeros(n, np.int64)
    used, deep, everywhere = np.zeros(n), np.zeros(n), np.ones(n, np.bool_)
    start, goal = int(start), int(goal)
    scale = _heuristic_scale(graph, em.time_h)  # h per km of straight line: A* over the chargers
    lat, lon = graph.lat_deg, graph.lon_deg
    # the charging curve of each hub's first charging option (the minutes back to the cap are priced on it)
    first_curve = np.zeros(n, np.int64)
    first_curve[is_hub] = table.curve_of[rows[ptr[:-1][is_hub], 0]]
    stops = is_hub
    hubs = np.flatnonzero(is_hub)
    inside = hubs[dense.in_ellipse(graph, hubs, start, goal, HOPS_ELLIPSE, HOPS_ELLIPSE_PAD_KM)]
    if inside.size > HOPS_MAX_EXPANSIONS and dense.is_dense(graph, inside.size, start, goal, HOPS_ELLIPSE,
                                                            HOPS_ELLIPSE_PAD_KM):
        stops = np.zeros(n, np.bool_)  # a dense network: the most powerful of each cell of the trip's ellipse
        stops[dense.thin_nodes(graph, inside, table.cap_kw[first_curve[inside]], HOPS_THIN_TO)] = True
    g_cost = np.full(n, np.inf)
    g_cost[start] = 0.0
    parent = np.full(n, -1, np.int64)  # the charger each is reached from (its hop is rebuilt at the end)
    h_min = np.full(n, np.nan)  # straight-line minutes to the goal, computed once per charger
    done = np.zeros(n, np.bool_)
    costs = np.zeros(n)
    heap = [(0.0, start)]
    n_done = 0

    def soc_from(u):
        b0 = float(options.initial_soc_pct) if u == start else cap
        return max(b0, cap) if is_hub[u] else b0

    def tree(u):
        return _charge_tree(graph.indptr, graph.indices, em.time_h, em.dsoc_pct, em.peak_pct, u, soc_from(u),
                            reserve, dist, pedge, soc, touched, used, deep, everywhere)

    while heap and n_done < HOPS_MAX_EXPANSIONS:
        _, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        n_done += 1
        if u == goal:
            chain = [goal]
            while chain[-1] != start:
                chain.append(int(parent[chain[-1]]))
            out = []
            for a, b in zip(chain[:0:-1], chain[-2::-1], strict=True):  # each hop again, from its tree
                nt = tree(a)
                out += tree_path(graph, pedge, a, b)
                dist[touched[:nt]] = np.inf
            return out
        nt = tree(u)
        reached = touched[:nt]
        ends = reached[stops[reached] | (reached == goal)]
        ends = ends[(ends != u) & ~done[ends] & ~((ends == goal) & (soc[ends] < floor - 1e-9))]
        _hop_costs(ends, dist, soc, first_curve, table.grids, cap, ovh, goal, g_cost[u], costs)
        better = costs[:ends.size] < g_cost[ends] - 1e-9
        for v, nc in zip(ends[better].tolist(), costs[:ends.size][better].tolist(), strict=True):
            g_cost[v] = nc
            parent[v] = u
            if np.isnan(h_min[v]):
                h_min[v] = 60.0 * scale * float(haversine_km(lat[v], lon[v], lat[goal], lon[goal]))
            heapq.heappush(heap, (nc + h_min[v], v))
        dist[reached] = np.inf
    return None


@njit(cache=True, nogil=True)
def _hop_costs(ends, dist, soc, first_curve, grids, cap, ovh, goal, g_u, out):
    """:func:`charger_hops`' price of each hop ``u -> ends[k]`` into ``out[k]`` (minutes): ``g_u`` plus the
    driving minutes plus, at a charger, the overhead and the minutes from its arrival SoC back to ``cap`` (%)."""
    for k in range(ends.size):
        v = ends[k]
        charge_min = 0.0
        if v != goal:
            grid = grids[first_curve[v]]
            charge_min = ovh + max(0.0, tcum_interp(grid, cap) - tcum_interp(grid, soc[v]))
        out[k] = g_u + 60.0 * dist[v] + charge_min
