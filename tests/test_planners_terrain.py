"""Grade-aware energy in the planners (issue 11).

* the grade term of ``physics.edge_energy_kwh`` against a hand computation (uphill through eta, downhill
  through mu, a crest inside an edge sets the edge's peak draw);
* synthetic hills (random node elevations and passes between them): the exact search against the
  independent Pareto reference of ``test_planners_labels`` (which caps SoC at 100 % and checks the crest);
* a long descent fills the battery to 100 % and no further, and the exact search knows it;
* a crest inside an edge is a floor like a node: the search does not drive over it below the reserve;
* the regen potential makes the least-SoC bound exact with negative edge SoC use (against Bellman-Ford);
* ``PlanOptions(terrain=False)`` gives the flat (paper) plan on a graph with terrain.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_planners_labels import OPT, _line, check_against_reference

from vega_core.energy import physics
from vega_core.geo import haversine_km
from vega_core.planners import astar
from vega_core.planners.astar import search
from vega_core.planners.registry import get_planner
from vega_core.planners.simulate import ChargeTo, build_trip, edge_model, reversed_graph
from vega_core.planners.synthetic import from_edges, random_graph, with_profile
from vega_core.planners.trip import PlanOptions
from vega_core.vehicles.load import load_vehicle

CAR = load_vehicle()


def _hand_energy_kwh(length_m: float, rise_m: float, v_ms: float) -> float:
    """Eq. P_mech with the grade term, at constant speed over one sub-segment, by hand."""
    f_aero = 0.5 * 1.225 * CAR.A_m2 * CAR.Cd * v_ms**2
    f_roll = CAR.Crr * CAR.m_kg * 9.81
    mech_j = (f_aero + f_roll) * length_m + CAR.m_kg * 9.81 * rise_m
    bat_j = mech_j / CAR.eta if mech_j > 0 else CAR.mu * mech_j
    return (bat_j + CAR.P_aux_w * length_m / v_ms) / 3.6e6


def test_grade_term_against_hand_computation():
    # one edge 10 km at 90 km/h rising 200 m; a second descending 400 m (net braking: regen through mu)
    net, peak = physics.edge_energy_kwh(CAR, [10.0, 10.0], [90.0, 90.0], [0, 1, 2], [10.0, 10.0], [200.0, -400.0])
    assert net[0] == pytest.approx(_hand_energy_kwh(10_000, 200, 25.0), rel=1e-12)
    assert net[1] == pytest.approx(_hand_energy_kwh(10_000, -400, 25.0), rel=1e-12)
    assert net[1] < 0 and peak[1] == 0.0 and peak[0] == net[0]
    # the instantaneous power of eq. P_bat over the slope gives the same energy (l sin(alpha) = rise)
    sin_a = 200.0 / 10_000.0
    p = physics.vehicle_battery_power_w(CAR, 25.0, 0.0, sin_a)
    assert p * 400.0 / 3.6e6 == pytest.approx(net[0], rel=1e-12)
    # flat profile = the paper's segment energy
    flat, _ = physics.edge_energy_kwh(CAR, [10.0], [90.0], [0, 2], [5.0, 5.0], [0.0, 0.0])
    assert flat[0] == pytest.approx(float(physics.segment_energy_kwh(CAR, 10.0, 90.0)), rel=1e-12)
    # a pass inside one edge: up 300 m over 5 km, down 300 m over 5 km: net small, peak = the climb
    net, peak = physics.edge_energy_kwh(CAR, [10.0], [90.0], [0, 2], [5.0, 5.0], [300.0, -300.0])
    up = _hand_energy_kwh(5_000, 300, 25.0)
    assert peak[0] == pytest.approx(up, rel=1e-12)
    assert net[0] == pytest.approx(up + _hand_energy_kwh(5_000, -300, 25.0), rel=1e-12)
    assert net[0] > float(physics.segment_energy_kwh(CAR, 10.0, 90.0))  # regen never gives back the climb


def test_sin_from_grade():
    assert physics.sin_from_grade(0.0) == 0.0
    assert physics.sin_from_grade(0.06) == pytest.approx(math.sin(math.atan(0.06)))


def _hilly(seed: int):
    g = random_graph(12, seed=seed, n_chargers=4, span_deg=1.5)
    rng = np.random.default_rng(1000 + seed)
    return with_profile(g, rng.uniform(0.0, 900.0, g.n_nodes), rng.uniform(0.0, 300.0, g.n_edges)), rng


def test_exact_search_on_hills_matches_reference():
    n = n_neg = 0
    for seed in range(30):
        g, rng = _hilly(seed)
        em = edge_model(g, CAR.with_(battery_kwh=30.0))
        n_neg += int((em.dsoc_pct < 0).sum() > 0)
        d = (g.lat_deg - g.lat_deg[0]) ** 2 + (g.lon_deg - g.lon_deg[0]) ** 2
        goal = int(np.argmax(d))
        car = CAR.with_(battery_kwh=float(rng.uniform(20, 50)))
        reserve = float(rng.choice([0.0, 7.5]))
        options = PlanOptions(initial_soc_pct=float(rng.uniform(reserve + 5, 99)), reserve_pct=reserve,
                              arrive_pct=reserve, charge_cap_pct=float(rng.uniform(reserve + 20, 95)),
                              stop_overhead_min=float(rng.choice([0.0, 4.0])), site_power=False)
        if check_against_reference(g, car, goal, options) is not None:
            n += 1
    assert n >= 10 and n_neg >= 5, (n, n_neg)


def _descent_line(drop_m: float, flat_km: float):
    """0 (at ``drop_m``) -> 1 (sea level) 40 km downhill -> 2 ``flat_km`` on the flat; both ways; no chargers."""
    km = np.array([0.0, 40.0, 40.0 + flat_km])
    lat = np.full(3, 45.0)
    lon = 2.0 + km / (111.195 * np.cos(np.radians(45.0)))
    src, dst = np.r_[0, 1, 1, 2], np.r_[1, 2, 0, 1]
    g = from_edges("descent", lat, lon, src, dst, haversine_km(lat[src], lon[src], lat[dst], lon[dst]),
                   np.full(4, 110.0), [])
    return with_profile(g, [drop_m, 0.0, 0.0])


def test_long_descent_fills_to_100_and_no_further():
    car = CAR.with_(battery_kwh=20.0)
    g = _descent_line(2000.0, 100.0)
    em = edge_model(g, car)
    e01 = int(np.flatnonzero((g.edge_source == 0) & (g.indices == 1))[0])
    e12 = int(np.flatnonzero((g.edge_source == 1) & (g.indices == 2))[0])
    assert em.dsoc_pct[e01] < -10.0  # the descent recovers more than 10 % of this battery
    trip = build_trip(g, "optimal", car, PlanOptions.paper(initial_soc_pct=95.0), 0, 2, [e01, e12])
    assert trip.steps[0].soc_pct == 100.0  # not 95 + recovered
    assert trip.steps[1].soc_pct == pytest.approx(100.0 - em.dsoc_pct[e12])
    # the flat leg after the descent: with a 100 % battery the arrival floor is just met or just missed;
    # uncapped arithmetic (95 % + what the descent recovers) would call both feasible
    left = 100.0 - float(em.dsoc_pct[e12])
    for floor, ok in ((left - 1.0, True), (left + 1.0, False)):
        opts = PlanOptions(initial_soc_pct=95.0, reserve_pct=0.0, arrive_pct=floor, stop_overhead_min=0.0)
        assert 95.0 - em.dsoc_pct[e01] - em.dsoc_pct[e12] > floor  # what ignoring the cap would think
        res = search(g, 0, 2, car, opts, OPT)
        assert res.found == ok, (floor, res.reason)


def test_crest_inside_an_edge_is_a_floor():
    """A pass between two waypoints at the same elevation: the net SoC use is small, the climb is not; the
    search refuses to cross below the reserve, or charges first."""
    g = _line(1)  # 0 - 1 (charger) - 2, ~40 km per edge
    crest = np.zeros(g.n_edges)
    crest[(g.edge_source == 1) & (g.indices == 2)] = 1500.0
    crest[(g.edge_source == 2) & (g.indices == 1)] = 1500.0
    g = with_profile(g, np.zeros(g.n_nodes), crest)
    car = CAR.with_(battery_kwh=20.0)
    em = edge_model(g, car)
    e12 = int(np.flatnonzero((g.edge_source == 1) & (g.indices == 2))[0])
    assert em.peak_pct[e12] > em.dsoc_pct[e12] + 10.0
    e01 = int(np.flatnonzero((g.edge_source == 0) & (g.indices == 1))[0])
    # enough for the net use of 1 -> 2 but not for its crest: the plan must charge at 1 before the pass
    soc0 = float(em.dsoc_pct[e01] + em.dsoc_pct[e12]) + 10.0 + 2.0
    opts = PlanOptions(initial_soc_pct=soc0, reserve_pct=10.0, arrive_pct=10.0, stop_overhead_min=0.0,
                       site_power=False)
    assert soc0 - em.dsoc_pct[e01] - em.peak_pct[e12] < 10.0
    res = search(g, 0, 2, car, opts, OPT)
    assert res.found and any(isinstance(a, ChargeTo) for a in res.actions)
    trip = build_trip(g, "optimal", car, opts, 0, 2, res.actions)
    assert trip.feasible, trip.reason
    # the same plan without the stop is flagged by the re-simulation
    bad = build_trip(g, "optimal", car, opts, 0, 2, [e01, e12])
    assert not bad.feasible and "inside edge" in bad.reason


def test_least_soc_bound_is_exact_with_negative_edges():
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import bellman_ford

    g = random_graph(12, seed=3, n_chargers=4, span_deg=1.5)
    g = with_profile(g, np.random.default_rng(3).uniform(0.0, 5000.0, g.n_nodes))
    em = edge_model(g, CAR)
    assert (em.dsoc_pct < 0).any()
    # every edge's SoC use is at least the potential difference (the regen bound)
    assert np.all(em.dsoc_pct >= em.potential_pct[g.indices] - em.potential_pct[g.edge_source] - 1e-9)
    goal = 5
    rev = reversed_graph(g)
    m = csr_matrix((em.dsoc_pct[rev.fwd_edge], rev.indices, rev.indptr), shape=(g.n_nodes, g.n_nodes))
    ref = bellman_ford(m, indices=goal)
    got = astar._min_soc_to_goal(g, CAR, goal, em)
    ok = np.isfinite(ref)
    assert np.allclose(got[ok], ref[ok], atol=1e-9)


def test_flat_option_gives_the_flat_plan():
    g, _ = _hilly(5)
    flat_g = random_graph(12, seed=5, n_chargers=4, span_deg=1.5)
    d = (g.lat_deg - g.lat_deg[0]) ** 2 + (g.lon_deg - g.lon_deg[0]) ** 2
    goal = int(np.argmax(d))
    opts = PlanOptions(site_power=False)
    for name in ("optimal", "astar", "dijkstra"):
        fn = get_planner(name).fn
        a = fn(g, 0, goal, CAR, PlanOptions(site_power=False, terrain=False))
        b = fn(flat_g, 0, goal, CAR, opts)
        assert a.metrics()["total_h"] == pytest.approx(b.metrics()["total_h"], rel=1e-12)
        assert a.metrics()["energy_kwh"] == pytest.approx(b.metrics()["energy_kwh"], rel=1e-12)
        hill = fn(g, 0, goal, CAR, opts)
        assert hill.metrics()["energy_kwh"] != pytest.approx(b.metrics()["energy_kwh"], rel=1e-6)
        # the flat plan still reports the terrain it crosses
        assert a.metrics()["climb_m"] > 0 and a.steps[0].elevation_m is not None


def test_outputs_carry_elevation_grade_climb():
    g, _ = _hilly(7)
    d = (g.lat_deg - g.lat_deg[0]) ** 2 + (g.lon_deg - g.lon_deg[0]) ** 2
    goal = int(np.argmax(d))
    trip = get_planner("optimal").fn(g, 0, goal, CAR, PlanOptions(site_power=False))
    assert trip.feasible, trip.reason
    moves = [s for s in trip.steps if s.action == "move"]
    prev = trip.start["elevation_m"]
    assert prev == pytest.approx(float(g.elev_m[0]))
    for s in moves:
        assert s.elevation_m == pytest.approx(float(g.elev_m[s.node]))
        assert s.grade_pct == pytest.approx(100.0 * (s.elevation_m - prev) / (1000.0 * s.length_km))
        prev = s.elevation_m
    m = trip.metrics()
    assert m["climb_m"] == pytest.approx(sum(s.climb_m for s in moves)) and m["climb_m"] > 0
    assert m["climb_m"] - m["descent_m"] == pytest.approx(float(g.elev_m[goal] - g.elev_m[0]), abs=0.05)
    coords = trip.to_geojson()["features"][0]["geometry"]["coordinates"]
    assert len(coords[0]) == 3 and coords[-1][2] == pytest.approx(float(g.elev_m[goal]))
    gpx = trip.to_gpx()
    assert gpx.count("<ele>") == len(moves) + 1
    # the explorer's elevation profile
    from vega_viz.panels import chart_data, elevation_range_m
    from vega_viz.scene import RouteGeometry

    class _Frame:
        def to_scene(self, lat, lon):
            return np.c_[lon, lat, np.zeros(len(lat))]

    geo = {"optimal": RouteGeometry.from_trip(trip, _Frame())}
    lo, hi = elevation_range_m(geo)
    assert lo <= g.elev_m[0] <= hi
    x, y, cursor = chart_data(geo, 0.0, quantity="elev_m", cursor_range=(lo, hi))
    assert y[0] == pytest.approx(float(g.elev_m[0])) and np.nanmax(cursor) == hi
    # a flat graph: no profile, no z
    flat = get_planner("optimal").fn(random_graph(12, seed=7, n_chargers=4, span_deg=1.5), 0, goal, CAR,
                                     PlanOptions(site_power=False))
    assert len(flat.to_geojson()["features"][0]["geometry"]["coordinates"][0]) == 2
    assert "<ele>" not in flat.to_gpx() and flat.metrics()["climb_m"] == 0.0
    assert elevation_range_m({"optimal": RouteGeometry.from_trip(flat, _Frame())}) is None


def test_energy_aware_search_cost_is_the_real_cost():
    """astar (w_e > 0) searches on the reduced energy; the cost it reports is the real ``w_t T + w_e E``."""
    from vega_core.planners.astar import ASTAR_CONFIG

    g, _ = _hilly(9)
    d = (g.lat_deg - g.lat_deg[0]) ** 2 + (g.lon_deg - g.lon_deg[0]) ** 2
    goal = int(np.argmax(d))
    opts = PlanOptions(site_power=False)
    res = search(g, 0, goal, CAR, opts, ASTAR_CONFIG)
    assert res.found
    m = build_trip(g, "astar", CAR, opts, 0, goal, res.actions).metrics()
    assert res.cost == pytest.approx(ASTAR_CONFIG.w_t * m["total_h"] + ASTAR_CONFIG.w_e * m["energy_kwh"], rel=1e-9)
