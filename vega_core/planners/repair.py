"""The repair of ``vega``: :func:`repair` gives any planner's road path (the learned policy's) the fastest stops and
then tries faster roads between them, keeping each move only where it shortens the trip.

The moves (:class:`_Repair`): the fastest stops on the path (:mod:`.fastest_stops`); the fastest roads between
stops (:func:`~vega_core.planners.road_paths.fastest_path`) and the fastest roads one charge covers (the eco
path, :func:`~vega_core.planners.road_paths._budget_path`); skipping a stop off the best corridor; the rescue path
where the given one has no schedule (:func:`~vega_core.planners.road_paths.rescue_path`); and the other corridors
to the goal: the fastest roads with detours, the walk and the chain (:mod:`.corridors`) and the charging-station
graph (:mod:`.station_graph`, below this module). The constants carry their tuning numbers.
"""

from __future__ import annotations

import numpy as np

from vega_core.energy.physics import VehicleParams
from vega_core.geo import haversine_km
from vega_core.graph.road_graph import RoadGraph
from vega_core.planners.corridors import charger_hops, detour_options, fastest_corridor, hub_power_kw
from vega_core.planners.fastest_stops import _hub_mask, best_charging, road_edges
from vega_core.planners.road_paths import (
    _budget_path,
    _heuristic_scale,
    _reach,
    _Workspace,
    fastest_path,
    rescue_path,
)
from vega_core.planners.simulate import (
    CHARGE,
    ChargeTo,
    access_edges,
    charging_table,
    edge_model,
)
from vega_core.planners.trip import PlanOptions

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
#: schedule both corridors, not only the walk of :func:`fastest_corridor` where the fastest roads have no schedule
#: (jp tuning set 11.647 -> 11.621 h)
CORRIDOR_BOTH = True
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
        # the moves and the corridors ask for the same road paths again (the corridors of a trip often share the
        # fastest roads): schedules and refinements are remembered by road path (a plan is a function of its road
        # path: every plan here comes from :meth:`schedule`), which keeps the plans as they were
        self._sched: dict[tuple[int, ...], _Plan | None] = {}
        self._refined: dict[tuple[tuple[int, ...], int, int], _Plan] = {}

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
        """The fastest stops on ``path`` (:func:`best_charging`) and the trip's total minutes; None: none
        (remembered per road path)."""
        key = tuple(path)
        if key not in self._sched:
            res = best_charging(self.graph, self.vehicle, self.options, self.start, path, self.table)
            self._sched[key] = None if res is None else (res[0], 60.0 * self.driving_h(path) + res[1], list(path))
        return self._sched[key]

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
        seen: dict[tuple[int, ...], _Plan | None] = {}  # a corridor on the road path of an earlier one: its plan
        power = None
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
            key = tuple(path)
            if key in seen:
                if seen[key] is not None:
                    out.append((name, seen[key]))
                continue
            seen[key] = None
            det = None
            if DETOUR:
                if power is None:
                    power = hub_power_kw(self.graph, self.table)
                det = detour_options(self.graph, self.vehicle, self.start, path, fastest=self.fastest, power_kw=power)
            res = best_charging(self.graph, self.vehicle, self.options, self.start, path, self.table, det)
            if res is not None:  # the detours driven become part of the road path
                plan = seen[key] = self.schedule(road_edges(self.graph, res[0]))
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
        """Steps 2 to 4 of :func:`repair` (remembered per road path of ``best``)."""
        key = (tuple(best[2]), int(rounds), int(drops))
        if key not in self._refined:
            self._refined[key] = self._refine(best, rounds, drops)
        return self._refined[key]

    def _refine(self, best: _Plan, rounds: int, drops: int) -> _Plan:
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
