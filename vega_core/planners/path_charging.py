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
from vega_core.geo import EARTH_RADIUS_KM, haversine_km
from vega_core.graph.road_graph import RoadGraph
from vega_core.planners.kernels import _haversine_rad, tcum_interp, trace_states
from vega_core.planners.label_kernel import _grow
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
# The moves of :func:`repair` and their limits. Tuning sets (never the benchmark pairs): US seed 7, 30 pairs, and fr / jp
# seed 2601, 20 pairs (300-1200 km), each with the Rivian R1T, Kia EV6 LR RWD and VW ID.4 Pro 2024 (docs/research.md).

#: rounds of "fastest roads between the chosen stops, then the fastest stops on them"
SHORTCUT_ROUNDS = 3
#: where the fastest roads between all stops at once have no faster schedule, at most this many single segments are
#: tried (largest saving first; jp tuning set 11.82 -> 11.74 h mean trip time)
SEGMENT_TRIES = 8
#: rounds of "the fastest roads one charge covers between stops" (:meth:`_Repair.eco_segments`; also the fallback of
#: a skip whose fastest roads no charge covers; 0: off). jp tuning set 11.62 -> 11.51 h
ECO_ROUNDS = 3
#: :func:`_budget_path`: a label with no more hours and at most this much less SoC (%) dominates
ECO_SOC_EPS_PCT = 0.05
#: :func:`_budget_path`: the search gives up after this many labels (jp tuning set: 20 k 11.523 h, 50 k and 200 k
#: 11.511 h at p90 planning time 0.28 / 0.97 s)
ECO_MAX_LABELS = 50_000
#: where the path has no schedule, start from :func:`rescue_path` (it has one wherever any path has)
RESCUE = True
#: at most this many schedules of paths that skip a stop off the best corridor
DROP_TRIES = 8
#: the most consecutive stops one skip replaces by the fastest roads around them (US tuning set: 1 gives 21.375 h mean
#: trip time, 2 gives 21.367 h at +23 % median planning time; 1 kept)
DROP_SPAN = 1
#: a stop is skipped only where the fastest roads around it save at least this, minutes
DROP_MIN_GAIN_MIN = 1.0
#: stops whose straight-line detour (km) between the stop before and after is smaller are not tried
DROP_MIN_OFFSET_KM = 2.0
#: also plan on the fastest roads to the goal (:meth:`_Repair.corridors`; US tuning set 21.375 -> 21.257 h with it
#: always on, jp 11.74 -> 11.62 h)
CORRIDOR = True
#: ... only where the plan drives more than this fraction longer than the fastest roads: it costs ~0.1 s on a
#: coast-to-coast trip. US tuning set: 2 % keeps 63 % of the gain (21.30 h; every gain above 1 h), jp and fr all
CORRIDOR_TRIGGER = 0.02
#: ... and always on trips whose start and goal are at most this far apart (straight line, km; 0: never). The
#: driving trigger misses plans on the right roads with the wrong chargers, and fast roads where a slower one with one
#: good charger wins. Tuning sets (mean gap, planning median; fr seed 2602: Kona 64, Leaf 62, Soul EV 64, Fiat 500e,
#: R1S, 30 pairs): 0 km fr +0.25 % / fr-2602 +0.68 % (6 trips > 5 %) / jp +0.195 % / US +0.426 % at 0.09 s (US);
#: 800 km +0.14 / +0.15 / +0.155 / +0.395 %; 1,500 km +0.12 / +0.10 (none > 5 %) / +0.142 / +0.367 % at 0.16 s;
#: 3,000 km the same abroad and US +0.209 % at 0.84 s. SF-NY (4,100 km) is never affected
CORRIDOR_ALWAYS_KM = 1500.0
#: chargers off the fastest roads up to :data:`DETOUR_KM` are candidates (:func:`detour_options`)
DETOUR = True
#: :func:`detour_options`: the farthest a candidate lies off the path (straight line, km; jp tuning set 5 / 15 / 30 km:
#: 11.684 / 11.647 / 11.624 h with one corridor; 15 kept)
DETOUR_KM = 15.0
#: schedule both corridors, not only the walk of :func:`fastest_corridor` where the fastest roads have no schedule
#: (jp tuning set 11.647 -> 11.621 h)
CORRIDOR_BOTH = True
#: :func:`fastest_corridor`: off the fastest roads, the walk tries this many chargers per ring
INSERT_TRIES = 4
#: :func:`fastest_corridor`: off the fastest roads, chargers within these fractions of the distance the charge
#: covers (straight line) are tried, nearest the goal first
CORRIDOR_REACH_FRACTIONS = (0.8, 0.6, 0.4)
#: :meth:`_Repair.corridors`: also the corridor of :func:`charger_hops`
HOPS = True
#: :meth:`_Repair.corridors`: also the corridor of the charging-station graph with exact charging
#: (:func:`vega_core.planners.station_graph.station_corridor`). Tuning sets, mean trip time / mean and worst gap: fr
#: six cars 11.012 -> 10.985 h, +0.43 / +13.5 % -> +0.25 / +2.6 % (two trips > 5 % -> none); jp 11.371 -> 11.369 h;
#: US 21.299 h both (its ellipse holds too many chargers on most US trips). Instead of :data:`HOPS`: fr 11.035 h
STATIONS = True
#: ... the chain only where the station graph gave no plan (tuning sets: the same plans, planning median fr 0.116 ->
#: 0.073 s, jp 0.247 -> 0.182 s, US 0.149 -> 0.138 s)
HOPS_ONLY_WITHOUT_STATIONS = True
#: :func:`charger_hops`: the most chargers its search expands before it gives up
HOPS_MAX_EXPANSIONS = 400
#: :func:`fastest_corridor`: the most stops its walk makes before it gives up
CORRIDOR_MAX_STOPS = 200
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


