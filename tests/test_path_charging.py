"""The fastest stops on a fixed road path (``vega_core.planners.fastest_stops``), the road-path searches
(``road_paths``), the corridors (``corridors``, ``station_graph``), the stop repair of ``vega`` (``repair``), and
the chain-contracted time-to-goal search (``vega_core.graph.chains``), on synthetic and real graphs."""

from __future__ import annotations

import numpy as np
import pytest

from vega_core.geo import haversine_km
from vega_core.graph.chains import Chains
from vega_core.planners import station_graph
from vega_core.planners.corridors import DETOUR_KM, charger_hops, detour_options, fastest_corridor
from vega_core.planners.fastest_stops import _site_options, best_charging, road_edges
from vega_core.planners.kernels import dijkstra_kernel
from vega_core.planners.registry import get_planner
from vega_core.planners.repair import _Repair, repair, stop_nodes
from vega_core.planners.road_paths import _budget_path, _reach, _Workspace, fastest_path, rescue_path
from vega_core.planners.simulate import CHARGE, ChargeTo, build_trip, conditions, edge_model, reversed_graph
from vega_core.planners.station_graph import station_corridor
from vega_core.planners.synthetic import from_edges, random_graph
from vega_core.planners.trip import PlanOptions
from vega_core.vehicles.load import load_vehicle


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
        assert fixed.options["corridor"] in ("policy", "rescue", "fastest", "walk", "hops", "stations")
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


def _simple_paths(g, s, t, limit=20000):
    """Every simple path ``s -> t`` of a small graph (edge lists), depth first."""
    out, stack = [], [(s, [], {s})]
    while stack and len(out) < limit:
        v, path, seen = stack.pop()
        if v == t:
            out.append(path)
            continue
        for e in range(int(g.indptr[v]), int(g.indptr[v + 1])):
            y = int(g.indices[e])
            if y not in seen:
                stack.append((y, path + [e], seen | {y}))
    return out


def test_budget_path_is_the_fastest_drivable_path_by_enumeration():
    """The (hours, SoC) label search of the eco move equals brute force over every simple path, on random graphs
    where the fastest roads need more charge than the car has (faster roads use more energy)."""
    car = load_vehicle(None)
    opts = PlanOptions(terrain=False)
    checked = 0
    for seed in range(16):
        g, car2 = conditions(random_graph(11, seed=seed, span_deg=3.0), car, opts)
        em = edge_model(g, car2)
        work = _Workspace.of(g)
        scale = float(np.min(em.time_h / np.maximum(1e-9, haversine_km(
            g.lat_deg[g.edge_source], g.lon_deg[g.edge_source], g.lat_deg[g.indices], g.lon_deg[g.indices]))))
        s, t = 0, g.n_nodes - 1
        paths = _simple_paths(g, s, t)
        used = np.array([float(em.dsoc_pct[p].sum()) for p in paths])
        hours = np.array([float(em.time_h[p].sum()) for p in paths])
        fastest = int(np.argmin(hours))
        if used.min() >= used[fastest] - 1e-6:
            continue  # the fastest path is also the most frugal: no trade-off to test
        soc0 = 10.0 + 0.5 * (used.min() + used[fastest])  # between the most frugal path's need and the fastest's
        ok = np.array([_reach(np.asarray(p, np.int64), em.dsoc_pct, em.peak_pct, soc0, 10.0)[0] == len(p)
                       for p in paths])
        want = hours[ok].min()
        got = _budget_path(g.indptr, g.indices, em.time_h, em.dsoc_pct, em.peak_pct, work.lat_rad, work.lon_rad,
                           scale, s, t, soc0, 10.0, 10.0, 1e9, 0.0, 10**6)
        assert got[0] >= 0
        assert np.isclose(float(em.time_h[got].sum()), want, rtol=1e-12)
        assert _reach(got, em.dsoc_pct, em.peak_pct, soc0, 10.0)[0] == got.size
        # a budget below the optimum leaves nothing; the label bound gives up cleanly
        none = _budget_path(g.indptr, g.indices, em.time_h, em.dsoc_pct, em.peak_pct, work.lat_rad, work.lon_rad,
                            scale, s, t, soc0, 10.0, 10.0, want - 1e-9, 0.0, 10**6)
        assert none.size == 1 and none[0] == -1
        checked += 1
    assert checked >= 3


