"""The exact continuous-SoC search (``method="labels"``, the default of ``astar`` and ``optimal``).

* tiny synthetic graphs: against an independent pure-Python Pareto search whose stops charge to any SoC on
  a 0.2 % grid (or the cap): the label search is never worse, and never better by more than the grid can
  explain;
* a real cut-out of the French graph (Lyon): never worse than the binned 5 % search, nor than the exact
  optimum of the 5 % step problem (a restriction of this one); the Trip re-simulation costs what the search
  says;
* two charger classes of different power: the stop goes to the faster site (the cost depends on the site);
* the reserve and arrival floors hold, infeasible cases explain themselves, the memory bound stops cleanly;
* a small seeded fuzz on the French graph with random SoC / reserve / cap / overhead: ``optimal`` is never
  beaten by ``astar``, ``dijkstra`` or ``vega`` by more than 0.1 %, never infeasible where they arrive.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import replace

import numpy as np
import pytest

from vega_core.energy import physics
from vega_core.planners import astar
from vega_core.planners.astar import SearchConfig, edge_costs, search
from vega_core.planners.simulate import ChargeTo, build_trip, edge_model
from vega_core.planners.synthetic import cutout, from_edges, random_graph
from vega_core.planners.trip import PlanOptions
from vega_core.vehicles.load import load_vehicle

CURVE = physics.DEFAULT_CHARGING_CURVE
OPT = SearchConfig(w_e=0.0)
GRID = 0.2  # % target grid of the reference


def reference_optimum(g, car, start, goal, options, cfg, grid=GRID):
    """Pareto (cost, SoC) label search of the continuous problem with stop targets on a ``grid`` % lattice
    plus the cap (an upper bound on the true optimum, within ~``grid`` % of charging per stop)."""
    em = edge_model(g, car)
    cost = edge_costs(g, car, cfg)
    ovh = cfg.w_t * options.stop_overhead_min / 60.0
    cap, res = options.charge_cap_pct, options.reserve_pct
    front: dict[int, list[tuple[float, float]]] = {}
    heap = [(0.0, -options.initial_soc_pct, start, False)]
    while heap:
        gc, nb, i, charged = heapq.heappop(heap)
        b = -nb
        if any(c <= gc + 1e-15 and s >= b - 1e-12 for c, s in front.get(i, [])):
            continue
        front.setdefault(i, []).append((gc, b))
        if i == goal:
            return gc
        for e in range(g.indptr[i], g.indptr[i + 1]):
            if b - em.peak_pct[e] < res:  # the deepest point inside the edge (terrain: a crest)
                continue
            b2 = min(100.0, b - em.dsoc_pct[e])  # a descent refills, never beyond a full battery
            j = int(g.indices[e])
            floor_ = max(res, options.reserve_pct) if j != goal else max(res, getattr(options, "arrive_pct", res))
            if b2 >= floor_:
                heapq.heappush(heap, (gc + float(cost[e]), -b2, j, False))
        if g.is_charger[i] and b < cap - 1e-9 and not charged:
            targets = np.r_[np.arange(math.floor(b / grid) + 1, math.floor(cap / grid) + 1) * grid, cap]
            for t in np.unique(targets[(targets > b + 1e-9) & (targets <= cap + 1e-12)]):
                c = ovh + cfg.w_t / 60.0 * float(CURVE.charge_time_min(b, t))
                heapq.heappush(heap, (gc + c, -float(t), i, True))
    return math.inf


def check_against_reference(g, car, goal, options) -> int | None:
    """The exact search from node 0 to ``goal`` against :func:`reference_optimum`: both infeasible (None), or
    found, never worse than the 0.2 % lattice (up to the pruning bound), never better than the lattice can
    explain (~0.2 % of charging per stop, <= 1.2 min per %), and re-simulated to the same cost within the
    floors and the 100 % cap. Returns the plan's number of stops."""
    res = search(g, 0, goal, car, options, OPT)
    ref = reference_optimum(g, car, 0, goal, options, OPT)
    if math.isinf(ref):
        assert not res.found and res.reason
        return None
    assert res.found, res.reason
    stops = sum(isinstance(a, ChargeTo) for a in res.actions)
    assert res.cost <= ref + OPT.dom_abs_h * len(res.states) + 1e-9
    assert res.cost >= ref - (stops + 1) * GRID * 1.2 / 60.0 - 1e-9
    trip = build_trip(g, "optimal", car, options, 0, goal, res.actions)
    assert trip.feasible, trip.reason
    assert trip.metrics()["total_h"] == pytest.approx(res.cost, rel=1e-6, abs=1e-7)
    assert trip.metrics()["min_soc_pct"] >= options.reserve_pct
    assert max(st.soc_pct for st in trip.steps) <= 100.0
    return stops