def _hub_mask(graph: RoadGraph) -> np.ndarray:
    """(N,) bool: the road nodes where a stop can charge (:func:`_site_options` has a row for them); cached."""
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    if "hub_mask" not in c:
        c["hub_mask"] = np.diff(_site_options(graph)[0]) > 0
    return c["hub_mask"]


def _leaving_nodes(graph: RoadGraph, path: np.ndarray, start: int) -> np.ndarray:
    """(P,) the node each edge of ``path`` leaves (``start`` first); for a connected path, also its stop positions."""
    if not path.size:
        return np.zeros(0, np.int64)
    return np.concatenate([[int(start)], np.asarray(graph.indices[path[:-1]], np.int64)])


def _option_table(graph: RoadGraph, path: np.ndarray, start: int, em, detours=None):
    """The stop options along ``path``.

    Returns ``(opt_ptr, opt, legs, leg_edges)``: ``opt_ptr`` (P+1,) into ``opt`` (K, 3) rows ``(charger, leg out,
    leg in)`` for each position ``p`` of the path (the node edge ``p`` leaves; the goal is no candidate); a leg is a
    row of ``legs`` (L, 3) ``(SoC used %, peak SoC drop below the leg's start %, minutes)`` (-1: none) and
    ``leg_edges[l]`` its edges. ``detours`` adds stops off the path, ``(position, roads out, site option row,
    roads back)``: the roads from the path node to a road node with stop options, one of those, and the roads back.
    """
    ptr, rows = _site_options(graph)
    nodes = _leaving_nodes(graph, path, start)
    lo, cnt = ptr[nodes], ptr[nodes + 1] - ptr[nodes]
    pos = np.repeat(np.arange(path.size), cnt)
    base = np.zeros(path.size + 1, np.int64)
    np.cumsum(cnt, out=base[1:])
    opt = rows[np.repeat(lo - base[:-1], cnt) + np.arange(int(base[-1]))].copy()
    edges, inv = np.unique(opt[:, 1:], return_inverse=True)  # the single-edge access legs (and -1)
    inv = inv.reshape(-1, 2)
    real = edges >= 0
    e = edges[real]
    legs = np.column_stack([em.dsoc_pct[e], em.peak_pct[e], 60.0 * em.time_h[e]])
    leg_id = np.cumsum(real) - 1
    opt[:, 1:] = np.where(real[inv], leg_id[inv], -1)
    leg_edges = [[int(x)] for x in e]
    if detours:
        more, extra = [], []
        for p, out_e, r, in_e in detours:
            ch, l_out, l_in = (int(x) for x in rows[r])
            ids = []
            for seq in (list(out_e) + ([l_out] if l_out >= 0 else []), ([l_in] if l_in >= 0 else []) + list(in_e)):
                if not seq:
                    ids.append(-1)
                    continue
                a = np.asarray(seq, np.int64)
                d = em.dsoc_pct[a]
                used = np.concatenate([[0.0], np.cumsum(d)[:-1]])
                extra.append((float(d.sum()), float((used + em.peak_pct[a]).max()), 60.0 * float(em.time_h[a].sum())))
                leg_edges.append([int(x) for x in seq])
                ids.append(len(leg_edges) - 1)
            more.append((int(p), ch, ids[0], ids[1]))
        m = np.asarray(more, np.int64).reshape(-1, 4)
        legs = np.vstack([legs, np.asarray(extra, np.float64).reshape(-1, 3)])
        pos = np.concatenate([pos, m[:, 0]])
        opt = np.vstack([opt, m[:, 1:]])
        order = np.argsort(pos, kind="stable")
        pos, opt = pos[order], opt[order]
    opt_ptr = np.zeros(path.size + 1, np.int64)
    np.cumsum(np.bincount(pos, minlength=path.size), out=opt_ptr[1:])
    return opt_ptr, np.ascontiguousarray(opt), np.ascontiguousarray(legs, np.float64).reshape(-1, 3), leg_edges