def test_eco_roads_on_a_real_graph_keep_the_charge_and_the_budget(fr_trips):
    g, car, opts, pairs = fr_trips
    s, t = pairs[1]
    rep = _Repair(g, car, opts, s, t)
    fast = rep.fastest(s, t)
    assert rep.eco(s, t, 100.0, 10.0, 1e3) == fast or not rep.drivable(fast, 100.0, 10.0)
    need = float(np.asarray(rep.em.dsoc_pct)[fast].sum())
    soc = 10.0 + 0.97 * need  # just short of what the fastest roads take
    seg = rep.eco(s, t, soc, 10.0, 2.0 * rep.driving_h(fast))
    assert not rep.drivable(fast, soc, 10.0)
    if seg is not None:
        assert rep.drivable(seg, soc, 10.0)
        assert rep.driving_h(seg) >= rep.driving_h(fast) - 1e-12
        assert int(g.edge_source[seg[0]]) == s and int(g.indices[seg[-1]]) == t


def test_detour_options_reach_chargers_off_the_path_and_never_slow_the_schedule(fr_trips):
    g, car, opts, pairs = fr_trips
    em = edge_model(g, car)
    for s, t in pairs[:2]:
        path = fastest_path(g, em.time_h, s, t)
        nodes = [s] + [int(g.indices[e]) for e in path]
        det = detour_options(g, car, s, path)
        assert det
        for pos, out, _row, back in det:
            a, h = nodes[pos], int(g.indices[out[-1]])
            assert int(g.edge_source[out[0]]) == a and int(g.edge_source[back[0]]) == h
            assert int(g.indices[back[-1]]) == a and h not in nodes[:-1]
            assert float(haversine_km(g.lat_deg[a], g.lon_deg[a], g.lat_deg[h], g.lon_deg[h])) <= DETOUR_KM + 1e-9
        plain = best_charging(g, car, opts, s, path)
        wide = best_charging(g, car, opts, s, path, detours=det)
        assert wide is not None
        if plain is not None:
            assert wide[1] <= plain[1] + 1e-9  # more options: never slower
        trip = build_trip(g, "detours", car, opts, s, t, wide[0])
        assert trip.feasible, trip.reason
        assert abs(trip.metrics()["total_h"] * 60.0 - (60.0 * float(em.time_h[path].sum()) + wide[1])) < 0.1


def assert_road_path(g, path, s, t):
    """``path`` is a list of edges, each leaving the previous one's head, from ``s`` to ``t``."""
    assert path is not None
    tails = [int(g.edge_source[e]) for e in path]
    heads = [s] + [int(g.indices[e]) for e in path[:-1]]
    assert tails == heads and int(g.indices[path[-1]]) == t


def test_fastest_corridor_is_a_connected_path_with_a_schedule(fr_trips):
    g, car, opts, pairs = fr_trips
    for s, t in pairs[:2]:
        path = fastest_corridor(g, car, opts, s, t)
        assert_road_path(g, path, s, t)
        assert best_charging(g, car, opts, s, path) is not None


def test_rescue_path_exists_exactly_where_the_exact_search_finds_a_plan():
    """The path of the highest charge has a schedule wherever the exact search finds any plan, and none where it
    finds none (random graphs, start SoCs from hopeless to ample)."""
    car = load_vehicle(None)
    seen = {True: 0, False: 0}
    for seed in range(8):
        for soc0 in (12.0, 20.0, 35.0):
            opts = PlanOptions(initial_soc_pct=soc0, terrain=False)
            g, car2 = conditions(random_graph(40, seed=seed, n_chargers=4, span_deg=4.0), car, opts)
            s, t = 0, g.n_nodes - 1
            exact = get_planner("optimal").fn(g, s, t, car2, opts)
            path = rescue_path(g, car2, opts, s, t)
            assert (path is not None) == exact.feasible, (seed, soc0)
            seen[exact.feasible] += 1
            if path is not None:
                plan = best_charging(g, car2, opts, s, path)
                assert plan is not None
                assert build_trip(g, "rescue", car2, opts, s, t, plan[0]).feasible
    assert seen[True] and seen[False]