def test_label_search_matches_reference_on_tiny_graphs():
    n = n_stop = 0
    for seed in range(30):
        g = random_graph(12, seed=seed, n_chargers=4, span_deg=1.5)
        rng = np.random.default_rng(seed)
        d = (g.lat_deg - g.lat_deg[0]) ** 2 + (g.lon_deg - g.lon_deg[0]) ** 2
        goal = int(np.argmax(d))
        car = load_vehicle().with_(battery_kwh=float(rng.uniform(12, 40)))
        reserve = float(rng.choice([0.0, 7.5]))
        options = PlanOptions.paper(initial_soc_pct=float(rng.uniform(reserve + 5, 80)), reserve_pct=reserve,
                              charge_cap_pct=float(rng.uniform(reserve + 20, 95)),
                              stop_overhead_min=float(rng.choice([0.0, 4.0])))
        stops = check_against_reference(g, car, goal, options)
        if stops is None:
            continue
        n += 1
        n_stop += stops > 0
    assert n >= 10 and n_stop >= 6, (n, n_stop)


@pytest.fixture(scope="module")
def lyon(graph_fr):
    sub, _ = cutout(graph_fr, 45.76, 4.84, 100.0)
    return sub


def test_label_search_never_worse_than_binned_on_real_cutout(lyon):
    from test_planners_exact import exhaustive_optimum, pairs

    car = load_vehicle().with_(battery_kwh=20.0)
    n_better = 0
    for options in (PlanOptions.paper(), PlanOptions.paper(reserve_pct=10.0, stop_overhead_min=5.0, charge_cap_pct=60.0)):
        for w_e in (0.0, 0.012):
            cfg = SearchConfig(w_e=w_e)
            for a, b in pairs(lyon, n=4, seed=2):
                res = search(lyon, a, b, car, options, cfg)
                binned = search(lyon, a, b, car, options, SearchConfig(w_e=w_e, method="binned"))
                if binned.found:
                    assert res.found and res.cost <= binned.cost + 1e-9
                    n_better += res.cost < binned.cost - 1e-6
                    step_opt = exhaustive_optimum(lyon, car, a, b, options, SearchConfig(w_e=w_e, method="binned"),
                                                  binned.cost * (1 + 1e-9) + 1e-12, max_labels=20_000)
                    if step_opt is not None:
                        assert res.cost <= step_opt + 1e-9
                if res.found:
                    trip = build_trip(lyon, "astar", car, options, a, b, res.actions)
                    assert trip.feasible, trip.reason
                    m = trip.metrics()
                    assert res.cost == pytest.approx(cfg.w_t * m["total_h"] + cfg.w_e * m["energy_kwh"], rel=1e-6)
                    assert m["min_soc_pct"] >= options.reserve_pct
    assert n_better >= 2  # continuous charging really finds better plans than 5 % steps


def _line(n_mid: int = 3):
    """start - c1 - ... - goal on a straight line, ~40 km per edge, both ways; chargers at 1..n_mid."""
    from vega_core.geo import haversine_km

    k = n_mid + 2
    lat = np.full(k, 45.0)
    lon = 2.0 + np.arange(k) * 0.5
    src = np.r_[np.arange(k - 1), np.arange(1, k)]
    dst = np.r_[np.arange(1, k), np.arange(k - 1)]
    length = haversine_km(lat[src], lon[src], lat[dst], lon[dst])
    return from_edges("line", lat, lon, src, dst, length, np.full(src.size, 110.0), list(range(1, k - 1)))