def _unit_xyz(graph: RoadGraph) -> np.ndarray:
    """(N, 3) unit vectors of the nodes (chord distances order like great-circle ones); cached on the graph."""
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    if "unit_xyz" not in c:
        la, lo = np.radians(graph.lat_deg), np.radians(graph.lon_deg)
        c["unit_xyz"] = np.column_stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)])
    return c["unit_xyz"]


def detour_options(graph: RoadGraph, vehicle: VehicleParams, start: int, edges: list[int],
                   max_km: float | None = None, work: _Workspace | None = None, fastest=None) -> list:
    """Stops off the road path ``edges`` for :func:`best_charging`: every road node with stop options within
    ``max_km`` (straight line; default :data:`DETOUR_KM`) of the path and not on it, reached from its nearest path
    node by the fastest roads there and back (``fastest(u, v)``, default :func:`fastest_path` on the car's edge
    times; a caller with several paths passes a remembering one). Returns ``[(position, roads out, site option row,
    roads back), ...]``."""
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
    xyz = _unit_xyz(graph)
    chord = 2.0 * np.sin(max_km / (2.0 * EARTH_RADIUS_KM))
    d, k = cKDTree(xyz[nodes]).query(xyz[hubs], distance_upper_bound=chord)
    out = []
    for h, p in zip(hubs[np.isfinite(d)], k[np.isfinite(d)], strict=True):
        a = int(nodes[p])
        there = fastest(a, int(h))
        back = fastest(int(h), a) if there is not None else None
        if back is not None:
            out += [(int(p), there, r, back) for r in range(int(ptr[h]), int(ptr[h + 1]))]
    return out


