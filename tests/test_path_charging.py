"""The fastest stops on a fixed road path (``vega_core.planners.path_charging``), the stop repair of ``vega``, and
the chain-contracted time-to-goal search (``vega_core.graph.chains``), on synthetic and real graphs."""

from __future__ import annotations

import numpy as np
import pytest

from vega_core.energy.physics import load_vehicle
from vega_core.graph.chains import Chains
from vega_core.planners.kernels import dijkstra_kernel
from vega_core.planners.path_charging import (
    best_charging,
    fastest_path,
    repair,
    road_edges,
    stop_nodes,
)
from vega_core.planners.registry import get_planner
from vega_core.planners.simulate import CHARGE, ChargeTo, build_trip, conditions, reversed_graph
from vega_core.planners.synthetic import from_edges, random_graph
from vega_core.planners.trip import PlanOptions


def line_graph(n: int = 12, km: float = 80.0, charger_kw=(250.0, 50.0, 150.0, 120.0, 250.0)):
    """A road of ``n`` nodes ``km`` apart (both directions), chargers of mixed power on every other node: the
    only sensible path from one end to the other is the road itself."""
    lon = np.arange(n) * km / 85.0  # ~85 km per degree of longitude at 40 N
    lat = np.full(n, 40.0)
    src = np.concatenate([np.arange(n - 1), np.arange(1, n)])
    dst = np.concatenate([np.arange(1, n), np.arange(n - 1)])
    chargers = np.arange(1, n - 1, 2)
    kw = np.resize(np.asarray(charger_kw, np.float32), chargers.size)
    return from_edges("synthetic", lat, lon, src, dst, np.full(src.size, km), np.full(src.size, 110.0), chargers,
                      charger_kw=kw)


@pytest.mark.parametrize("overhead", [0.0, 5.0])
def test_best_charging_on_the_only_path_matches_the_exact_optimum(overhead):
    g = line_graph()
    car = load_vehicle(None)
    opts = PlanOptions(initial_soc_pct=60.0, stop_overhead_min=overhead, terrain=False)
    g2, car2 = conditions(g, car, opts)
    path = fastest_path(g2, g2.length_km / g2.speed_kmh, 0, g2.n_nodes - 1)
    assert path is not None and len(path) == g2.n_nodes - 1
    actions, stop_min = best_charging(g2, car2, opts, 0, path)
    trip = build_trip(g2, "schedule", car2, opts, 0, g2.n_nodes - 1, actions)
    assert trip.feasible, trip.reason
    best = get_planner("optimal").fn(g2, 0, g2.n_nodes - 1, car2, opts)
    assert best.feasible
    m, mo = trip.metrics(), best.metrics()
    # the sweep's departures are 0.25 % apart; the exact search's are continuous
    assert mo["total_h"] - 1e-6 <= m["total_h"] <= mo["total_h"] * 1.003
    assert abs(m["charging_h"] * 60.0 - stop_min) < 0.05  # the sweep's minutes are the simulator's
    assert m["min_soc_pct"] >= opts.reserve_pct - 1e-6 and m["arrival_soc_pct"] >= opts.arrive_floor_pct - 1e-6


def test_best_charging_reports_no_schedule_and_a_broken_path():
    g = line_graph(charger_kw=(250.0,))
    car = load_vehicle(None)
    far = PlanOptions(initial_soc_pct=30.0, terrain=False)
    g2, car2 = conditions(g, car, far)
    path = fastest_path(g2, g2.length_km / g2.speed_kmh, 0, g2.n_nodes - 1)
    # 80 km at 30 % with a 10 % reserve reaches the first charger; with no charger on the path it cannot
    bare = from_edges("synthetic", g2.lat_deg, g2.lon_deg, g2.edge_source, g2.indices, g2.length_km, g2.speed_kmh, [])
    assert best_charging(bare, car2, far, 0, path) is None
    assert best_charging(g2, car2, far, 0, path) is not None
    with pytest.raises(ValueError, match="not connected"):
        best_charging(g2, car2, far, 0, path[1:])


def test_fastest_path_equals_dijkstra_on_random_graphs():
    for seed in range(5):
        g = random_graph(60, seed=seed)
        w = g.length_km / g.speed_kmh
        for s, t in ((0, 59), (5, 17), (33, 2)):
            p = fastest_path(g, w, s, t)
            dist, _, _, _ = dijkstra_kernel(g.indptr, g.indices, w, w, s, np.inf, np.zeros(g.n_nodes, np.bool_), -1,
                                            -1, np.inf)
            assert p is not None
            assert np.isclose(float(w[p].sum()), dist[t], rtol=1e-12)
            assert int(g.edge_source[p[0]]) == s and int(g.indices[p[-1]]) == t
    assert fastest_path(g, w, 4, 4) == []


def test_stop_nodes_and_road_edges_of_actions_with_station_legs(graph_fr):
    """A stop at a site is ``P -> site``, charging, ``site -> P``: the road path drops the legs, and the stop is
    placed at ``P``."""
    g = graph_fr
    site = int(np.flatnonzero(g.is_site_node)[0])
    into = [e for e in range(g.n_edges) if int(g.indices[e]) == site]
    p = int(g.edge_source[into[0]])
    back = [e for e in range(g.indptr[site], g.indptr[site + 1]) if int(g.indices[e]) == p]
    out = int(g.indptr[p]) if int(g.indices[g.indptr[p]]) != site else int(g.indptr[p]) + 1
    actions = [into[0], CHARGE, ChargeTo(70.0), back[0], out]
    assert road_edges(g, actions) == [out]
    assert stop_nodes(g, p, actions) == [p]