def _two_sites(slow_first: bool, kw_fast: float = 250.0, kw_slow: float = 72.0):
    """start - A (300 km) - B (310 km) - goal (450 km), both ways, 110 km/h; chargers A and B: one 72 kW
    site and one 250 kW site (``slow_first``: A is the slow one). A 75 kWh Model 3 must stop once."""
    from vega_core.geo import haversine_km

    km = np.array([0.0, 300.0, 310.0, 450.0])
    lat = np.full(4, 45.0)
    lon = 2.0 + km / (111.195 * np.cos(np.radians(45.0)))
    src = np.r_[0, 1, 2, 1, 2, 3]
    dst = np.r_[1, 2, 3, 0, 1, 2]
    length = haversine_km(lat[src], lon[src], lat[dst], lon[dst])
    kw = [kw_slow, kw_fast] if slow_first else [kw_fast, kw_slow]
    return from_edges("two-sites", lat, lon, src, dst, length, np.full(6, 110.0), [1, 2],
                      ["A", "B"], charger_kw=kw)


def test_stop_goes_to_the_faster_site():
    """Two sites on the way, 72 kW and 250 kW, 10 km apart: with site power the exact search charges at the
    fast one whichever comes first, the trip records its power, and the cost depends on the site."""
    car = load_vehicle()
    options = PlanOptions(initial_soc_pct=80.0, reserve_pct=5.0, arrive_pct=5.0, stop_overhead_min=2.0)
    for slow_first in (True, False):
        g = _two_sites(slow_first)
        slow_node = 1 if slow_first else 2
        res = search(g, 0, 3, car, options, OPT)
        assert res.found
        where, node = [], 0
        for a in res.actions:
            if isinstance(a, ChargeTo):
                where.append(node)
            else:
                node = int(g.indices[a])
        assert where and slow_node not in where, (slow_first, where)
        trip = build_trip(g, "optimal", car, options, 0, 3, res.actions)
        assert trip.feasible and [c["site_kw"] for c in trip.charges()] == [250.0]
        assert trip.metrics()["total_h"] == pytest.approx(res.cost, abs=1e-6)
        # the paper's setting (one curve for every site) does not see the difference
        paper = search(g, 0, 3, car, replace(options, site_power=False), OPT)
        assert paper.found and paper.cost <= res.cost + 1e-9
    # both sites slow: dearer than one fast site; and the exact search equals a brute-force scan
    slow = _two_sites(True, kw_fast=72.0)
    both_slow = search(slow, 0, 3, car, options, OPT)
    assert both_slow.found and both_slow.cost > res.cost + 1e-3
    for g in (_two_sites(True), slow):
        best = _brute_one_stop(g, car, options)
        got = search(g, 0, 3, car, options, OPT).cost
        assert got <= best + 1e-6 and got >= best - 1e-3, (got, best)


def _brute_one_stop(g, car, options) -> float:
    """Least total time over every single stop at A or B, departure SoC scanned every 0.01 %."""
    from vega_core.planners.simulate import charging_table

    em = edge_model(g, car)
    tab = charging_table(g, car, options)
    e = {(int(g.edge_source[k]), int(g.indices[k])): k for k in range(g.n_edges)}
    path = [e[(0, 1)], e[(1, 2)], e[(2, 3)]]
    t_drive = float(sum(em.time_h[k] for k in path))
    best = np.inf
    for stop_at, used_before in ((1, em.dsoc_pct[path[0]]), (2, em.dsoc_pct[path[0]] + em.dsoc_pct[path[1]])):
        arrive = options.initial_soc_pct - used_before
        rest = float(sum(em.dsoc_pct[k] for k in path)) - used_before
        need = options.arrive_floor_pct + rest
        for x in np.arange(max(need, arrive), options.charge_cap_pct + 1e-9, 0.01):
            t = t_drive + (options.stop_overhead_min + tab.charge_time_min(stop_at, arrive, x)) / 60.0
            best = min(best, t)
    return best


