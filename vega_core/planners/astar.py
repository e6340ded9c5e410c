"""Energy-aware A* (the paper's teacher, ``astar``) and its time-optimal setting (``optimal``).

Problem and state space (exactly what is searched)
--------------------------------------------------
A *label* is ``(node, b, g)``: a road node, the continuous SoC ``b`` (%) on arrival and the cost ``g``.
Labels are keyed by the **state** ``z = (node, k[, f])`` with the SoC bin ``k = floor(b / q)``
(``q = 5 %`` by default, the charge-action granularity, so ``0..100 %`` has 21 bins) and, only when a
per-stop overhead is set, a flag ``f`` = "the last action was a charge here" (so the overhead is paid
once per stop). Actions from a label:

* **move** along edge ``i -> j``: ``b' = b - 100 E_ij / B`` (physics.soc_after_move_pct), cost
  ``w_t T_ij + w_e E_ij`` (T in h, E in kWh); pruned when ``b' < reserve`` (paper: "budgeted");
* **charge** at a charger node with ``b < cap``: ``b' = min(cap, b + 5)``, cost
  ``(w_t / 60) T_chg(b -> b')`` (+ ``w_t * overhead_min / 60`` when ``f = 0``).

Each state keeps **one** label, the cheapest that reaches it (ties: first found); its continuous SoC is
carried on exactly (no rounding), so a returned plan re-simulated with continuous SoC reproduces the
search's SoC bit for bit and never drops below the reserve (``test_planners`` re-simulates it).
The search is a label-setting A* on this state graph; with a consistent heuristic it settles each state
with the same (minimum) cost as Dijkstra, i.e. it is *exact for this problem*: the minimum-cost plan
among plans in which every state is entered by its own cheapest label. (Keeping one label per bin is
the paper's discretisation; it can miss a plan that needs a higher-SoC but costlier label inside the
same 5 % bin. Measured: against exhaustive enumeration of every distinct continuous label on 95 tiny
synthetic graphs (12 nodes, 4 chargers) it is exactly optimal in 90 and 0.5-9.4 % costlier in 5; against
(cost, SoC)-Pareto label enumeration on 144 small real cases (130 km cut-outs of the French graph, 15-25
kWh batteries) it is exactly optimal in 125 and at most 2.3 % costlier in the others; on SF->NY, 1 % bins change the cost by < 0.03 %, and on 14 random feasible US routes
the 5 % time optimum is within 0.36 % (median 0.06 %) of the 1 % one. Consequently ``astar`` can, by
chance, find a plan up to ~0.1 % faster in total time than ``optimal`` (seen on 5 of those 14 routes);
``optimal`` is exact for the binned problem, not for continuous SoC. A finer ``soc_bin_pct`` shrinks that gap; ``quantize=True`` instead rounds SoC down to the
bin grid after each move, which gives an explicit finite product graph that ``tests/test_planners*``
solve independently with networkx and compare to this search.)

Weights and heuristics
----------------------
Costs are in hours: ``w_t = 1`` per hour of driving or charging and ``w_e`` hours per kWh. The default
``w_e = 0.012 h/kWh`` prices energy as the time to put it back into the battery at the average rate of
the paper's charging curve between 20 and 80 % (45 kWh in 32.4 min = 0.72 min/kWh); ``optimal`` sets
``w_e = 0``, so its cost is exactly the total trip time (driving + charging + overheads).

``heuristic="dijkstra"`` (default) is the exact remaining *move* cost to the goal from one backward
Dijkstra on ``w_t T + w_e E`` (ignores charging, so admissible; consistent by Bellman's equation).
``heuristic="paper"`` is the paper's ``w_t d(i,g)/v_max + w_e E~(i,g)`` written as ``d(i,g) * r`` with
``r = min_e (w_t T_e + w_e E_e) / chord_e`` over all edges. When the fastest road is also the most
energy-efficient per km this is exactly the paper's formula; otherwise the paper's literal ``E~ at v_max``
overestimates the energy of slower roads (energy per km, ``((rho A Cd v^2/2 + Crr m g)/eta + P_aux/v)``,
is smallest near 40 km/h for the Model 3, so it grows with speed on all roads) and is not admissible, so we take the edge-wise bound, which is admissible and consistent (triangle
inequality on the sphere). ``heuristic="zero"`` is plain Dijkstra.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager
from dataclasses import asdict, dataclass

import numpy as np

from vega_core.energy import physics
from vega_core.energy.physics import VehicleParams
from vega_core.geo import haversine_km
from vega_core.graph.road_graph import RoadGraph
from vega_core.planners import kernels
from vega_core.planners.registry import register_planner
from vega_core.planners.simulate import (
    CHARGE,
    Timer,
    build_trip,
    check_endpoints,
    curve_grid,
    edge_chord_km,
    edge_model,
    reversed_graph,
)
from vega_core.planners.trip import PlanOptions, Trip

#: default energy weight, hours per kWh: T_chg(20->80) / (0.6 * 75 kWh) with the paper's curve
DEFAULT_W_E_H_PER_KWH = 0.012
HEURISTICS = ("dijkstra", "paper", "zero")


@dataclass(frozen=True)
class SearchConfig:
    """Settings of the (node, SoC-bin) search.

    Attributes
    ----------
    w_t : float
        Cost per hour of driving / charging (> 0).
    w_e : float
        Cost per kWh of energy, hours per kWh (>= 0; 0 = time-optimal).
    soc_bin_pct : float
        Width ``q`` of an SoC bin, % (default 5, the charge step). Must divide 100.
    quantize : bool
        Round SoC down to the bin grid after every move (explicit finite state graph, conservative).
    heuristic : str
        ``"dijkstra"`` (exact remaining move cost), ``"paper"`` (haversine bound) or ``"zero"``.
    """

    w_t: float = 1.0
    w_e: float = DEFAULT_W_E_H_PER_KWH
    soc_bin_pct: float = physics.CHARGE_STEP_PCT
    quantize: bool = False
    heuristic: str = "dijkstra"

    def __post_init__(self) -> None:
        if not self.w_t > 0:
            raise ValueError(f"w_t must be > 0 (got {self.w_t})")
        if not self.w_e >= 0:
            raise ValueError(f"w_e must be >= 0 (got {self.w_e})")
        n = 100.0 / self.soc_bin_pct if self.soc_bin_pct > 0 else 0.0
        if not (0.0 < self.soc_bin_pct <= 100.0 and abs(n - round(n)) < 1e-9):
            raise ValueError(f"soc_bin_pct must divide 100 (got {self.soc_bin_pct})")
        if self.heuristic not in HEURISTICS:
            raise ValueError(f"unknown heuristic {self.heuristic!r}: choose from {', '.join(HEURISTICS)}")

    @property
    def n_levels(self) -> int:
        return int(round(100.0 / self.soc_bin_pct)) + 1


ASTAR_CONFIG = SearchConfig()
OPTIMAL_CONFIG = SearchConfig(w_e=0.0)


@dataclass
class SearchResult:
    """Raw result of :func:`search`.

    Attributes
    ----------
    found : bool            a goal state was settled
    actions : list[int]     edge ids and CHARGE (-1), start to goal (or to the best partial state)
    states : np.ndarray     (K,) int64 state ids along the plan
    soc_pct : np.ndarray    (K,) float64 search SoC at each state, %
    cost : float            search cost of the plan (inf when not found)
    n_expanded : int        states settled
    reason : str            why no plan (empty when found)
    """

    found: bool
    actions: list[int]
    states: np.ndarray
    soc_pct: np.ndarray
    cost: float
    n_expanded: int
    reason: str = ""


def edge_costs(graph: RoadGraph, vehicle: VehicleParams, cfg: SearchConfig) -> np.ndarray:
    """(E,) move cost ``w_t T_ij + w_e E_ij`` (hours)."""
    em = edge_model(graph, vehicle)
    return cfg.w_t * em.time_h + cfg.w_e * em.energy_kwh


#: the backward Dijkstra of ``heuristic="dijkstra"`` stops at this multiple of the start's remaining move
#: cost; farther nodes get that bound as their (still admissible, consistent) heuristic value
H_BOUND_FACTOR = 3.0


def heuristic(graph: RoadGraph, vehicle: VehicleParams, goal: int, cfg: SearchConfig,
              cost: np.ndarray | None = None, start: int = -1) -> np.ndarray:
    """(N,) heuristic per node (cost units); ``inf`` where the goal cannot be reached by road.

    With ``start`` given, the backward Dijkstra stops once every node within
    ``H_BOUND_FACTOR x h(start)`` is settled, and farther nodes get ``H_BOUND_FACTOR x h(start)``:
    ``min(h, B)`` of a consistent ``h`` is consistent and admissible, and short queries on a big graph
    no longer pay for a full-graph Dijkstra. (Unreachability is then only detected for the start.)
    """
    cost = edge_costs(graph, vehicle, cfg) if cost is None else cost
    rev = reversed_graph(graph)
    c = _cache_rev_cost(graph, cost, rev)
    # reachability (and the exact remaining move cost) from one backward Dijkstra
    dist, _, _, _ = kernels.dijkstra_kernel(rev.indptr, rev.indices, c, c, int(goal), np.inf,
                                            np.zeros(graph.n_nodes, np.bool_), -1, int(start),
                                            H_BOUND_FACTOR if start >= 0 else np.inf)
    if start >= 0 and np.isfinite(dist[start]):
        dist = np.minimum(dist, H_BOUND_FACTOR * dist[start])
    if cfg.heuristic == "dijkstra":
        return dist
    if cfg.heuristic == "zero":
        return np.where(np.isfinite(dist), 0.0, np.inf)
    chord = edge_chord_km(graph)
    ok = chord > 1e-9
    rate = float(np.min(cost[ok] / chord[ok])) * (1.0 - 1e-9) if np.any(ok) else 0.0
    d = haversine_km(graph.lat_deg, graph.lon_deg, graph.lat_deg[goal], graph.lon_deg[goal])
    return np.where(np.isfinite(dist), rate * d, np.inf)


def _cache_rev_cost(graph: RoadGraph, cost: np.ndarray, rev) -> np.ndarray:
    """``cost`` permuted to the reversed CSR (memoised for the last cost array)."""
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    hit = c.get("rev_cost")
    if hit is not None and hit[0] is cost:
        return hit[1]
    out = np.ascontiguousarray(cost[rev.fwd_edge])
    c["rev_cost"] = (cost, out)
    return out


_WS_LOCK = threading.Lock()


@contextmanager
def _workspace(graph: RoadGraph, n_states: int):
    """Borrow search arrays of ``n_states`` (g = inf, closed = False) from the graph's pool."""
    pool = graph.__dict__.setdefault("_vega_astar_ws", {})
    with _WS_LOCK:
        free = pool.setdefault(n_states, [])
        ws = free.pop() if free else None
    if ws is None:
        ws = (np.full(n_states, np.inf), np.zeros(n_states), np.full(n_states, -1, np.int32),
              np.full(n_states, -2, np.int32), np.zeros(n_states, np.bool_))
    try:
        yield ws
    finally:
        with _WS_LOCK:
            if len(pool[n_states]) < 2:  # keep at most two per size (threads)
                pool[n_states].append(ws)


