"""Planner properties on synthetic graphs (hypothesis) and clear errors for bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vega_core.energy import physics
from vega_core.planners import kernels
from vega_core.planners.api import plan, plan_places
from vega_core.planners.astar import ASTAR_CONFIG, OPTIMAL_CONFIG, SearchConfig, edge_costs, heuristic, search
from vega_core.planners.dijkstra_greedy import GreedyConfig, greedy_actions
from vega_core.planners.registry import available_planners
from vega_core.planners.simulate import CHARGE, build_trip, edge_chord_km, edge_model
from vega_core.planners.synthetic import from_edges, random_graph
from vega_core.planners.trip import PlanOptions
from vega_core.vehicles.load import load_vehicle

VEHICLE = load_vehicle()
PROPS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def small_car(kwh: float) -> physics.VehicleParams:
    return VEHICLE.with_(battery_kwh=kwh, name=f"test {kwh} kWh")


def far_pair(g, seed=0):
    rng = np.random.default_rng(seed)
    a = int(rng.integers(g.n_nodes))
    d = (g.lat_deg - g.lat_deg[a]) ** 2 + (g.lon_deg - g.lon_deg[a]) ** 2
    return a, int(np.argmax(d))


def check_plan(g, trip, res, options, per_node, binned=True):
    """The invariants every returned plan must satisfy (``per_node``: states per node of the binned search)."""
    socs = np.array([options.initial_soc_pct] + [s.soc_pct for s in trip.steps])
    assert socs.min() >= options.reserve_pct, "SoC below the reserve"
    # the continuous re-simulation reproduces the search's SoC exactly
    assert np.allclose(socs, res.soc_pct, atol=1e-9)
    prev = options.initial_soc_pct
    for s in trip.steps:
        if s.action == "charge":
            assert g.is_charger[s.node], "charge action off a charger"
            assert prev < options.charge_cap_pct and s.soc_pct <= options.charge_cap_pct + 1e-9
        prev = s.soc_pct
    if binned:
        assert len(set(res.states.tolist())) == len(res.states), "repeated (node, bin) state"
        keys = [(int(st_) // per_node, int(st_) % per_node) for st_ in res.states]
        assert len(set(keys)) == len(keys)
    else:  # label chain: a node repeats only for a stop there (edge id -1 in the chain)
        assert res.states[0] == trip.start["node"] and res.states[-1] == trip.goal["node"]
    m = trip.metrics()
    assert m["total_h"] == pytest.approx(m["driving_h"] + m["charging_h"])
    assert m["energy_kwh"] == pytest.approx(sum(s.energy_kwh for s in trip.steps))
    assert m["distance_km"] == pytest.approx(sum(s.length_km for s in trip.steps))
    assert m["charging_stops"] == len(trip.charges())
    assert sum(c["dwell_min"] for c in trip.charges()) == pytest.approx(60 * m["charging_h"])
    assert trip.nodes[-1] == trip.goal["node"]


@PROPS
@given(seed=st.integers(0, 10_000), kwh=st.floats(8.0, 40.0), soc0=st.floats(20.0, 100.0),
       reserve=st.sampled_from([0.0, 5.0, 10.0]), overhead=st.sampled_from([0.0, 3.0]),
       w_e=st.sampled_from([0.0, 0.012, 0.1]), h=st.sampled_from(["dijkstra", "paper"]),
       method=st.sampled_from(["labels", "binned"]))
def test_search_plan_invariants(seed, kwh, soc0, reserve, overhead, w_e, h, method):
    g = random_graph(25, seed=seed, n_chargers=6)
    a, b = far_pair(g, seed)
    options = PlanOptions.paper(initial_soc_pct=soc0, reserve_pct=reserve, stop_overhead_min=overhead)
    cfg = SearchConfig(w_e=w_e, heuristic=h, method=method)
    car = small_car(kwh)
    res = search(g, a, b, car, options, cfg)
    if not res.found:
        assert res.reason
        return
    trip = build_trip(g, "astar", car, options, a, b, res.actions, feasible=True)
    assert trip.feasible, trip.reason
    check_plan(g, trip, res, options, cfg.n_levels * (2 if overhead > 0 else 1), binned=method == "binned")
    # search cost = what the trip costs under the same weights
    m = trip.metrics()
    assert res.cost == pytest.approx(cfg.w_t * m["total_h"] + cfg.w_e * m["energy_kwh"], rel=1e-6, abs=1e-9)
    # every heuristic gives the same optimum as plain Dijkstra (consistent heuristics); the label search
    # within its pruning bound dom_abs_h per label of the plan
    res0 = search(g, a, b, car, options, SearchConfig(w_e=w_e, heuristic="zero", method=method))
    tol = 1e-9 * res.cost if method == "binned" else cfg.dom_abs_h * (len(res.states) + len(res0.states))
    assert res0.cost == pytest.approx(res.cost, abs=tol + 1e-12)
    if method == "binned":
        assert res.n_expanded <= res0.n_expanded


@PROPS
@given(seed=st.integers(0, 10_000), w_e=st.sampled_from([0.0, 0.012, 1.0]), h=st.sampled_from(["dijkstra", "paper"]))
def test_heuristic_admissible_and_consistent(seed, w_e, h):
    g = random_graph(30, seed=seed)
    cfg = SearchConfig(w_e=w_e, heuristic=h)
    goal = int(np.random.default_rng(seed).integers(g.n_nodes))
    c = edge_costs(g, VEHICLE, cfg)
    hv = heuristic(g, VEHICLE, goal, cfg, c)
    assert hv[goal] == pytest.approx(0.0, abs=1e-12)
    assert np.all(hv >= 0)
    # consistency on every edge: h(i) <= c(i, j) + h(j)  (charge actions keep the node: trivially)
    assert np.all(hv[g.edge_source] <= c + hv[g.indices] + 1e-12)
    # admissibility: never above the exact remaining move cost (which is below the full optimum)
    exact = heuristic(g, VEHICLE, goal, SearchConfig(w_e=w_e, heuristic="dijkstra"), c)
    assert np.all(hv <= exact + 1e-12)
    start = int((goal + 7) % g.n_nodes)
    if start != goal:
        res = search(g, start, goal, VEHICLE, PlanOptions.paper(), cfg)
        assert res.found and hv[start] <= res.cost + 1e-12


def test_paper_heuristic_equals_paper_formula_on_uniform_speed():
    """With one speed everywhere the edge-wise bound is exactly w_t d / v_max + w_e E~(d, v_max)."""
    g = random_graph(20, seed=3, speeds_kmh=(110.0,))
    cfg = SearchConfig(heuristic="paper")
    hv = heuristic(g, VEHICLE, 0, cfg)
    from vega_core.geo import haversine_km

    d = haversine_km(g.lat_deg, g.lon_deg, g.lat_deg[0], g.lon_deg[0])
    chord = edge_chord_km(g)
    # our bound uses the tightest edge (length / chord >= 1), so it is <= the paper's value
    paper = cfg.w_t * d / 110.0 + cfg.w_e * physics.segment_energy_kwh(VEHICLE, d, 110.0)
    ratio = np.min(g.length_km / chord)
    assert hv == pytest.approx(paper * ratio, rel=1e-6)


def test_charging_forced_and_cap_respected():
    """A line of chargers with a battery too small to pass without charging."""
    lat = np.full(6, 45.0)
    lon = 2.0 + np.arange(6) * 0.5  # ~39 km apart
    src = np.r_[np.arange(5), np.arange(1, 6)]
    dst = np.r_[np.arange(1, 6), np.arange(5)]
    from vega_core.geo import haversine_km

    length = haversine_km(lat[src], lon[src], lat[dst], lon[dst])
    g = from_edges("line", lat, lon, src, dst, length, np.full(src.size, 100.0), [1, 2, 3, 4])
    car = small_car(15.0)  # ~39 km at 100 km/h uses ~6 kWh = 40 %
    options = PlanOptions.paper(initial_soc_pct=50.0)
    for name in ("astar", "optimal", "dijkstra"):
        trip = plan(g, 0, 5, name, car, options)
        assert trip.feasible, (name, trip.reason)
        assert trip.metrics()["charging_stops"] >= 1
        assert max(s.soc_pct for s in trip.steps) <= 80.0 + 1e-9
        assert min(s.soc_pct for s in trip.steps) >= 0.0
    # an impossible battery: infeasible, said clearly, best attempt returned
    trip = plan(g, 0, 5, "astar", small_car(4.0), options)
    assert not trip.feasible and "no charge-feasible plan" in trip.reason
    assert trip.to_dict()["reason"] == trip.reason
    trip = plan(g, 0, 5, "dijkstra", small_car(4.0), options)
    assert not trip.feasible and trip.reason


def test_stop_overhead_reduces_stops():
    g = random_graph(40, seed=11, n_chargers=12, span_deg=3.0)
    a, b = far_pair(g, 2)
    car = small_car(25.0)
    stops = []
    for ov in (0.0, 10.0, 30.0):
        trip = plan(g, a, b, "optimal", car, PlanOptions.paper(stop_overhead_min=ov))
        assert trip.feasible
        stops.append(trip.metrics()["charging_stops"])
        first = [s for k, s in enumerate(trip.steps) if s.action == "charge"
                 and (k == 0 or trip.steps[k - 1].action != "charge")]
        for s in first:  # the overhead sits on the first charge action of a stop
            assert s.dt_h * 60 >= ov
    assert stops[0] >= stops[1] >= stops[2]


def test_greedy_rules():
    g = random_graph(40, seed=5, n_chargers=10, span_deg=3.0)
    a, b = far_pair(g, 1)
    car = small_car(25.0)
    for choose in ("detour", "nearest"):
        actions, ok, reason = greedy_actions(g, a, b, car, PlanOptions.paper(), GreedyConfig(choose=choose))
        trip = build_trip(g, "dijkstra", car, PlanOptions.paper(), a, b, actions, feasible=ok, reason=reason)
        if not trip.feasible:
            continue
        # every stop charges to the cap, in 5 % steps
        for c in trip.charges():
            assert c["soc_out_pct"] == pytest.approx(80.0)
        assert all(s.soc_pct >= 0 for s in trip.steps)
    with pytest.raises(ValueError, match="choose"):
        GreedyConfig(choose="random")


def test_unreachable_goal_is_reported():
    lat = np.array([45.0, 45.1, 45.2])
    lon = np.array([2.0, 2.0, 2.0])
    g = from_edges("oneway", lat, lon, [0, 1], [1, 2], [11.1, 11.1], [100.0, 100.0], [1])
    for name in ("astar", "optimal", "dijkstra"):
        trip = plan(g, 2, 0, name, VEHICLE)
        assert not trip.feasible and "no road leads from the start" in trip.reason


def test_bad_input_messages():
    g = random_graph(10, seed=1)
    with pytest.raises(ValueError, match="same node"):
        plan(g, 3, 3, "astar")
    with pytest.raises(ValueError, match="not in the graph"):
        plan(g, 0, 99, "astar")
    with pytest.raises(ValueError, match="unknown planner"):
        plan(g, 0, 1, "teleport")
    for bad in (-5.0, 120.0):
        with pytest.raises(ValueError, match="outside 0-100"):
            PlanOptions.paper(initial_soc_pct=bad)
    with pytest.raises(ValueError, match="below the reserve"):
        PlanOptions.paper(initial_soc_pct=5.0, reserve_pct=10.0)
    with pytest.raises(ValueError, match="divide 100"):
        SearchConfig(soc_bin_pct=3.0)
    with pytest.raises(ValueError, match="unknown place"):
        plan_places(g, "Atlantis", "0,0")
    with pytest.raises(ValueError, match="from the nearest road"):
        plan_places(g, "10,10", "45.5,2.5")


def test_registry_lists_planners():
    names = available_planners()
    assert {"astar", "optimal", "dijkstra"} <= set(names)
    assert ASTAR_CONFIG.w_e > 0 and OPTIMAL_CONFIG.w_e == 0


def test_quantized_mode_is_conservative():
    """quantize=True rounds SoC down after each move: its plan re-simulates at or above its own SoC."""
    g = random_graph(30, seed=8, n_chargers=8)
    a, b = far_pair(g, 4)
    car = small_car(40.0)
    cfg = SearchConfig(quantize=True, method="binned")
    res = search(g, a, b, car, PlanOptions.paper(), cfg)
    assert res.found
    trip = build_trip(g, "astar", car, PlanOptions.paper(), a, b, res.actions)
    assert trip.feasible
    socs = np.array([80.0] + [s.soc_pct for s in trip.steps])
    # dropped (masked) charges make the lists differ in length only when capping happened
    if len(socs) == len(res.soc_pct):
        assert np.all(socs >= res.soc_pct - 1e-9)
    assert kernels.soc_level(79.99999999999, 5.0, 21) == 16  # eps absorbs round-off
    assert edge_model(g, car).dsoc_pct.min() > 0
    assert CHARGE == -1


def test_bounded_heuristic_and_workspace_reuse():
    g = random_graph(60, seed=21, n_chargers=10, span_deg=3.0)
    a, b = far_pair(g, 3)
    c = edge_costs(g, VEHICLE, ASTAR_CONFIG)
    full = heuristic(g, VEHICLE, b, ASTAR_CONFIG, c)
    for start in (a, int(np.argmin(full[full > 0])) if np.any(full > 0) else a):
        hb = heuristic(g, VEHICLE, b, ASTAR_CONFIG, c, start=start)
        assert np.all(hb <= full + 1e-12)  # admissible (never above the exact move cost)
        assert np.all(hb[g.edge_source] <= c + hb[g.indices] + 1e-12)  # consistent
        assert hb[start] == pytest.approx(full[start])
    car = small_car(20.0)
    binned = SearchConfig(method="binned")
    r1 = search(g, a, b, car, PlanOptions.paper(), binned)
    r2 = search(g, b, a, car, PlanOptions.paper(stop_overhead_min=2.0), binned)
    r3 = search(g, a, b, car, PlanOptions.paper(), binned)  # reuses the pooled workspace: must be reset
    assert r1.cost == r3.cost and r1.actions == r3.actions and r1.n_expanded == r3.n_expanded
    for ws_list in g.__dict__["_vega_astar_ws"].values():
        for ws in ws_list:
            assert np.all(np.isinf(ws[0])) and not ws[4].any()
    assert r2.found or r2.reason


@PROPS
@given(seed=st.integers(0, 10_000), kwh=st.floats(15.0, 60.0), soc0=st.floats(30.0, 100.0),
       reserve=st.sampled_from([0.0, 5.0]), choose=st.sampled_from(["detour", "nearest"]))
def test_greedy_plan_invariants(seed, kwh, soc0, reserve, choose):
    g = random_graph(30, seed=seed, n_chargers=8, span_deg=3.0)
    a, b = far_pair(g, seed)
    options = PlanOptions.paper(initial_soc_pct=soc0, reserve_pct=reserve)
    car = small_car(kwh)
    actions, ok, reason = greedy_actions(g, a, b, car, options, GreedyConfig(choose=choose))
    trip = build_trip(g, "dijkstra", car, options, a, b, actions, feasible=ok, reason=reason)
    if not ok:
        assert not trip.feasible and trip.reason
        return
    assert trip.feasible, trip.reason
    socs = [options.initial_soc_pct] + [s.soc_pct for s in trip.steps]
    assert min(socs) >= reserve - 1e-9  # detour budget sums vs sequential subtraction: round-off only
    for c in trip.charges():
        assert g.is_charger[c["node"]] and c["soc_out_pct"] == pytest.approx(80.0)
    assert trip.nodes[-1] == b
    m = trip.metrics()
    assert m["total_h"] == pytest.approx(m["driving_h"] + m["charging_h"])