def best_charging(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions, start: int,
                  edges: list[int], table: SiteCharging | None = None, detours=None) -> tuple[list, float] | None:
    """The fastest stops on the road path ``edges`` from ``start``.

    Parameters
    ----------
    graph, vehicle, options : the plan's conditions (apply :func:`~vega_core.planners.simulate.conditions`
        first, as the planners do)
    start : int           the path's first node
    edges : list of int   road edges, each leaving the previous one's head
    table : the charging table (default: :func:`~vega_core.planners.simulate.charging_table` of ``options``)
    detours : stops off the path, ``[(position, roads out, site option row, roads back), ...]``
        (:func:`detour_options`; default none)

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
        prev = _leaving_nodes(graph, path, start)
        broken = np.flatnonzero(tails != prev)
        if broken.size:
            k = int(broken[0])
            raise ValueError(f"edge {int(path[k])} does not leave node {int(prev[k])}: the path is not connected")
    ptr, opt, legs, leg_edges = _option_table(graph, path, int(start), em, detours)
    reserve, cap = float(options.reserve_pct), float(options.charge_cap_pct)
    targets = np.unique(np.concatenate([np.arange(reserve, cap, TARGET_STEP_PCT), [cap]]))
    floor = float(options.arrive_floor_pct)
    found, stop_min, r_pos, r_opt, r_tgt = _sweep(
        path, em.dsoc_pct, em.peak_pct, ptr, opt, legs, table.grids, table.curve_of,
        targets, float(options.initial_soc_pct), reserve, cap, float(options.stop_overhead_min), floor)
    if not found:
        return None
    stops = {int(p): (int(opt[o, 1]), float(t), int(opt[o, 2])) for p, o, t in zip(r_pos, r_opt, r_tgt, strict=True)}
    actions: list = []
    for pos in range(path.size + 1):
        if pos in stops:
            lo, tg, li = stops[pos]
            actions += (leg_edges[lo] if lo >= 0 else []) + [ChargeTo(tg)] + (leg_edges[li] if li >= 0 else [])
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
def _sweep(path, dsoc, peak, opt_ptr, opt, legs, grids, curve_of, targets, soc0, reserve, cap, ovh, floor):
    """The label sweep of :func:`best_charging` (see the module docstring).

    Parameters: ``path`` (P,) edge ids; ``dsoc``, ``peak`` (E,) % per edge (the road path's driving time is the
    caller's); ``opt_ptr`` (P+1,) / ``opt`` (K, 3) the stop options of each position, their legs rows of ``legs``
    (L, 3) ``(SoC used %, peak drop %, minutes)``; ``grids`` (R, G) cumulative charging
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
                        if bk - legs[lo, 1] < reserve - 1e-9:
                            continue
                        tk += legs[lo, 2]
                        bk = min(100.0, bk - legs[lo, 0])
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
                        if nb - legs[li, 1] < reserve - 1e-9:
                            continue
                        nt += legs[li, 2]
                        nb = min(100.0, nb - legs[li, 0])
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


def charger_hops(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions, start: int, goal: int,
                 table: SiteCharging | None = None) -> list[int] | None:
    """A road path to ``goal`` from charger to charger: Dijkstra over the chargers, each hop the fastest roads one
    charge covers (leaving at the cap; from the start at its SoC), priced as its driving plus the overhead and the
    minutes back to the cap at the charger it reaches (that charger's own curve); A* with the straight-line driving
    time as the bound, at most :data:`HOPS_MAX_EXPANSIONS` chargers expanded. The corridor a planner built on a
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
    g_cost = {start: 0.0}
    via: dict[int, tuple[int, list[int]]] = {}
    heap = [(0.0, start)]
    done = set()
    while heap and len(done) < HOPS_MAX_EXPANSIONS:
        _, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        if u == goal:
            out, v = [], goal
            while v != start:
                v, edges = via[v]
                out = edges + out
            return out
        b0 = float(options.initial_soc_pct) if u == start else cap
        if is_hub[u]:
            b0 = max(b0, cap)
        nt = _charge_tree(graph.indptr, graph.indices, em.time_h, em.dsoc_pct, em.peak_pct, u, b0, reserve, dist,
                          pedge, soc, touched, used, deep, everywhere)
        reached = touched[:nt]
        ends = reached[is_hub[reached] | (reached == goal)]
        for v in ends.tolist():
            if v == u or v in done or (v == goal and soc[v] < floor - 1e-9):
                continue
            charge_min = 0.0
            if v != goal:
                grid = table.grids[table.curve_of[int(rows[ptr[v], 0])]]  # the first charging option at v
                charge_min = ovh + max(0.0, tcum_interp(grid, cap) - tcum_interp(grid, soc[v]))
            nc = g_cost[u] + 60.0 * dist[v] + charge_min
            if nc < g_cost.get(v, np.inf) - 1e-9:
                g_cost[v] = nc
                via[v] = (u, tree_path(graph, pedge, u, v))
                heapq.heappush(heap, (nc + 60.0 * scale * float(haversine_km(lat[v], lon[v], lat[goal], lon[goal])), v))
        dist[reached] = np.inf
    return None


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
           rounds: int | None = None, drops: int | None = None, fastest_h: float | None = None,
           info: dict | None = None) -> tuple[list, float] | None:
    """A faster plan along the road path of ``actions`` (any planner's; one that stops short of ``goal`` is cut
    where it came closest to the goal and completed by the fastest roads from there). Each step keeps its result
    only when it shortens the trip:

    1. the fastest stops (:func:`best_charging`) on that path, and on it with its loops cut out;
    2. up to ``rounds`` times (default :data:`SHORTCUT_ROUNDS`): the fastest roads between consecutive stops, and
       the fastest stops on those; where those roads have no faster schedule all at once, one segment at a time
       (up to :data:`SEGMENT_TRIES`, largest saving first);
    3. up to :data:`ECO_ROUNDS` times: between consecutive stops, the fastest roads one charge covers (leaving at
       the cap) where the plan drives slower ones (an exact (hours, SoC) label search, :meth:`_Repair.eco`);
    4. up to ``drops`` tries (default :data:`DROP_TRIES`): the fastest roads from the stop before a stop (or a run
       of up to :data:`DROP_SPAN` stops) to the stop after it, where those are at least :data:`DROP_MIN_GAIN_MIN`
       faster than the way through it (a stop off the best corridor; stops within :data:`DROP_MIN_OFFSET_KM` of the
       straight line between those two are not tried), and the fastest stops on the new path; where no charge
       covers those roads, the fastest roads one charge covers;
    5. where the plan drives more than :data:`CORRIDOR_TRIGGER` longer than the fastest roads to the goal
       (``fastest_h`` hours; default: searched here), and on every trip whose start and goal are at most
       :data:`CORRIDOR_ALWAYS_KM` apart: the fastest stops on those roads with chargers up to
       :data:`DETOUR_KM` off them (:func:`detour_options`), on the walk of :func:`fastest_corridor`, on the chain
       of :func:`charger_hops` and on the road path of the charging-station graph's fastest plan
       (:func:`~vega_core.planners.station_graph.station_corridor`) (:meth:`_Repair.corridors`), each refined by
       steps 2-4; the fastest of all is kept.

    Returns ``(actions, total_min)`` of the fastest schedule found (driving, detours, charging and overheads,
    minutes), None when none keeps the reserve and the arrival minimum. ``info`` (a dict) receives ``"corridor"``:
    where the kept plan's road path started: ``"policy"`` (the given path), ``"rescue"`` (:func:`rescue_path`),
    ``"fastest"``, ``"walk"``, ``"hops"`` or ``"stations"`` (step 5)."""
    rounds = SHORTCUT_ROUNDS if rounds is None else int(rounds)
    drops = DROP_TRIES if drops is None else int(drops)
    start, goal = int(start), int(goal)
    rep = _Repair(graph, vehicle, options, start, goal)
    path = road_edges(graph, actions)
    end = int(graph.indices[path[-1]]) if path else start
    if end != goal:  # cut where the path came closest to the goal (a roll-out that wandered), then the fastest roads
        nodes = np.concatenate([[start], np.asarray(graph.indices[path], np.int64)]) if path else np.array([start])
        k = int(np.argmin(haversine_km(graph.lat_deg[nodes], graph.lon_deg[nodes], graph.lat_deg[goal],
                                       graph.lon_deg[goal])))
        rest = rep.fastest(int(nodes[k]), goal)
        path = path[:k] + rest if rest is not None else []
    flat = without_loops(graph, start, path)
    best = rep.best_of([path] + ([flat] if flat != path else [])) if path else None
    origin = "policy"
    if best is None and RESCUE:  # no schedule on that path: the path of the highest charge has one if any path has
        safe = rescue_path(graph, vehicle, options, start, goal)
        best = rep.best_of([safe, without_loops(graph, start, safe)]) if safe is not None else None
        origin = "rescue"
    if best is None:
        return None
    best = rep.refine(best, rounds, drops)
    if CORRIDOR and fastest_h is None:
        fast = rep.fastest(start, goal)
        fastest_h = rep.driving_h(fast) if fast is not None else 0.0
    near = float(haversine_km(graph.lat_deg[start], graph.lon_deg[start], graph.lat_deg[goal],
                              graph.lon_deg[goal])) <= CORRIDOR_ALWAYS_KM
    if CORRIDOR and (near or rep.driving_h(best[2]) > (1.0 + CORRIDOR_TRIGGER) * fastest_h):
        for name, alt in rep.corridors():
            alt = rep.refine(alt, rounds, drops)
            if alt[1] < best[1] - 1e-6:
                best, origin = alt, name
    if info is not None:
        info["corridor"] = origin
    return best[0], best[1]


#: a schedule under repair: ``(actions, total minutes, road path)``
_Plan = tuple[list, float, list[int]]


class _Repair:
    """The moves of :func:`repair` on one trip (its conditions, tables and search workspace)."""

    def __init__(self, graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions, start: int, goal: int):
        self.graph, self.vehicle, self.options, self.start, self.goal = graph, vehicle, options, start, goal
        self.em = edge_model(graph, vehicle)
        self.table = charging_table(graph, vehicle, options)
        self.work = _Workspace.of(graph)
        self.is_hub = _hub_mask(graph)
        self._fast: dict[tuple[int, int], list[int] | None] = {}

    def driving_h(self, path: list[int]) -> float:
        """Driving hours of a road path."""
        return float(self.em.time_h[path].sum())

    def cum_h(self, path: list[int]) -> np.ndarray:
        """(P+1,) driving hours from the start to each position of a road path."""
        return np.concatenate([[0.0], np.cumsum(self.em.time_h[path])])

    def leg_limits(self, a: int, z: int, n_way: int) -> tuple[float, float]:
        """``(departure SoC, arrival floor)``, %, of the drive from way point ``a`` to ``z`` of ``n_way`` (start, stops,
        goal): the start SoC (at least the cap where the start can charge) or the cap at a stop; the arrival minimum
        at the goal, the reserve at a stop."""
        cap = float(self.options.charge_cap_pct)
        soc = cap if a > 0 else float(self.options.initial_soc_pct)
        if a == 0 and self.is_hub[self.start]:
            soc = max(soc, cap)
        floor = float(self.options.arrive_floor_pct) if z == n_way - 1 else float(self.options.reserve_pct)
        return soc, floor

    def fastest(self, u: int, v: int) -> list[int] | None:
        """:func:`fastest_path` ``u -> v`` on this trip's edge times, remembered (the moves ask for the same pairs)."""
        key = (int(u), int(v))
        if key not in self._fast:
            self._fast[key] = fastest_path(self.graph, self.em.time_h, key[0], key[1], self.work)
        return self._fast[key]

    def schedule(self, path: list[int]) -> _Plan | None:
        """The fastest stops on ``path`` (:func:`best_charging`) and the trip's total minutes; None: none."""
        res = best_charging(self.graph, self.vehicle, self.options, self.start, path, self.table)
        return None if res is None else (res[0], 60.0 * self.driving_h(path) + res[1], path)

    def best_of(self, paths: list[list[int]]) -> _Plan | None:
        out = None
        for p in paths:
            r = self.schedule(p)
            if r is not None and (out is None or r[1] < out[1] - 1e-6):
                out = r
        return out

    def corridors(self) -> list[tuple[str, _Plan]]:
        """The fastest stops on the fastest roads to the goal, chargers up to :data:`DETOUR_KM` off them included
        (:func:`detour_options`), on the walk of :func:`fastest_corridor` (only where the first has none unless
        :data:`CORRIDOR_BOTH`), on the chain of :func:`charger_hops` (with :data:`HOPS`) and on the charging-station
        graph's plan (with :data:`STATIONS`)."""
        from vega_core.planners.station_graph import station_corridor

        out = []
        for name in ("fastest", "walk", "stations", "hops"):
            if name == "fastest":
                path = self.fastest(self.start, self.goal)
            elif name == "walk":
                if out and not CORRIDOR_BOTH:
                    continue
                path = fastest_corridor(self.graph, self.vehicle, self.options, self.start, self.goal, self.work)
            elif name == "hops":
                if not HOPS or (HOPS_ONLY_WITHOUT_STATIONS and out and out[-1][0] == "stations"):
                    continue
                path = charger_hops(self.graph, self.vehicle, self.options, self.start, self.goal, self.table)
            else:
                if not STATIONS:
                    continue
                path = station_corridor(self.graph, self.vehicle, self.options, self.start, self.goal, self.table)
            if path is None:
                continue
            det = detour_options(self.graph, self.vehicle, self.start, path, fastest=self.fastest) if DETOUR else None
            res = best_charging(self.graph, self.vehicle, self.options, self.start, path, self.table, det)
            if res is not None:  # the detours driven become part of the road path
                plan = self.schedule(road_edges(self.graph, res[0]))
                if plan is not None:
                    out.append((name, plan))
        return out

    def drivable(self, path: list[int], soc: float, floor: float) -> bool:
        """Whether the car drives ``path`` from ``soc`` (%) keeping the reserve and arrives with ``floor`` (%)."""
        k, end = _reach(np.asarray(path, np.int64), self.em.dsoc_pct, self.em.peak_pct, float(soc),
                        float(self.options.reserve_pct))
        return k == len(path) and end >= floor - 1e-9

    def eco(self, u: int, w: int, soc: float, floor: float, budget_h: float) -> list[int] | None:
        """The fastest roads ``u -> w`` under ``budget_h`` hours that the car drives from ``soc`` (%) keeping the
        reserve and reaching ``w`` with ``floor`` (%), with no stop: the fastest roads where they do, else an exact
        search over (hours, SoC) labels (:func:`_budget_path`). None: none within the budget."""
        fast = self.fastest(u, w)
        if fast is None or self.drivable(fast, soc, floor):
            return fast
        edges = _budget_path(self.graph.indptr, self.graph.indices, self.em.time_h, self.em.dsoc_pct,
                             self.em.peak_pct, self.work.lat_rad, self.work.lon_rad,
                             _heuristic_scale(self.graph, self.em.time_h), int(u), int(w), float(soc),
                             float(self.options.reserve_pct), float(floor), float(budget_h), ECO_SOC_EPS_PCT,
                             ECO_MAX_LABELS)
        return None if edges.size == 1 and edges[0] < 0 else edges.tolist()

    def eco_segments(self, best: _Plan) -> _Plan | None:
        """Between consecutive stops, the fastest roads the car drives on one charge (:meth:`eco`, leaving at the
        cap) where the plan drives slower ones; the first faster plan, or None."""
        way, path = self.way(best), best[2]
        cum = self.cum_h(path)
        for k, ((u, i), (w, j)) in enumerate(zip(way[:-1], way[1:], strict=True)):
            budget = cum[j] - cum[i] - DROP_MIN_GAIN_MIN / 60.0
            seg = self.eco(u, w, *self.leg_limits(k, k + 1, len(way)), budget)
            if seg is None or self.driving_h(seg) > budget:
                continue
            r = self.schedule(path[:i] + seg + path[j:])
            if r is not None and r[1] < best[1] - 1e-6:
                return r
        return None

    def way(self, plan: _Plan) -> list[tuple[int, int]]:
        """``[(node, road edges before it), ...]``: the start, the stops and the goal of ``plan``."""
        return [(self.start, 0)] + stop_positions(self.graph, self.start, plan[0]) + [(self.goal, len(plan[2]))]

    def refine(self, best: _Plan, rounds: int, drops: int) -> _Plan:
        """Steps 2 to 4 of :func:`repair`."""
        for _ in range(rounds):
            new: list[int] = []
            way = self.way(best)
            for (u, _), (v, _) in zip(way[:-1], way[1:], strict=True):
                seg = self.fastest(u, v)
                if seg is None:
                    return best
                new += seg
            if new == best[2]:
                break
            r = self.schedule(new)
            if r is None or r[1] >= best[1] - 1e-6:
                r = self.one_segment(best)
                if r is None:
                    break
            best = r
        for _ in range(ECO_ROUNDS):
            r = self.eco_segments(best)
            if r is None:
                break
            best = r
        tries = 0
        while tries < drops:
            r, tried = self.skip(best, drops - tries)
            tries += tried
            if r is None:
                break
            best = r
        return best

    def one_segment(self, best: _Plan) -> _Plan | None:
        """The fastest roads between one pair of consecutive stops (up to :data:`SEGMENT_TRIES`, largest saving
        first), where those between all of them at once have no faster schedule. The first faster plan, or None."""
        way, path = self.way(best), best[2]
        cum = self.cum_h(path)
        cand = []
        for (u, i), (w, j) in zip(way[:-1], way[1:], strict=True):
            seg = self.fastest(u, w)
            if seg is not None:
                gain = 60.0 * (cum[j] - cum[i] - self.driving_h(seg))
                if gain >= DROP_MIN_GAIN_MIN:
                    cand.append((gain, i, j, seg))
        cand.sort(key=lambda c: -c[0])
        for _, i, j, seg in cand[:SEGMENT_TRIES]:
            r = self.schedule(path[:i] + seg + path[j:])
            if r is not None and r[1] < best[1] - 1e-6:
                return r
        return None

    def skip(self, best: _Plan, budget: int) -> tuple[_Plan | None, int]:
        """Step 4 of :func:`repair` once: the first faster plan that skips a run of up to :data:`DROP_SPAN` stops
        (at most ``budget`` schedules tried), and the number of schedules tried."""
        way, path = self.way(best), best[2]
        cum = self.cum_h(path)
        ids = np.array([v for v, _ in way], np.int64)
        lat, lon = self.graph.lat_deg[ids], self.graph.lon_deg[ids]
        leg_km = np.concatenate([[0.0], np.cumsum(haversine_km(lat[:-1], lon[:-1], lat[1:], lon[1:]))])
        stop_h = best[1] / 60.0 - self.driving_h(path)  # at most what skipping stops can save, h
        tries = 0
        for span in range(1, DROP_SPAN + 1):  # skip ``span`` consecutive stops k .. k + span - 1
            for k in range(1, len(way) - span):
                a, z = k - 1, k + span
                chord = float(haversine_km(lat[a], lon[a], lat[z], lon[z]))
                if leg_km[z] - leg_km[a] - chord < DROP_MIN_OFFSET_KM:
                    continue  # the stops are on the straight line from the one before to the one after
                (u, i), (w, j) = way[a], way[z]
                direct = self.fastest(u, w)
                if direct is None or 60.0 * (cum[j] - cum[i] - self.driving_h(direct)) < DROP_MIN_GAIN_MIN:
                    continue
                tries += 1
                r = self.schedule(path[:i] + direct + path[j:])
                if r is None and ECO_ROUNDS:  # no charge covers those roads: the fastest ones a charge covers
                    seg = self.eco(u, w, *self.leg_limits(a, z, len(way)), cum[j] - cum[i] + stop_h)
                    r = self.schedule(path[:i] + seg + path[j:]) if seg is not None else None
                if r is not None and r[1] < best[1] - 1e-6:
                    return r, tries
                if tries >= budget:
                    return None, tries
        return None, tries