def search(graph: RoadGraph, start: int, goal: int, vehicle: VehicleParams | None = None,
           options: PlanOptions = PlanOptions(), cfg: SearchConfig = ASTAR_CONFIG, curve=None) -> SearchResult:
    """Run the (node, SoC-bin) A* from ``start`` to ``goal`` (see module docstring)."""
    vehicle = vehicle or physics.load_vehicle()
    curve = curve or physics.DEFAULT_CHARGING_CURVE
    check_endpoints(graph, start, goal)
    em = edge_model(graph, vehicle)
    cost = _edge_costs_cached(graph, vehicle, cfg)
    h = heuristic(graph, vehicle, goal, cfg, cost, start=int(start))
    n_flags = 2 if options.stop_overhead_min > 0 else 1
    soc0 = float(options.initial_soc_pct)
    if cfg.quantize:
        soc0 = float(np.floor(soc0 / cfg.soc_bin_pct + kernels.SOC_EPS) * cfg.soc_bin_pct)
    if not np.isfinite(h[start]):
        reason = f"the goal (node {goal}) cannot be reached by road from the start (node {start})"
        return SearchResult(False, [], np.array([], np.int64), np.array([]), np.inf, 0, reason)
    lat_rad, lon_rad = _radians(graph)
    with _workspace(graph, graph.n_nodes * cfg.n_levels * n_flags) as ws:
        found, cost_, n_exp, states, socs, edges = kernels.astar_kernel(
            graph.indptr, graph.indices, cost, em.dsoc_pct, graph.is_charger, h, lat_rad, lon_rad,
            int(start), int(goal), soc0, float(options.reserve_pct), float(options.charge_cap_pct),
            physics.CHARGE_STEP_PCT, float(cfg.soc_bin_pct), cfg.n_levels, n_flags,
            cfg.w_t * options.stop_overhead_min / 60.0, cfg.w_t / 60.0, _curve_grid_cached(curve),
            bool(cfg.quantize), *ws)
    actions = [int(e) if e >= 0 else CHARGE for e in edges[1:]]
    reason = ""
    if not found:
        last = int(states[-1]) // (cfg.n_levels * n_flags)
        d_km = float(haversine_km(graph.lat_deg[last], graph.lon_deg[last], graph.lat_deg[goal], graph.lon_deg[goal]))
        reason = (f"no charge-feasible plan: every route runs below the {options.reserve_pct:g}% reserve before "
                  f"the next charger (start SoC {options.initial_soc_pct:g}%, cap {options.charge_cap_pct:g}%, "
                  f"battery {vehicle.battery_kwh:g} kWh); the best attempt ends {d_km:.1f} km from the goal")
    return SearchResult(bool(found), actions, states, socs, float(cost_), int(n_exp), reason)