def test_repair_rescues_a_roll_out_with_no_schedule_on_its_path(graph_jp):
    """A roll-out whose path has no schedule at all (here: a low start SoC on the first kilometres only) is
    replaced by the path of the highest charge and its fastest stops: the plan arrives wherever one exists."""
    car = load_vehicle("chevrolet bolt ev 65 kwh 2023")
    opts = PlanOptions(initial_soc_pct=25.0)
    g, car = conditions(graph_jp, car, opts)
    em = edge_model(g, car)
    rng = np.random.default_rng(11)
    road = np.flatnonzero(~g.is_site_node)
    done = 0
    while done < 2:
        s, t = (int(x) for x in rng.choice(road, 2, replace=False))
        if not 300.0 < float(haversine_km(g.lat_deg[s], g.lon_deg[s], g.lat_deg[t], g.lon_deg[t])) < 700.0:
            continue
        fast = fastest_path(g, em.time_h, s, t)
        if fast is None or best_charging(g, car, opts, s, fast) is not None:
            continue  # (the fastest roads must be hopeless for this test)
        fixed = repair(g, car, opts, s, t, fast[:3])
        safe = rescue_path(g, car, opts, s, t)
        assert (fixed is not None) == (safe is not None)
        if fixed is not None:
            assert build_trip(g, "rescued", car, opts, s, t, fixed[0]).feasible
        done += 1


def test_charger_hops_chain_chargers_each_within_one_charge(fr_trips):
    """The charging-station-graph corridor: a connected road path to the goal whose every stretch between chargers
    is driven on one charge from the cap (the first from the start SoC), and that has a schedule."""
    g, car, opts, pairs = fr_trips
    # short hops: many chargers on the chain (plugs unknown: every site, the CHAdeMO Leaf fits no Tesla site)
    small = load_vehicle("nissan leaf 40 kwh 2022").with_(connectors=())
    g2, small = conditions(g, small, opts)
    em = edge_model(g2, small)
    hub = np.diff(_site_options(g2)[0]) > 0
    for s, t in pairs[:2]:
        path = charger_hops(g2, small, opts, s, t)
        assert_road_path(g2, path, s, t)
        soc = max(opts.initial_soc_pct, opts.charge_cap_pct) if hub[s] else opts.initial_soc_pct
        for e in path:  # leave every charger on the path at the cap (at least): the reserve always holds
            assert soc - em.peak_pct[e] >= opts.reserve_pct - 1e-9
            soc = min(100.0, soc - em.dsoc_pct[e])
            if hub[int(g2.indices[e])]:
                soc = max(soc, opts.charge_cap_pct)
        assert best_charging(g2, small, opts, s, path) is not None


def test_station_corridor_on_one_road_is_that_road_with_the_optimal_schedule():
    g = line_graph()
    car = load_vehicle(None)
    opts = PlanOptions(initial_soc_pct=60.0, stop_overhead_min=5.0, terrain=False)
    g2, car2 = conditions(g, car, opts)
    path = station_corridor(g2, car2, opts, 0, g2.n_nodes - 1)
    assert_road_path(g2, path, 0, g2.n_nodes - 1)
    assert len(path) == g2.n_nodes - 1
    actions, stop_min = best_charging(g2, car2, opts, 0, path)
    trip = build_trip(g2, "stations", car2, opts, 0, g2.n_nodes - 1, actions)
    best = get_planner("optimal").fn(g2, 0, g2.n_nodes - 1, car2, opts)
    assert trip.feasible
    assert trip.metrics()["total_h"] == pytest.approx(best.metrics()["total_h"], rel=1e-3)


