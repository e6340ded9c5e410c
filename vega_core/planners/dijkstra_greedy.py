"""Shortest-time Dijkstra + greedy (reactive) charging: the paper's ``Dijkstra+Greedy`` baseline.

The algorithm, with every choice made explicit
----------------------------------------------
1. One backward Dijkstra on travel time from the goal gives, for every node, the next edge of its
   shortest-time route to the goal and the SoC that route uses to the goal (``rem``).
2. Drive along that route. Before each edge, check whether it would take SoC below the **trigger**
   (``GreedyConfig.trigger_pct``; the paper's rule is a fixed 20 %, which with a reserve of 10-20 % leaves
   no SoC to reach a charger: the default is therefore the reserve plus a margin,
   ``reserve + min(20, (cap - reserve) / 2)``, which is exactly 20 % in the paper's setting, reserve 0
   and cap 80). If so, and the rest of the route cannot be finished
   with at least the arrival minimum with the current SoC (``b - rem >= max(arrive, reserve)``; we do not
   charge when the goal is already in reach), the car **detours**:

   * at a charger node (with SoC below the cap) it charges right there;
   * otherwise a forward Dijkstra on travel time, bounded by the SoC left above the reserve, lists the
     chargers it can reach (their shortest-time path keeps SoC >= reserve; the current node excluded)
     and the car drives to the *nearest* one. "Nearest" is ``GreedyConfig.choose``: ``"detour"``
     (default) = smallest detour time ``t(u, c) + t(c, goal)``, i.e. the reachable charger that costs the
     least extra time on the way to the goal; ``"nearest"`` = smallest driving time ``t(u, c)`` from
     here, which often turns back to a charger just passed (on SF->NY it adds ~500 km; see the bench).
     No reachable charger: it keeps driving while SoC stays >= reserve, and reports infeasible when
     the next edge would cross the reserve.

3. At the charger it charges to the cap (80 %) in 5 % steps (each ``min(cap, b + 5)``), then
   **re-plans**: from the charger the shortest-time route to the goal is again the tree of step 1
   (the goal does not change), so it simply continues from there.
4. A charger where the car has already charged on this trip is not chosen again (prevents
   oscillating between two chargers when one charge cannot reach the next one); at most
   ``max_stops`` stops, then infeasible.

The per-stop overhead is added to the first charge action of each stop (in the Trip re-simulation),
and the reserve is honoured as a hard floor everywhere.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from vega_core.energy import physics
from vega_core.energy.physics import VehicleParams
from vega_core.graph.road_graph import RoadGraph
from vega_core.planners import kernels
from vega_core.planners.registry import register_planner
from vega_core.planners.simulate import (
    CHARGE,
    Timer,
    build_trip,
    check_endpoints,
    edge_model,
    point_text,
    reversed_graph,
    unreachable_reason,
)
from vega_core.planners.trip import PlanOptions, Trip
from vega_core.vehicles.load import load_vehicle


@dataclass(frozen=True)
class GreedyConfig:
    """Settings of the greedy baseline.

    Attributes
    ----------
    trigger_pct : float or None  SoC below which the car detours to a charger, %; ``None`` (default):
                         ``reserve + min(trigger_margin_pct, (cap - reserve) / 2)``; the paper: a fixed 20
    trigger_margin_pct : float  margin above the reserve of the default trigger, % (paper setting: 20)
    choose : str         ``"detour"`` (least extra time to the goal) or ``"nearest"`` (least time from here)
    max_stops : int      give up (infeasible) after this many charging stops
    """

    trigger_pct: float | None = None
    trigger_margin_pct: float = 20.0
    choose: str = "detour"
    max_stops: int = 1000

    def __post_init__(self) -> None:
        if self.choose not in ("detour", "nearest"):
            raise ValueError(f"GreedyConfig.choose must be 'detour' or 'nearest' (got {self.choose!r})")
        if self.trigger_pct is not None and not 0.0 <= self.trigger_pct <= 100.0:
            raise ValueError(f"trigger {self.trigger_pct}% is outside 0-100 %")
        if not 0.0 <= self.trigger_margin_pct <= 100.0:
            raise ValueError(f"trigger margin {self.trigger_margin_pct}% is outside 0-100 %")

    def trigger_for(self, options: PlanOptions) -> float:
        """The trigger SoC (%) under ``options``."""
        if self.trigger_pct is not None:
            return float(self.trigger_pct)
        r, cap = options.reserve_pct, options.charge_cap_pct
        return float(r + min(self.trigger_margin_pct, (cap - r) / 2.0))


GREEDY_CONFIG = GreedyConfig()
#: the paper's literal rule: detour below a fixed 20 % whatever the reserve
PAPER_GREEDY_CONFIG = GreedyConfig(trigger_pct=20.0)


def greedy_actions(graph: RoadGraph, start: int, goal: int, vehicle: VehicleParams,
                   options: PlanOptions, cfg: GreedyConfig = GREEDY_CONFIG) -> tuple[list[int], bool, str]:
    """The greedy baseline's action list (edge ids and CHARGE), feasibility and reason."""
    check_endpoints(graph, start, goal)
    em = edge_model(graph, vehicle)
    rev = reversed_graph(graph)
    no_target = np.zeros(graph.n_nodes, np.bool_)
    dist, rem, pedge_rev, _ = kernels.dijkstra_kernel(rev.indptr, rev.indices, em.time_h[rev.fwd_edge],
                                                      em.dsoc_pct[rev.fwd_edge], int(goal), np.inf,
                                                      no_target, -1)
    if not np.isfinite(dist[start]):
        return [], False, unreachable_reason(graph, start, goal)
    next_edge = np.where(pedge_rev >= 0, rev.fwd_edge[np.maximum(pedge_rev, 0)], -1)
    reserve, cap = options.reserve_pct, options.charge_cap_pct
    trigger = cfg.trigger_for(options)
    floor_goal = options.arrive_floor_pct  # the goal is in reach when b - rem >= this
    is_ch = graph.is_charger
    used = np.zeros(graph.n_nodes, np.bool_)  # chargers already used on this trip
    actions: list[int] = []
    u, b, stops = int(start), float(options.initial_soc_pct), 0
    max_moves = 50 * graph.n_nodes
    while u != goal:
        if len(actions) > max_moves:
            return actions, False, "the greedy baseline did not reach the goal (loop guard)"
        e = int(next_edge[u])
        nb = float(physics.soc_after_edge_pct(b, em.dsoc_pct[e]))
        if nb < trigger and b - rem[u] < floor_goal:
            if is_ch[u] and not used[u] and b < cap - 1e-9:
                stops += 1
                if stops > cfg.max_stops:
                    return actions, False, f"more than {cfg.max_stops} charging stops"
                used[u] = True
                while b < cap - 1e-9:
                    actions.append(CHARGE)
                    b = physics.charge_step(b, cap)
                continue
            target = is_ch & ~used
            if cfg.choose == "nearest":
                dfw, _, pe, found = kernels.dijkstra_kernel(graph.indptr, graph.indices, em.time_h,
                                                            em.dsoc_pct, u, b - reserve, target, u, -1, np.inf)
            else:
                dfw, _, pe, _ = kernels.dijkstra_kernel(graph.indptr, graph.indices, em.time_h, em.dsoc_pct,
                                                        u, b - reserve, no_target, -1, -1, np.inf)
                target[u] = False
                cand = np.flatnonzero(target & np.isfinite(dfw))
                found = int(cand[np.argmin(dfw[cand] + dist[cand])]) if cand.size else -1
            if found >= 0:
                path = []
                v = found
                while v != u:
                    path.append(int(pe[v]))
                    v = int(graph.edge_source[pe[v]])
                for pe_e in reversed(path):
                    actions.append(pe_e)
                    b = float(physics.soc_after_edge_pct(b, em.dsoc_pct[pe_e]))
                u = int(found)
                continue
            # no charger in reach: keep driving while the reserve holds
        if nb < reserve or b - em.peak_pct[e] < reserve:
            nb = min(nb, b - em.peak_pct[e])
            return actions, False, (f"the greedy charging rule runs out of charge {point_text(graph, u)}: "
                                    f"SoC would drop to {nb:.1f} % (below the {reserve:g} % reserve) with no unused "
                                    f"charger in reach; the 'optimal' planner finds a plan where one exists, or "
                                    f"start with more charge or a lower reserve")
        actions.append(e)
        b = nb
        u = int(graph.indices[e])
    return actions, True, ""


@register_planner("dijkstra", "shortest-time Dijkstra + greedy charging (detour below reserve + 20 %, charge to cap)")
def plan_dijkstra_greedy(graph: RoadGraph, start: int, goal: int, vehicle: VehicleParams | None = None,
                         options: PlanOptions = PlanOptions(), cfg: GreedyConfig = GREEDY_CONFIG) -> Trip:
    vehicle = vehicle or load_vehicle()
    with Timer() as t:
        actions, ok, reason = greedy_actions(graph, start, goal, vehicle, options, cfg)
    return build_trip(graph, "dijkstra", vehicle, options, start, goal, actions, feasible=ok, reason=reason,
                      planning_s=t.s, extra_options={"greedy": {**asdict(cfg), "trigger_used_pct": cfg.trigger_for(options)}})