def _radians(graph: RoadGraph) -> tuple[np.ndarray, np.ndarray]:
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    if "rad" not in c:
        c["rad"] = (np.radians(graph.lat_deg), np.radians(graph.lon_deg))
    return c["rad"]


def _edge_costs_cached(graph: RoadGraph, vehicle: VehicleParams, cfg: SearchConfig) -> np.ndarray:
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    key = ("cost", vehicle, cfg.w_t, cfg.w_e)
    if key not in c:
        for k in [k for k in c if isinstance(k, tuple) and k[0] == "cost"][:-3]:
            c.pop(k)
        c[key] = edge_costs(graph, vehicle, cfg)
    return c[key]


_CURVES: dict = {}


def _curve_grid_cached(curve) -> np.ndarray:
    try:
        if curve not in _CURVES:
            _CURVES[curve] = curve_grid(curve)
        return _CURVES[curve]
    except TypeError:  # unhashable custom curve
        return curve_grid(curve)


def plan_search(graph: RoadGraph, start: int, goal: int, vehicle: VehicleParams | None = None,
                options: PlanOptions = PlanOptions(), cfg: SearchConfig = ASTAR_CONFIG, planner: str = "astar",
                curve=None) -> Trip:
    """:func:`search` + :func:`build_trip`: the Trip of the (node, SoC-bin) search."""
    vehicle = vehicle or physics.load_vehicle()
    with Timer() as t:
        res = search(graph, start, goal, vehicle, options, cfg, curve)
    extra = {"search": asdict(cfg), "search_cost": res.cost, "states_expanded": res.n_expanded}
    return build_trip(graph, planner, vehicle, options, start, goal, res.actions, feasible=res.found,
                      reason=res.reason, planning_s=t.s, curve=curve, extra_options=extra)


