"""Compiled (numba) inner loops of the exact planners, over the CSR arrays of a :class:`RoadGraph`.

Nothing here knows about vehicles or Trips: inputs are plain arrays (edge cost, edge SoC use in %,
charger mask, heuristic) and outputs are parent pointers. See :mod:`vega_core.planners.astar` for the
state space these loops search and its exact definition.

Hot callers pass every argument, defaults included: numba dispatches a call with an omitted default through
its slow Python path (~0.3 ms a call; issue 15 found ~1,000 such calls per SF->NY roll-out).

All kernels are ``@njit(cache=True, nogil=True)`` (threads can plan concurrently): the first call of a fresh install compiles them (a few seconds,
cached on disk in ``__pycache__``), later processes load the machine code.
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit

#: tolerance for SoC comparisons (%), absorbs float round-off in b - dsoc + dsoc
SOC_EPS = 1e-9


@njit(cache=True, nogil=True)
def soc_level(b, q, n_levels):
    """Index of the SoC bin holding ``b`` (%): ``floor(b / q)``, clipped to ``[0, n_levels-1]``."""
    k = int(np.floor(b / q + SOC_EPS))
    if k < 0:
        return 0
    if k > n_levels - 1:
        return n_levels - 1
    return k


@njit(cache=True, nogil=True)
def tcum_interp(grid, b):
    """Cumulative charging minutes at SoC ``b`` (%) from ``grid`` tabulated uniformly on [0, 100] %."""
    n = grid.shape[0]
    x = b * (n - 1) / 100.0
    if x <= 0.0:
        return grid[0]
    i = int(x)
    if i >= n - 1:
        return grid[n - 1]
    f = x - i
    return grid[i] * (1.0 - f) + grid[i + 1] * f


@njit(cache=True, nogil=True)
def trace_states(parent, s):
    """States from the start to ``s`` (inclusive), following ``parent``."""
    n = 0
    t = s
    while t >= 0:
        n += 1
        t = parent[t]
    out = np.empty(n, np.int64)
    t = s
    for k in range(n - 1, -1, -1):
        out[k] = t
        t = parent[t]
    return out


@njit(cache=True, nogil=True)
def _haversine_rad(lat1, lon1, lat2, lon2):
    a = np.sin((lat2 - lat1) / 2.0) ** 2 + np.cos(lat1) * np.cos(lat2) * np.sin((lon2 - lon1) / 2.0) ** 2
    return 2.0 * 6371.0088 * np.arcsin(min(1.0, np.sqrt(a)))


@njit(cache=True, nogil=True)
def _relax(g, soc, parent, pedge, closed, s, t, ng, nb, e):
    """Relax successor state ``t`` of ``s`` (cost ``ng``, SoC ``nb``, entering edge ``e``, -1 = charge).

    Returns 0 when ``t`` is closed or ``ng`` does not improve ``g[t]``, else 1, or 2 when ``t`` was untouched
    (``g[t]`` was ``inf``: the caller records it for the workspace reset). The caller pushes ``t`` on the heap
    (heap and lists stay in :func:`astar_kernel`, which keeps the loop as fast as the hand-inlined version).
    """
    if closed[t] or ng >= g[t]:
        return 0
    fresh = 2 if g[t] == np.inf else 1
    g[t] = ng
    soc[t] = nb
    parent[t] = s
    pedge[t] = e
    return fresh


@njit(cache=True, nogil=True)
def astar_kernel(indptr, indices, edge_cost, edge_dsoc, edge_peak, is_charger, h_node, lat_rad, lon_rad,
                 start, goal, soc0, reserve, arrive, cap, step, q, n_levels, n_flags,
                 overhead_cost, charge_cost_per_min, curve_of, grids, quantize,
                 g, soc, parent, pedge, closed):
    """A* over the product state space (node, SoC bin[, charging flag]).

    Parameters
    ----------
    indptr : (N+1,) int64, indices : (E,) int32
        CSR graph.
    edge_cost : (E,) float64
        Move cost ``w_t T + w_e E`` of each edge (>= 0).
    edge_dsoc : (E,) float64
        SoC used by each edge, % (< 0 on a recovering descent; SoC never goes above 100 %).
    edge_peak : (E,) float64
        The most SoC each edge draws before any point inside it, % (a move needs ``SoC - peak >= reserve``).
    is_charger : (N,) bool
    h_node : (N,) float64
        Consistent heuristic per node (cost units); ``inf`` = goal unreachable from the node.
    lat_rad, lon_rad : (N,) float64
        Node coordinates, radians (only used to pick the best partial attempt).
    start, goal : int
    soc0, reserve, arrive, cap, step, q : float
        Initial SoC, reserve, SoC floor at the goal, charge cap, charge step and bin width, all %.
    n_levels, n_flags : int
        Number of SoC bins and of charging-flag values (1, or 2 when ``overhead_cost > 0``).
    overhead_cost : float
        Cost added to a charge action taken from a state entered by a move (start of a stop).
    charge_cost_per_min : float
        Cost per charging minute (``w_t / 60``).
    curve_of : (N,) int32
        Row of ``grids`` holding each charger's curve (its site power).
    grids : (K, G) float64
        Cumulative charging minutes tabulated uniformly on [0, 100] %.
    quantize : bool
        True: SoC is rounded down to the bin grid after every move (explicit finite state graph).
    g, soc : (S,) float64; parent, pedge : (S,) int32; closed : (S,) bool
        Workspace of ``S = N * n_levels * n_flags`` states: ``g`` all ``inf`` and ``closed`` all False on
        entry, and restored so on exit (only the touched entries are reset, so reuse is cheap).

    Returns
    -------
    (found, cost, n_expanded, states, socs, edges)
        ``states`` (K,) int64 from the start to the goal state (or, when not found, to the settled state
        nearest the goal), ``socs`` (K,) their SoC, ``edges`` (K,) the edge entering each state
        (-1 for a charge action, -2 for the start). State id ``s = (node * n_levels + bin) * n_flags + flag``.
    """
    per_node = n_levels * n_flags
    touched = [np.int64(0)]
    touched.pop()
    s0 = np.int64((start * n_levels + soc_level(soc0, q, n_levels)) * n_flags)
    g[s0] = 0.0
    soc[s0] = soc0
    parent[s0] = -1
    pedge[s0] = -2
    touched.append(s0)
    heap = [(h_node[start], s0)]
    best_state = s0
    best_d = _haversine_rad(lat_rad[start], lon_rad[start], lat_rad[goal], lon_rad[goal])
    n_exp = 0
    last = np.int64(-1)
    while len(heap) > 0:
        item = heapq.heappop(heap)
        s = item[1]
        if closed[s]:
            continue
        closed[s] = True
        n_exp += 1
        node = s // per_node
        flag = s % n_flags
        b = soc[s]
        gs = g[s]
        if node == goal and b >= arrive - SOC_EPS:
            last = s
            break
        dn = _haversine_rad(lat_rad[node], lon_rad[node], lat_rad[goal], lon_rad[goal])
        if dn < best_d:
            best_d = dn
            best_state = s
        # move successors
        for e in range(indptr[node], indptr[node + 1]):
            if b - edge_peak[e] < reserve:  # hard floor inside the edge too
                continue
            nb = b - edge_dsoc[e]
            if nb > 100.0:
                nb = 100.0
            if quantize:
                nb = np.floor(nb / q + SOC_EPS) * q
            if nb < reserve:  # hard floor, no tolerance: a plan never dips below it
                continue
            j = np.int64(indices[e])
            hj = h_node[j]
            if hj == np.inf:
                continue
            t = (j * n_levels + soc_level(nb, q, n_levels)) * n_flags
            r = _relax(g, soc, parent, pedge, closed, s, t, gs + edge_cost[e], nb, e)
            if r:
                if r == 2:
                    touched.append(t)
                heapq.heappush(heap, (g[t] + hj, t))
        # charge successor: +step, capped, only at chargers below the cap
        if is_charger[node] and b < cap - SOC_EPS:
            nb = min(cap, b + step)
            grid = grids[curve_of[node]]
            c = charge_cost_per_min * (tcum_interp(grid, nb) - tcum_interp(grid, b))
            if flag == 0:
                c += overhead_cost
            t = (node * n_levels + soc_level(nb, q, n_levels)) * n_flags + (n_flags - 1)
            r = _relax(g, soc, parent, pedge, closed, s, t, gs + c, nb, -1)
            if r:
                if r == 2:
                    touched.append(t)
                heapq.heappush(heap, (g[t] + h_node[node], t))
    found = last >= 0
    if not found:
        last = best_state
    cost = g[last] if found else np.inf
    states = trace_states(parent, last)
    socs = np.empty(states.shape[0])
    edges = np.empty(states.shape[0], np.int64)
    for k in range(states.shape[0]):
        socs[k] = soc[states[k]]
        edges[k] = pedge[states[k]]
    for t in touched:
        g[t] = np.inf
        closed[t] = False
    return found, cost, n_exp, states, socs, edges


@njit(cache=True, nogil=True)
def dijkstra_kernel(indptr, indices, weight, aux, source, budget, target_mask, exclude,
                    stop_node=-1, stop_factor=np.inf):
    """Single-source Dijkstra on ``weight`` that also accumulates ``aux`` along the tree paths.

    Parameters
    ----------
    indptr, indices : CSR graph (pass the reversed graph for distances *to* a node).
    weight : (E,) float64
        Non-negative edge weights (e.g. hours).
    aux : (E,) float64
        A second per-edge quantity summed along the shortest-weight tree (e.g. SoC %).
    source : int
    budget : float
        Nodes whose accumulated ``aux`` exceeds ``budget`` are not expanded or returned (``inf`` = none).
    target_mask : (N,) bool
        Stop at the first settled node with ``target_mask`` true (all false: full tree).
    exclude : int
        A node never returned as target (-1: none).
    stop_node, stop_factor : int, float
        Bounded search: once ``stop_node`` is settled at distance ``D``, stop when the next distance to
        settle exceeds ``stop_factor * D``. Unsettled nodes then get ``dist = inf``; every one of them is
        at least ``stop_factor * D`` away (so ``min(dist, stop_factor * D)`` is a valid lower bound).

    Returns
    -------
    (dist, acc, pedge, found) : dist/acc (N,) float64 (inf when not reached / not settled), pedge (N,)
    int64 tree edge entering each node (-1 none), found = the target node settled or -1.
    """
    n = indptr.shape[0] - 1
    dist = np.full(n, np.inf)
    acc = np.full(n, np.inf)
    pedge = np.full(n, -1, np.int64)
    done = np.zeros(n, np.bool_)
    dist[source] = 0.0
    acc[source] = 0.0
    heap = [(0.0, np.int64(source))]
    bound = np.inf
    while len(heap) > 0:
        item = heapq.heappop(heap)
        u = item[1]
        if done[u]:
            continue
        if item[0] > bound:
            for v in range(n):
                if not done[v]:
                    dist[v] = np.inf
                    acc[v] = np.inf
                    pedge[v] = -1
            return dist, acc, pedge, -1
        done[u] = True
        if u == stop_node:
            bound = stop_factor * dist[u]
        if target_mask[u] and u != exclude:
            return dist, acc, pedge, u
        du = dist[u]
        au = acc[u]
        for e in range(indptr[u], indptr[u + 1]):
            v = np.int64(indices[e])
            if done[v]:
                continue
            na = au + aux[e]
            if na > budget:
                continue
            nd = du + weight[e]
            if nd < dist[v]:
                dist[v] = nd
                acc[v] = na
                pedge[v] = e
                heapq.heappush(heap, (nd, v))
    return dist, acc, pedge, -1