@pytest.fixture(scope="module")
def fr_trips(graph_fr):
    car = load_vehicle(None)
    opts = PlanOptions()
    g, car = conditions(graph_fr, car, opts)
    rng = np.random.default_rng(3)
    road = np.flatnonzero(~g.is_site_node)
    pairs = []
    while len(pairs) < 4:
        s, t = (int(x) for x in rng.choice(road, 2, replace=False))
        from vega_core.geo import haversine_km

        if 500.0 < float(haversine_km(g.lat_deg[s], g.lon_deg[s], g.lat_deg[t], g.lon_deg[t])) < 900.0:
            pairs.append((s, t))
    return g, car, opts, pairs


def test_vega_schedule_is_never_slower_than_the_policys_own_stops(fr_trips):
    g, car, opts, pairs = fr_trips
    for s, t in pairs:
        own = get_planner("vega-norepair").fn(g, s, t, car, opts)
        fixed = get_planner("vega").fn(g, s, t, car, opts)
        assert fixed.feasible or not own.feasible
        if own.feasible:
            assert fixed.metrics()["total_h"] <= own.metrics()["total_h"] + 1e-9
        assert fixed.options["stops_from"] in ("schedule", "policy")
        assert fixed.options["policy_outcome"] in ("arrived", "depleted", "stopped")
        if fixed.options["stops_from"] == "schedule":
            m = fixed.metrics()
            assert m["min_soc_pct"] >= opts.reserve_pct - 1e-6 and m["arrival_soc_pct"] >= opts.arrive_floor_pct - 1e-6


def test_repair_completes_a_path_that_stops_short_of_the_goal(fr_trips):
    """A roll-out that ends early (depleted, or out of decisions) is completed by the fastest roads to the goal
    and scheduled: the plan arrives where a schedule exists."""
    g, car, opts, pairs = fr_trips
    s, t = pairs[0]
    w = g.length_km / g.speed_kmh
    path = fastest_path(g, w, s, t)
    half = path[: len(path) // 3]
    fixed = repair(g, car, opts, s, t, half)
    assert fixed is not None
    trip = build_trip(g, "repair", car, opts, s, t, fixed[0])
    assert trip.feasible, trip.reason
    assert abs(trip.metrics()["total_h"] * 60.0 - fixed[1]) < 0.1


def test_chains_time_to_equals_the_full_backward_search(graph_fr, graph_jp):
    rng = np.random.default_rng(0)
    for g in (graph_fr, graph_jp):
        w = g.length_km / g.speed_kmh
        ch = Chains.build(g.indptr, g.indices, w)
        assert 0 < ch.n_core < g.n_nodes
        rev = reversed_graph(g)
        no = np.zeros(g.n_nodes, np.bool_)
        for _ in range(6):
            goal, start = (int(x) for x in rng.integers(g.n_nodes, size=2))
            for stop, factor in ((-1, np.inf), (start, 3.0), (start, 1.1)):
                want, _, _, _ = dijkstra_kernel(rev.indptr, rev.indices, w[rev.fwd_edge], w[rev.fwd_edge], goal,
                                                np.inf, no, -1, stop, factor)
                got = ch.time_to(goal, stop, factor)
                fin = np.isfinite(want)
                assert np.array_equal(fin, np.isfinite(got))
                np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12, atol=1e-12)


def test_chains_on_one_way_roads_loops_and_isolated_cycles():
    """Chains with one direction only, a chain that leaves and re-enters one core node, and a cycle of degree-2
    nodes with no core node at all (it becomes core)."""
    # core 0 (hub) with a loop chain 0-1-2-0, a two-way chain 0-3-4-5 (5 is a dead-end core node of degree 1),
    # a one-way chain 0 -> 6 -> 7 -> 8 -> 0 (through core 8's extra spur 8-9), and an isolated cycle 10-11-12
    e = [(0, 1), (1, 2), (2, 0), (1, 0), (2, 1), (0, 2),
         (0, 3), (3, 0), (3, 4), (4, 3), (4, 5), (5, 4),
         (0, 6), (6, 7), (7, 8), (8, 0), (8, 9), (9, 8),
         (10, 11), (11, 12), (12, 10)]
    src, dst = np.array(e).T
    n = 13
    rng = np.random.default_rng(1)
    g = from_edges("synthetic", np.linspace(40, 41, n), np.linspace(0, 1, n), src, dst,
                   rng.uniform(5, 50, src.size), rng.uniform(50, 120, src.size), [])
    w = g.length_km / g.speed_kmh
    ch = Chains.build(g.indptr, g.indices, w)
    rev = reversed_graph(g)
    no = np.zeros(n, np.bool_)
    for goal in range(n):
        want, _, _, _ = dijkstra_kernel(rev.indptr, rev.indices, w[rev.fwd_edge], w[rev.fwd_edge], goal, np.inf, no,
                                        -1, -1, np.inf)
        got = ch.time_to(goal)
        assert np.array_equal(np.isfinite(want), np.isfinite(got)), goal
        fin = np.isfinite(want)
        np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12, atol=1e-12)