@register_planner("astar", "energy-aware A* over (node, 5 % SoC bin), cost w_t T + w_e E (the paper's teacher)")
def plan_astar(graph: RoadGraph, start: int, goal: int, vehicle: VehicleParams | None = None,
               options: PlanOptions = PlanOptions()) -> Trip:
    return plan_search(graph, start, goal, vehicle, options, ASTAR_CONFIG, "astar")


@register_planner("optimal", "time-optimal setting of the same search (w_e = 0): minimum driving + charging time")
def plan_optimal(graph: RoadGraph, start: int, goal: int, vehicle: VehicleParams | None = None,
                 options: PlanOptions = PlanOptions()) -> Trip:
    return plan_search(graph, start, goal, vehicle, options, OPTIMAL_CONFIG, "optimal")


def teacher_actions(graph: RoadGraph, start: int, goal: int, vehicle: VehicleParams | None = None,
                    options: PlanOptions = PlanOptions(), cfg: SearchConfig = ASTAR_CONFIG
                    ) -> list[tuple[int, str, int, float]]:
    """The A* teacher's decisions for behaviour cloning.

    Returns
    -------
    list of ``(node, action, next_node, soc_pct)``: at ``node`` with SoC ``soc_pct`` (%), take ``action``
    (``"move"`` to ``next_node`` or ``"charge"``, then ``next_node == node``). Empty when infeasible.
    """
    vehicle = vehicle or physics.load_vehicle()
    res = search(graph, start, goal, vehicle, options, cfg)
    if not res.found:
        return []
    per_node = cfg.n_levels * (2 if options.stop_overhead_min > 0 else 1)
    out = []
    for k, a in enumerate(res.actions):
        node = int(res.states[k] // per_node)
        nxt = int(res.states[k + 1] // per_node)
        out.append((node, "charge" if a == CHARGE else "move", nxt, float(res.soc_pct[k])))
    return out