def test_station_corridor_is_a_road_path_never_faster_than_the_optimum(fr_trips, monkeypatch):
    """The charging-station graph with exact charging (real French sites, a slow-charging car): a connected road
    path to the goal with no site access legs left in it, whose schedule is a plan of the exact search's problem (so
    never faster than ``optimal``); no graph where the ellipse holds more chargers than the limit."""
    g, _, opts, pairs = fr_trips
    small = load_vehicle("nissan leaf 40 kwh 2022").with_(connectors=())  # plugs unknown: every site
    g2, small = conditions(g, small, opts)
    for s, t in pairs[:2]:
        path = station_corridor(g2, small, opts, s, t)
        assert_road_path(g2, path, s, t)
        assert not np.any(g2.is_site_node[g2.indices[path[:-1]]])
        res = best_charging(g2, small, opts, s, path)
        assert res is not None
        trip = build_trip(g2, "stations", small, opts, s, t, res[0])
        best = get_planner("optimal").fn(g2, s, t, small, opts)
        assert trip.feasible and trip.metrics()["total_h"] >= best.metrics()["total_h"] - 1e-6
    # more chargers in the ellipse than the limit (the dense IRVE network): the most powerful of each cell
    monkeypatch.setattr(station_graph, "STATIONS_MAX_CHARGERS", 0)
    monkeypatch.setattr(station_graph, "STATIONS_THIN_TO_DENSE", 100)
    info = {}
    path = station_corridor(g2, small, opts, *pairs[0], info=info)
    assert_road_path(g2, path, *pairs[0])
    assert best_charging(g2, small, opts, pairs[0][0], path) is not None
    assert info == {"thinned": True}  # France's every network: > 2 chargers per 1,000 km²


def test_thin_chargers_keeps_the_most_powerful_of_each_cell(graph_fr):
    """Dense networks: at most the asked number of chargers, each the most powerful for the car within its cell,
    the same set every time; a set already small enough is kept whole."""
    from vega_core.planners.simulate import charging_table

    g, car = conditions(graph_fr, load_vehicle(None), PlanOptions())
    table = charging_table(g, car, PlanOptions())
    chg = np.flatnonzero(g.is_charger)
    assert chg.size > 5000
    kept = station_graph.thin_chargers(g, chg, table, 150)
    assert 100 <= kept.size <= 150 and np.array_equal(kept, station_graph.thin_chargers(g, chg, table, 150))
    assert np.all(np.isin(kept, chg)) and np.all(np.diff(kept) > 0)
    power = table.cap_kw[table.curve_of[chg]]
    assert np.median(table.cap_kw[table.curve_of[kept]]) >= np.median(power)  # the powerful ones are kept
    assert np.array_equal(station_graph.thin_chargers(g, chg[:50], table, 150), np.sort(chg[:50]))


def test_repair_tries_the_other_corridors_on_every_trip_up_to_the_always_distance(fr_trips, monkeypatch):
    """Step 5 of the repair: on a trip whose plan drives the fastest roads (the driving trigger never fires) the
    other corridors are tried only when start and goal are at most ``CORRIDOR_ALWAYS_KM`` apart, and the result
    is never slower for it."""
    import vega_core.planners.repair as pc

    g, car, opts, pairs = fr_trips
    s, t = pairs[0]
    fast = fastest_path(g, edge_model(g, car).time_h, s, t)
    calls = []
    real = pc._Repair.corridors

    def spy(self):
        calls.append(1)
        return real(self)

    monkeypatch.setattr(pc._Repair, "corridors", spy)
    d_km = float(haversine_km(g.lat_deg[s], g.lon_deg[s], g.lat_deg[t], g.lon_deg[t]))
    monkeypatch.setattr(pc, "CORRIDOR_ALWAYS_KM", d_km - 1.0)
    off = repair(g, car, opts, s, t, fast)
    assert not calls
    monkeypatch.setattr(pc, "CORRIDOR_ALWAYS_KM", d_km + 1.0)
    on = repair(g, car, opts, s, t, fast)
    assert calls and on is not None and on[1] <= off[1] + 1e-9
