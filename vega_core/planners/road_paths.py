"""The road-path searches of the repair of ``vega`` (:mod:`vega_core.planners.repair`): numba kernels over the
CSR arrays and their Python entries.

- the fastest roads ``u -> v`` on a trip's edge times (:func:`fastest_path`, A* with a haversine heuristic,
  its arrays kept in a per-graph :class:`_Workspace`);
- how far one charge drives along a path keeping the reserve (:func:`_reach`);
- the eco / budget path: the fastest roads one charge covers within a time budget (:func:`_budget_path`, an
  exact (hours, SoC) label search);
- the rescue path: the road path of the highest charge at every node (:func:`rescue_path`, a max-SoC search with
  a full charge at each charger): it has a schedule wherever any path has;
- the charge tree: every node one charge from a source reaches with its SoC (:func:`_charge_tree`), and the road
  path to one of them (:func:`tree_path`), used by the charger chain (:mod:`.corridors`) and the station graph
  (:mod:`.station_graph`).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from numba import njit

from vega_core.energy.physics import VehicleParams
from vega_core.graph.road_graph import RoadGraph
from vega_core.planners.fastest_stops import road_edges
from vega_core.planners.kernels import _haversine_rad, trace_states
from vega_core.planners.label_kernel import _grow
from vega_core.planners.simulate import (
    edge_chord_km,
    edge_model,
)
from vega_core.planners.trip import PlanOptions


@dataclass
class _Workspace:
    """A* arrays over the graph's nodes for one caller (``dist`` inf, ``closed`` False between searches) and the
    node coordinates in radians (shared, cached on the graph)."""

    dist: np.ndarray
    pedge: np.ndarray
    closed: np.ndarray
    lat_rad: np.ndarray
    lon_rad: np.ndarray

    @classmethod
    def of(cls, graph: RoadGraph) -> _Workspace:
        n = graph.n_nodes
        c = graph.__dict__.setdefault("_vega_planner_cache", {})
        if "rad" not in c:
            c["rad"] = (np.radians(graph.lat_deg), np.radians(graph.lon_deg))
        return cls(np.full(n, np.inf), np.full(n, -1, np.int64), np.zeros(n, np.bool_), *c["rad"])


def _heuristic_scale(graph: RoadGraph, time_h: np.ndarray) -> float:
    """Hours per km of straight line that never exceed an edge's time: ``min(time / chord)`` over the edges
    (a consistent A* heuristic ``chord(v, goal) x scale``); cached on the graph per edge-time array."""
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    hit = c.get("astar_scale")
    if hit is None or hit[0] is not time_h:
        chord = edge_chord_km(graph)
        ok = chord > 1e-9
        hit = (time_h, float(np.min(time_h[ok] / chord[ok])) if ok.any() else 0.0)
        c["astar_scale"] = hit
    return hit[1]


def fastest_path(graph: RoadGraph, time_h: np.ndarray, u: int, v: int, work: _Workspace | None = None,
                 scale: float | None = None) -> list[int] | None:
    """Edges of the time-shortest path ``u -> v`` (A* on ``time_h`` (E,) hours, straight-line heuristic), None
    when ``v`` cannot be reached. ``work`` reuses the search arrays across calls on one graph; ``scale`` (h per km
    of straight line, default :func:`_heuristic_scale` of ``time_h``) must never exceed an edge's weight per km."""
    if int(u) == int(v):
        return []
    work = work or _Workspace.of(graph)
    scale = _heuristic_scale(graph, time_h) if scale is None else float(scale)
    edges = _astar(graph.indptr, graph.indices, np.ascontiguousarray(time_h, np.float64), work.lat_rad, work.lon_rad,
                   scale, int(u), int(v), work.dist, work.pedge, work.closed, graph.edge_source)
    return None if edges.size == 1 and edges[0] < 0 else edges.tolist()


@njit(cache=True, nogil=True)
def _astar(indptr, indices, time_h, lat, lon, scale, u, v, dist, pedge, closed, edge_source):
    """A* from ``u`` to ``v`` on ``time_h`` with the heuristic ``scale x chord km``; returns the path's edges, or
    ``[-1]`` when ``v`` is unreachable. ``dist`` / ``pedge`` / ``closed`` are restored on exit."""
    u = np.int64(u)
    touched = [u]
    dist[u] = 0.0
    heap = [(scale * _haversine_rad(lat[u], lon[u], lat[v], lon[v]), u)]
    found = False
    while heap:
        _, x = heapq.heappop(heap)
        if closed[x]:
            continue
        closed[x] = True
        if x == v:
            found = True
            break
        dx = dist[x]
        for e in range(indptr[x], indptr[x + 1]):
            y = np.int64(indices[e])
            nd = dx + time_h[e]
            if nd < dist[y] and not closed[y]:
                if dist[y] == np.inf:
                    touched.append(y)
                dist[y] = nd
                pedge[y] = e
                heapq.heappush(heap, (nd + scale * _haversine_rad(lat[y], lon[y], lat[v], lon[v]), y))
    if found:
        cnt = 0
        w = v
        while w != u:
            cnt += 1
            w = edge_source[pedge[w]]
        out = np.empty(cnt, np.int64)
        w = v
        for k in range(cnt - 1, -1, -1):
            out[k] = pedge[w]
            w = edge_source[pedge[w]]
    else:
        out = np.full(1, -1, np.int64)
    for w in touched:
        dist[w] = np.inf
        pedge[w] = -1
        closed[w] = False
    return out


