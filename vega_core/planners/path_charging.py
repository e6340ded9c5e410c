"""The fastest charging schedule on a fixed road path: where to stop and how much to charge.

Given the road edges a plan drives (any planner's, e.g. the learned policy's), :func:`best_charging` chooses
the stops and their departure SoCs that minimise the total trip time on that path, under the plan's options
(reserve everywhere, arrival minimum, charge cap, per-stop overhead, each site's own power). The road path
itself is kept; only the stops change. The candidate stops are every charger on the path: a charger on a road
node, or a charging site attached to a road node of the path by its two access legs (the detour ``P -> site
-> P``, whose energy and time count).

The method is an exact label sweep along the path (the fixed-path refuelling problem with a non-linear
charging curve): a label is ``(charging + detour minutes so far, SoC)``, and at each candidate every label may
stop and leave at any SoC of a grid (:data:`TARGET_STEP_PCT` apart, up to the cap). Labels another label
dominates (no more minutes, no less SoC) are dropped, so the sweep keeps at most a few hundred labels.
Between candidates the SoC follows the shared energy model edge by edge (peaks checked against the reserve,
never above 100 % on a recovering descent), so the result is exact for departures on the grid; the shared
simulator re-simulates the returned actions as for every plan.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from numba import njit

from vega_core.energy.charging import SiteCharging
from vega_core.energy.physics import VehicleParams
from vega_core.geo import haversine_km
from vega_core.graph.road_graph import RoadGraph
from vega_core.planners.kernels import _haversine_rad, tcum_interp
from vega_core.planners.simulate import (
    CHARGE,
    ChargeTo,
    access_edges,
    charging_table,
    edge_chord_km,
    edge_model,
)
from vega_core.planners.trip import PlanOptions

#: departure SoCs a stop may choose, % apart (the cap is always one of them)
TARGET_STEP_PCT = 0.25
#: :func:`repair`: rounds of "fastest roads between the chosen stops, then the fastest stops on them"
SHORTCUT_ROUNDS = 3
#: :func:`repair`: at most this many schedules of paths that skip a stop off the best corridor
DROP_TRIES = 8
#: :func:`repair`: the most consecutive stops one skip replaces by the fastest roads around them (tuning set: 1 gives
#: 21.375 h mean trip time, 2 gives 21.367 h at +23 % median planning time; 1 kept)
DROP_SPAN = 1
#: :func:`repair`: a stop is skipped only where the fastest roads around it save at least this, minutes
DROP_MIN_GAIN_MIN = 1.0
#: :func:`repair`: stops whose straight-line detour (km) between the stop before and after is smaller are not tried
DROP_MIN_OFFSET_KM = 2.0
#: minutes: labels whose time differs by less are treated as equal in the dominance test
_EPS_MIN = 1e-9


def road_edges(graph: RoadGraph, actions) -> list[int]:
    """The road edges of ``actions`` in order: charge actions and station access legs removed (a stop's
    detour ``P -> site -> P`` leaves the path at ``P`` and rejoins it there)."""
    leg = access_edges(graph)
    return [int(a) for a in actions if not isinstance(a, ChargeTo) and int(a) != CHARGE and not leg[int(a)]]


def _site_options(graph: RoadGraph) -> tuple[np.ndarray, np.ndarray]:
    """``(ptr, rows)``: the chargers a stop at road node ``v`` can use are ``rows[ptr[v]:ptr[v+1]]``, each
    ``(charger node, leg out, leg in)``: the node itself (legs -1) or a site attached there; cached on the graph."""
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    if "site_options" not in c:
        out: list[tuple[int, int, int, int]] = []  # (road node, charger, leg out, leg in)
        site = graph.is_site_node
        for v in np.flatnonzero(graph.is_charger & ~site):
            out.append((int(v), int(v), -1, -1))
        src, dst = graph.edge_source, graph.indices
        for e in np.flatnonzero(site[dst] & ~site[src]):  # P -> S
            s, p = int(dst[e]), int(src[e])
            back = [int(k) for k in range(graph.indptr[s], graph.indptr[s + 1]) if int(dst[k]) == p]
            if back and graph.is_charger[s]:
                out.append((p, s, int(e), back[0]))
        arr = np.asarray(sorted(out), np.int64).reshape(-1, 4)
        ptr = np.zeros(graph.n_nodes + 1, np.int64)
        np.cumsum(np.bincount(arr[:, 0], minlength=graph.n_nodes), out=ptr[1:])
        c["site_options"] = (ptr, np.ascontiguousarray(arr[:, 1:]))
    return c["site_options"]


def _option_table(graph: RoadGraph, path: np.ndarray, start: int) -> tuple[np.ndarray, np.ndarray]:
    """The stop options along ``path``: ``opt_ptr`` (P+1,) into ``opt`` (K, 3) rows ``(charger, leg out, leg in)``
    for each position ``p`` of the path (the node edge ``p`` leaves; the goal is no candidate)."""
    ptr, rows = _site_options(graph)
    nodes = np.concatenate([[int(start)], np.asarray(graph.indices[path[:-1]], np.int64)]) if path.size \
        else np.zeros(0, np.int64)
    lo, cnt = ptr[nodes], ptr[nodes + 1] - ptr[nodes]
    opt_ptr = np.zeros(path.size + 1, np.int64)
    np.cumsum(cnt, out=opt_ptr[1:])
    idx = np.repeat(lo - opt_ptr[:-1], cnt) + np.arange(int(opt_ptr[-1]))
    return opt_ptr, rows[idx]


def best_charging(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions, start: int,
                  edges: list[int], table: SiteCharging | None = None) -> tuple[list, float] | None:
    """The fastest stops on the road path ``edges`` from ``start``.

    Parameters
    ----------
    graph, vehicle, options : the plan's conditions (apply :func:`~vega_core.planners.simulate.conditions`
        first, as the planners do)
    start : int           the path's first node
    edges : list of int   road edges, each leaving the previous one's head
    table : the charging table (default: :func:`~vega_core.planners.simulate.charging_table` of ``options``)

    Returns
    -------
    ``(actions, stop_min)``: the actions (edges, access legs and :class:`ChargeTo` stops) and the minutes spent
    on stops (charging, overheads and detours); None when no schedule keeps the reserve and the arrival minimum.
    """
    em = edge_model(graph, vehicle)
    table = table or charging_table(graph, vehicle, options)
    path = np.asarray(edges, np.int64)
    if path.size:
        tails = np.asarray(graph.edge_source[path], np.int64)
        prev = np.concatenate([[int(start)], np.asarray(graph.indices[path[:-1]], np.int64)])
        broken = np.flatnonzero(tails != prev)
        if broken.size:
            k = int(broken[0])
            raise ValueError(f"edge {int(path[k])} does not leave node {int(prev[k])}: the path is not connected")
    ptr, opt = _option_table(graph, path, int(start))
    reserve, cap = float(options.reserve_pct), float(options.charge_cap_pct)
    targets = np.unique(np.concatenate([np.arange(reserve, cap, TARGET_STEP_PCT), [cap]]))
    floor = max(float(options.arrive_floor_pct), reserve)
    found, stop_min, r_pos, r_opt, r_tgt = _sweep(
        path, em.dsoc_pct, em.peak_pct, em.time_h, ptr, opt, table.grids, table.curve_of,
        targets, float(options.initial_soc_pct), reserve, cap, float(options.stop_overhead_min), floor)
    if not found:
        return None
    stops = {int(p): (int(opt[o, 1]), float(t), int(opt[o, 2])) for p, o, t in zip(r_pos, r_opt, r_tgt, strict=True)}
    actions: list = []
    for pos in range(path.size + 1):
        if pos in stops:
            lo, tg, li = stops[pos]
            actions += ([lo] if lo >= 0 else []) + [ChargeTo(tg)] + ([li] if li >= 0 else [])
        if pos < path.size:
            actions.append(int(path[pos]))
    return actions, float(stop_min)


@njit(cache=True, nogil=True)
def _pareto(t, b, ids, n):
    """Keep, in place, the first ``n`` labels no other dominates (no more minutes and no less SoC); returns the
    new count (the kept labels end sorted by SoC, descending)."""
    order = np.argsort(t[:n], kind="mergesort")
    order = order[np.argsort(-b[:n][order], kind="mergesort")]  # SoC descending, then minutes ascending
    tt, bb, ii = t[:n][order], b[:n][order], ids[:n][order]
    m = 0
    best = np.inf
    for k in range(n):
        if tt[k] < best - _EPS_MIN:
            t[m], b[m], ids[m] = tt[k], bb[k], ii[k]
            m += 1
            best = tt[k]
    return m


@njit(cache=True, nogil=True)
def _sweep(path, dsoc, peak, time_h, opt_ptr, opt, grids, curve_of, targets, soc0, reserve, cap, ovh, floor):
    """The label sweep of :func:`best_charging` (see the module docstring).

    Parameters: ``path`` (P,) edge ids; ``dsoc``, ``peak`` (E,) % and ``time_h`` (E,) hours per edge (only the access
    legs' are read: the road path's driving time is the caller's);
    ``opt_ptr`` (P+1,) / ``opt`` (K, 3) the stop options of each position; ``grids`` (R, G) cumulative charging
    minutes and ``curve_of`` (N,) the row of each node; ``targets`` (T,) departure SoCs, ascending, %; the start
    SoC, reserve, cap (%), the overhead per stop (min) and the SoC floor on arrival (%).

    A label is ``(t, b, id)``: minutes on stops so far, SoC (%), and the record of its last stop; a record is
    ``(previous record, path position, option row, departure SoC)``, record 0 the start. Returns ``(found,
    stop_min, positions, option rows, departure SoCs)`` of the fastest schedule's stops, in order.
    """
    n_t = targets.shape[0]
    n_rec = 1 + n_t * opt.shape[0]
    rec_prev = np.empty(n_rec, np.int64)
    rec_pos = np.empty(n_rec, np.int64)
    rec_opt = np.empty(n_rec, np.int64)
    rec_tgt = np.empty(n_rec, np.float64)
    rec_prev[0] = -1
    nr = 1
    cap_lab = 4 * n_t + 16
    t = np.empty(cap_lab)
    b = np.empty(cap_lab)
    ids = np.empty(cap_lab, np.int64)
    t[0], b[0], ids[0] = 0.0, soc0, 0
    n = 1
    n_path = path.shape[0]
    for pos in range(n_path + 1):
        if pos < n_path and opt_ptr[pos + 1] > opt_ptr[pos]:
            n0 = n  # labels before any stop here: every option starts from them
            for o in range(opt_ptr[pos], opt_ptr[pos + 1]):
                ch, lo, li = opt[o, 0], opt[o, 1], opt[o, 2]
                ts = np.empty(n0)
                bs = np.empty(n0)
                src = np.empty(n0, np.int64)
                m = 0
                for k in range(n0):  # drive the leg out; a label at or above the cap cannot charge
                    bk, tk = b[k], t[k]
                    if lo >= 0:
                        if bk - peak[lo] < reserve - 1e-9:
                            continue
                        tk += 60.0 * time_h[lo]
                        bk = min(100.0, bk - dsoc[lo])
                    if bk >= cap - 1e-9:
                        continue
                    ts[m], bs[m], src[m] = tk, bk, ids[k]
                    m += 1
                if m == 0:
                    continue
                if n + n_t > t.shape[0]:
                    grow = max(n + n_t, 2 * t.shape[0])
                    t2, b2, i2 = np.empty(grow), np.empty(grow), np.empty(grow, np.int64)
                    t2[:n], b2[:n], i2[:n] = t[:n], b[:n], ids[:n]
                    t, b, ids = t2, b2, i2
                grid = grids[curve_of[ch]]
                order = np.argsort(bs[:m])
                j = 0
                best, arg = np.inf, -1
                for q in range(n_t):  # leave at targets[q]: the best label below it, by t - T(b)
                    tg = targets[q]
                    while j < m and bs[order[j]] < tg - 1e-9:
                        k = order[j]
                        base = ts[k] - tcum_interp(grid, bs[k])
                        if base < best:
                            best, arg = base, k
                        j += 1
                    if arg < 0:
                        continue
                    nt = best + tcum_interp(grid, tg) + ovh
                    nb = tg
                    if li >= 0:  # and the leg back
                        if nb - peak[li] < reserve - 1e-9:
                            continue
                        nt += 60.0 * time_h[li]
                        nb = min(100.0, nb - dsoc[li])
                    rec_prev[nr], rec_pos[nr], rec_opt[nr], rec_tgt[nr] = src[arg], pos, o, tg
                    t[n], b[n], ids[n] = nt, nb, nr
                    n += 1
                    nr += 1
            n = _pareto(t, b, ids, n)
        if pos == n_path:
            break
        e = path[pos]
        m = 0
        for k in range(n):  # drive the edge: the peak keeps the reserve, never above a full battery
            if b[k] - peak[e] >= reserve - 1e-9:
                t[m], b[m], ids[m] = t[k], min(100.0, b[k] - dsoc[e]), ids[k]
                m += 1
        n = m
        if n == 0:
            break
    best, j = np.inf, -1
    for k in range(n):
        if b[k] >= floor - 1e-9 and t[k] < best:
            best, j = t[k], k
    if j < 0:
        return False, np.inf, np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
    cnt = 0
    r = ids[j]
    while r > 0:
        cnt += 1
        r = rec_prev[r]
    pos_o, opt_o, tgt_o = np.empty(cnt, np.int64), np.empty(cnt, np.int64), np.empty(cnt)
    r = ids[j]
    for k in range(cnt - 1, -1, -1):
        pos_o[k], opt_o[k], tgt_o[k] = rec_pos[r], rec_opt[r], rec_tgt[r]
        r = rec_prev[r]
    return True, best, pos_o, opt_o, tgt_o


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


def fastest_path(graph: RoadGraph, time_h: np.ndarray, u: int, v: int, work: _Workspace | None = None
                 ) -> list[int] | None:
    """Edges of the time-shortest path ``u -> v`` (A* on ``time_h`` (E,) hours, straight-line heuristic), None
    when ``v`` cannot be reached. ``work`` reuses the search arrays across calls on one graph."""
    if int(u) == int(v):
        return []
    work = work or _Workspace.of(graph)
    edges = _astar(graph.indptr, graph.indices, np.ascontiguousarray(time_h, np.float64), work.lat_rad, work.lon_rad,
                   _heuristic_scale(graph, time_h), int(u), int(v), work.dist, work.pedge, work.closed,
                   graph.edge_source)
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


def stop_nodes(graph: RoadGraph, start: int, actions) -> list[int]:
    """The road nodes where the stops of ``actions`` leave the road (a site's attach point, or the charger
    node itself), in order."""
    return [v for v, _ in stop_positions(graph, start, actions)]


def stop_positions(graph: RoadGraph, start: int, actions) -> list[tuple[int, int]]:
    """``[(road node, road edges before it), ...]`` of the stops of ``actions``, in order: the node where each
    stop leaves the road (a site's attach point, or the charger node itself) and its position on the road path
    (:func:`road_edges`)."""
    leg = access_edges(graph)
    node, out, prev_leg, k = int(start), [], False, 0
    for a in actions:
        if isinstance(a, ChargeTo) or int(a) == CHARGE:
            if not prev_leg and (not out or out[-1][0] != node):
                out.append((node, k))
            continue
        a = int(a)
        if leg[a]:
            if graph.is_site_node[graph.indices[a]]:
                out.append((node, k))
            prev_leg = True
        else:
            prev_leg = False
            k += 1
        node = int(graph.indices[a])
    return out


def without_loops(graph: RoadGraph, start: int, path: list[int]) -> list[int]:
    """``path`` with every cycle cut out (a node visited twice keeps the first visit and what follows the last)."""
    out: list[int] = []
    seen = {int(start): 0}
    for e in path:
        v = int(graph.indices[e])
        if v in seen:
            k = seen[v]
            for f in out[k:]:
                seen.pop(int(graph.indices[f]), None)
            del out[k:]
            seen[v] = k
        else:
            out.append(int(e))
            seen[v] = len(out)
    return out


def repair(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions, start: int, goal: int, actions,
           rounds: int | None = None, drops: int | None = None) -> tuple[list, float] | None:
    """A faster plan along the road path of ``actions`` (any planner's; one that stops short of ``goal`` is cut
    where it came closest to the goal and completed by the fastest roads from there). Each step keeps its result
    only when it shortens the trip:

    1. the fastest stops (:func:`best_charging`) on that path, and on it with its loops cut out;
    2. up to ``rounds`` times (default :data:`SHORTCUT_ROUNDS`): the fastest roads between consecutive stops, and
       the fastest stops on those;
    3. up to ``drops`` tries (default :data:`DROP_TRIES`): the fastest roads from the stop before a stop (or a run
       of up to :data:`DROP_SPAN` stops) to the stop after it, where those are at least :data:`DROP_MIN_GAIN_MIN`
       faster than the way through it (a stop off the best corridor; stops within :data:`DROP_MIN_OFFSET_KM` of the
       straight line between those two are not tried), and the fastest stops on the new path.

    Returns ``(actions, total_min)`` of the fastest schedule found (driving, detours, charging and overheads,
    minutes), None when none keeps the reserve and the arrival minimum."""
    rounds = SHORTCUT_ROUNDS if rounds is None else int(rounds)
    drops = DROP_TRIES if drops is None else int(drops)
    em = edge_model(graph, vehicle)
    table = charging_table(graph, vehicle, options)
    work = _Workspace.of(graph)
    start, goal = int(start), int(goal)
    path = road_edges(graph, actions)
    end = int(graph.indices[path[-1]]) if path else start
    if end != goal:  # cut where the path came closest to the goal (a roll-out that wandered), then the fastest roads
        nodes = np.concatenate([[start], np.asarray(graph.indices[path], np.int64)]) if path else np.array([start])
        k = int(np.argmin(haversine_km(graph.lat_deg[nodes], graph.lon_deg[nodes], graph.lat_deg[goal],
                                       graph.lon_deg[goal])))
        rest = fastest_path(graph, em.time_h, int(nodes[k]), goal, work)
        if rest is None:
            return None
        path = path[:k] + rest

    def schedule(p: list[int]) -> tuple[list, float] | None:
        res = best_charging(graph, vehicle, options, start, p, table)
        return None if res is None else (res[0], 60.0 * float(em.time_h[p].sum()) + res[1])

    best, best_min, best_path = None, np.inf, path
    flat = without_loops(graph, start, path)
    for p in (path, flat) if flat != path else (path,):
        r = schedule(p)
        if r is not None and r[1] < best_min - 1e-6:
            (best, best_min), best_path = r, p
    if best is None:
        return None
    for _ in range(rounds):
        way = [start] + stop_nodes(graph, start, best) + [goal]
        new: list[int] = []
        for u, v in zip(way[:-1], way[1:], strict=True):
            seg = fastest_path(graph, em.time_h, u, v, work)
            if seg is None:
                return best, best_min
            new += seg
        if new == best_path:
            break
        r = schedule(new)
        if r is None or r[1] >= best_min - 1e-6:
            break
        (best, best_min), best_path = r, new
    tries = 0
    while tries < drops:
        stops = stop_positions(graph, start, best)
        way = [(start, 0)] + stops + [(goal, len(best_path))]
        cum = np.concatenate([[0.0], np.cumsum(em.time_h[best_path])])
        ids = np.array([v for v, _ in way], np.int64)
        lat, lon = graph.lat_deg[ids], graph.lon_deg[ids]
        leg_km = np.concatenate([[0.0], np.cumsum(haversine_km(lat[:-1], lon[:-1], lat[1:], lon[1:]))])
        better = False
        for span in range(1, DROP_SPAN + 1):  # skip ``span`` consecutive stops k .. k + span - 1
            for k in range(1, len(way) - span):
                a, z = k - 1, k + span
                chord = float(haversine_km(lat[a], lon[a], lat[z], lon[z]))
                if leg_km[z] - leg_km[a] - chord < DROP_MIN_OFFSET_KM:
                    continue  # the stops are on the straight line from the one before to the one after
                (u, i), (w, j) = way[a], way[z]
                direct = fastest_path(graph, em.time_h, u, w, work)
                if direct is None or 60.0 * (cum[j] - cum[i] - float(em.time_h[direct].sum())) < DROP_MIN_GAIN_MIN:
                    continue
                tries += 1
                new = best_path[:i] + direct + best_path[j:]
                r = schedule(new)
                if r is not None and r[1] < best_min - 1e-6:
                    (best, best_min), best_path = r, new
                    better = True
                    break
                if tries >= drops:
                    break
            if better or tries >= drops:
                break
        if not better:
            break
    return best, best_min