def test_charges_just_enough_for_the_goal():
    """One charger, then the goal: the stop departs with exactly what the rest needs (no 5 % rounding)."""
    g = _line(1)  # 0 - 1(charger) - 2
    car = load_vehicle().with_(battery_kwh=20.0)
    em = edge_model(g, car)
    e01 = int(np.flatnonzero((g.edge_source == 0) & (g.indices == 1))[0])
    e12 = int(np.flatnonzero((g.edge_source == 1) & (g.indices == 2))[0])
    soc0 = float(em.dsoc_pct[e01]) + 3.0
    options = PlanOptions.paper(initial_soc_pct=soc0, reserve_pct=3.0)
    res = search(g, 0, 2, car, options, OPT)
    assert res.found
    stop = [a for a in res.actions if isinstance(a, ChargeTo)]
    assert len(stop) == 1
    assert stop[0].soc_pct == pytest.approx(3.0 + float(em.dsoc_pct[e12]), abs=1e-6)
    trip = build_trip(g, "optimal", car, options, 0, 2, res.actions)
    assert trip.feasible and trip.metrics()["min_soc_pct"] >= 3.0
    assert trip.steps[-1].soc_pct == pytest.approx(3.0, abs=1e-6)


def test_infeasible_and_label_limit_explain_themselves(graph_fr):
    g = _line(1)
    car = load_vehicle().with_(battery_kwh=5.0)  # 40 km legs need more than a full battery
    res = search(g, 0, 2, car, PlanOptions.paper(), OPT)
    assert not res.found and "no charge-feasible plan" in res.reason
    from vega_core.planners.api import resolve

    a, _ = resolve(graph_fr, "50.63,3.06")  # Lille -> Nice: the longest French trips need > 1,000 labels
    b, _ = resolve(graph_fr, "43.70,7.27")
    options = PlanOptions.paper(reserve_pct=10.0, stop_overhead_min=5.0)
    full = search(graph_fr, a, b, None, options, OPT)
    assert full.found and full.exact and full.n_labels > 1000
    # the memory bound: a clear warning and the binned search's plan, flagged as not exact
    with pytest.warns(RuntimeWarning, match="memory bound"):
        res2 = search(graph_fr, a, b, None, options, SearchConfig(w_e=0.0, max_labels=1000))
    assert not res2.exact and res2.found and res2.cost >= full.cost - 1e-9


@pytest.mark.parametrize("bad", [dict(dom_abs_h=float("nan")), dict(cand_step_pct=0.0), dict(method="grid"),
                                 dict(max_labels=10), dict(soc_bin_pct=0.0001)])
def test_search_config_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        SearchConfig(**bad)


def test_binned_workspace_is_bounded(graph_fr, monkeypatch):
    """``--soc-bin 0.0001`` used to allocate 54 GiB: bins are bounded, and so is the workspace."""
    monkeypatch.setattr(astar, "MAX_BINNED_WORKSPACE_BYTES", 1024)
    with pytest.raises(ValueError, match="coarser --soc-bin"):
        search(graph_fr, 0, 1, None, PlanOptions.paper(), SearchConfig(method="binned"))


def test_seeded_fuzz_on_france(graph_fr):
    """The issue's fuzz, small: 40 random French pairs, random SoC / reserve / cap / overhead."""
    from vega_core.planners.fuzz import random_cases, run_case

    rows = [run_case(graph_fr, c, ["optimal", "astar", "dijkstra", "vega"])
            for c in random_cases(graph_fr, 40, seed=16, min_km=100, max_km=900)]
    bad = [v for r in rows for v in r.violations]
    assert not bad, bad
    assert sum(r.results["optimal"]["feasible"] for r in rows) >= 20