@njit(cache=True, nogil=True)
def _reach(path, dsoc, peak, soc, reserve):
    """``(edges, soc)``: how many edges of ``path`` the car drives from ``soc`` (%) without going below ``reserve``
    (%) on any edge's peak, and its SoC after them (never above 100 % on a recovering descent)."""
    for k in range(path.shape[0]):
        e = path[k]
        if soc - peak[e] < reserve - 1e-9:
            return k, soc
        soc = min(100.0, soc - dsoc[e])
    return path.shape[0], soc


@njit(cache=True, nogil=True)
def _budget_path(indptr, indices, time_h, dsoc, peak, lat, lon, scale, u, w, soc0, reserve, floor, budget_h,
                 soc_eps, max_labels):
    """The fastest path ``u -> w`` (edge ids; ``[-1]``: none) that a car leaving ``u`` at ``soc0`` (%) drives
    without going below ``reserve`` (%) on any edge's peak and reaches ``w`` with ``floor`` (%), no stop, within
    ``budget_h`` hours: A* over labels ``(hours, SoC)`` at each node (a resource-constrained shortest path). A label
    another at its node dominates (no more hours, SoC at most ``soc_eps`` lower) is dropped; the straight-line time
    bound (``scale`` h per km, ``lat``/``lon`` radians) prunes labels that cannot arrive within the budget. Gives up
    (``[-1]``) beyond ``max_labels`` labels."""
    n_nodes = indptr.shape[0] - 1
    head = np.full(n_nodes, -1, np.int64)
    cap = 1024
    l_node = np.empty(cap, np.int64)
    l_t = np.empty(cap)
    l_b = np.empty(cap)
    l_edge = np.empty(cap, np.int64)
    l_prev = np.empty(cap, np.int64)
    l_next = np.empty(cap, np.int64)
    l_dead = np.zeros(cap, np.bool_)
    l_node[0], l_t[0], l_b[0], l_edge[0], l_prev[0], l_next[0] = u, 0.0, soc0, -1, -1, -1
    head[u] = 0
    n = 1
    heap = [(scale * _haversine_rad(lat[u], lon[u], lat[w], lon[w]), np.int64(0))]
    goal = -1
    while heap:
        _, k = heapq.heappop(heap)
        if l_dead[k]:
            continue
        x = l_node[k]
        if x == w:
            if l_b[k] >= floor - 1e-9:
                goal = k
                break
            continue
        for e in range(indptr[x], indptr[x + 1]):
            if l_b[k] - peak[e] < reserve - 1e-9:
                continue
            y = indices[e]
            nt = l_t[k] + time_h[e]
            f = nt + scale * _haversine_rad(lat[y], lon[y], lat[w], lon[w])
            if f > budget_h + 1e-12:
                continue
            nb = min(100.0, l_b[k] - dsoc[e])
            q = head[y]
            dominated = False
            while q >= 0:  # the labels at y: is the new one dominated, which ones does it dominate
                if not l_dead[q]:
                    if l_t[q] <= nt + 1e-12 and l_b[q] >= nb - soc_eps:
                        dominated = True
                        break
                    if l_t[q] >= nt and l_b[q] <= nb:
                        l_dead[q] = True
                q = l_next[q]
            if dominated:
                continue
            if n >= max_labels:
                return np.full(1, -1, np.int64)
            if n >= cap:
                cap *= 2
                l_node, l_t, l_b = _grow(l_node, cap), _grow(l_t, cap), _grow(l_b, cap)
                l_edge, l_prev, l_next, l_dead = _grow(l_edge, cap), _grow(l_prev, cap), _grow(l_next, cap), _grow(l_dead, cap)
            l_node[n], l_t[n], l_b[n], l_edge[n], l_prev[n], l_next[n] = y, nt, nb, e, k, head[y]
            l_dead[n] = False
            head[y] = n
            heapq.heappush(heap, (f, np.int64(n)))
            n += 1
    if goal < 0:
        return np.full(1, -1, np.int64)
    return l_edge[trace_states(l_prev, goal)[1:]]  # (the start label has no edge)


@njit(cache=True, nogil=True)
def _max_soc_path(indptr, indices, dsoc, peak, is_charger, start, goal, soc0, reserve, cap):
    """``(soc, edges)``: the highest SoC (%) the car reaches ``goal`` with (``-inf``: never above the reserve) when
    every charger on the way charges to ``cap``, and the edges of that path. A node's value is what it leaves with
    (a charger's at least ``cap``; the goal's is its arrival SoC); each improvement is a new label that remembers
    the label it came from, so the path is traced through the states that made it (a node's own later improvements
    cannot loop it)."""
    n = indptr.shape[0] - 1
    best = np.full(n, -np.inf)
    cur = np.full(n, -1, np.int64)
    size = 1024
    l_edge = np.empty(size, np.int64)
    l_prev = np.empty(size, np.int64)
    l_node = np.empty(size, np.int64)
    best[start] = max(soc0, cap) if is_charger[start] else soc0
    l_edge[0], l_prev[0], l_node[0] = -1, -1, start
    cur[start] = 0
    m = 1
    heap = [(-best[start], np.int64(0))]
    while heap:
        item = heapq.heappop(heap)
        k = item[1]
        u = l_node[k]
        b = -item[0]
        if cur[u] != k:
            continue
        for e in range(indptr[u], indptr[u + 1]):
            if b - peak[e] < reserve - 1e-9:
                continue
            j = np.int64(indices[e])
            nb = min(100.0, b - dsoc[e])
            if is_charger[j] and nb < cap and j != goal:
                nb = cap
            if nb > best[j] + 1e-9:
                if m >= size:
                    size *= 2
                    l_edge, l_prev, l_node = _grow(l_edge, size), _grow(l_prev, size), _grow(l_node, size)
                l_edge[m], l_prev[m], l_node[m] = e, k, j
                best[j] = nb
                cur[j] = m
                heapq.heappush(heap, (-nb, np.int64(m)))
                m += 1
    if cur[goal] < 0:
        return -np.inf, np.zeros(0, np.int64)
    return best[goal], l_edge[trace_states(l_prev, cur[goal])[1:]]  # (the start label has no edge)


def rescue_path(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions, start: int, goal: int
                ) -> list[int] | None:
    """A road path to ``goal`` that some schedule drives wherever any does: the path of the highest charge
    (:func:`_max_soc_path`: every charger on it charging to the cap), long as it may be; None when even that path
    cannot keep the reserve and reach the goal with the arrival minimum (then no plan exists)."""
    em = edge_model(graph, vehicle)
    soc, edges = _max_soc_path(graph.indptr, graph.indices, em.dsoc_pct, em.peak_pct, graph.is_charger, int(start),
                               int(goal), float(options.initial_soc_pct), float(options.reserve_pct),
                               float(options.charge_cap_pct))
    floor = float(options.arrive_floor_pct)
    if not soc >= floor - 1e-9:
        return None
    return road_edges(graph, edges.tolist())


@njit(cache=True, nogil=True)
def _charge_tree(indptr, indices, time_h, dsoc, peak, src, soc0, reserve, dist, pedge, soc, touched_out, used,
                 deep, allowed):
    """Dijkstra on driving hours from ``src`` over the nodes the car reaches on one charge from ``soc0`` (%): a node
    is kept only where the SoC along its fastest path never goes below ``reserve`` (%, edge peaks included) and
    ``allowed`` (N,) bool is true. Fills ``dist`` (h), ``pedge`` and ``soc`` (% on arrival, at most 100) of the nodes it settles, and ``used`` / ``deep``
    (%): the SoC the tree path uses (net, no 100 % limit) and the most it draws before any point of it (``dist`` inf
    elsewhere on entry and on return except those listed in ``touched_out``, whose count it returns)."""
    dist[src] = 0.0
    soc[src] = soc0
    pedge[src] = -1
    used[src] = 0.0
    deep[src] = 0.0
    heap = [(0.0, np.int64(src))]
    nt = 0
    touched_out[nt] = src
    nt += 1
    while heap:
        d, x = heapq.heappop(heap)
        if d > dist[x]:
            continue
        b = soc[x]
        for e in range(indptr[x], indptr[x + 1]):
            if b - peak[e] < reserve - 1e-9:
                continue
            y = np.int64(indices[e])
            if not allowed[y]:
                continue
            nd = d + time_h[e]
            if nd < dist[y]:
                if dist[y] == np.inf:
                    touched_out[nt] = y
                    nt += 1
                dist[y] = nd
                pedge[y] = e
                soc[y] = min(100.0, b - dsoc[e])
                used[y] = used[x] + dsoc[e]
                deep[y] = max(deep[x], used[x] + peak[e])
                heapq.heappush(heap, (nd, y))
    return nt


def tree_path(graph: RoadGraph, pedge: np.ndarray, u: int, v: int) -> list[int]:
    """The road edges ``u -> v`` of a search tree rooted at ``u`` (``pedge``: the edge into each node)."""
    edges, w = [], int(v)
    while w != u:
        e = int(pedge[w])
        edges.append(e)
        w = int(graph.edge_source[e])
    return edges[::-1]
