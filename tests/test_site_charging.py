"""Site power, the stop-rate bound, station leaves in the exact search, and the policy's folded view."""

from __future__ import annotations

import numpy as np
import pytest

from vega_core.energy import charging
from vega_core.planners import astar
from vega_core.planners.api import plan, resolve
from vega_core.planners.trip import PlanOptions
from vega_core.vehicles.load import load_vehicle

VP = load_vehicle()


def test_site_power_caps_the_vehicle_curve():
    sc = charging.site_charging(np.array([0.0, 72.0, 150.0, 250.0, 325.0, np.nan]), 75.0)
    # 250 and 325 kW never bind the paper's curve (peak 208 kW): one uncapped row; the unrated site gets 150 kW
    assert list(sc.cap_kw) == [np.inf, 72.0, 150.0]
    assert sc.curve_of[3] == sc.curve_of[4] == 0 and sc.curve_of[5] == sc.curve_of[2]
    t = {n: sc.charge_time_min(n, 10.0, 80.0) for n in (1, 2, 3)}
    assert t[3] == pytest.approx(charging.DEFAULT_CHARGING_CURVE.charge_time_min(10.0, 80.0))
    assert t[1] > t[2] > t[3]
    # where the cap binds the power is the cap; above it the curve
    for soc in (12.0, 30.0):
        assert sc.power_kw_at(1, soc, 75.0) == pytest.approx(72.0)
    assert sc.power_kw_at(1, 79.0, 75.0) < 72.0
    # hand check at 72 kW from 10 to 30 % (the curve is faster than 72 kW there): 20 % of 75 kWh at 72 kW
    assert sc.charge_time_min(1, 10.0, 30.0) == pytest.approx(60.0 * 15.0 / 72.0, rel=1e-3)
    # the vehicle's DC maximum caps every site
    dc = charging.site_charging(np.array([250.0]), 75.0, dc_max_kw=100.0)
    assert dc.cap_kw[dc.curve_of[0]] == 100.0
    # the paper's setting: one curve for all
    flat = charging.site_charging(np.array([72.0, 250.0]), 75.0, site_power=False)
    assert flat.grids.shape[0] == 1 and flat.charge_time_min(0, 10, 80) == flat.charge_time_min(1, 10, 80)
    with pytest.raises(ValueError):
        charging.capped_grid(sc.grids[0], 75.0, 0.0)


def test_efficient_stop_level_is_the_marginal_value_optimum():
    sc = charging.site_charging(np.array([72.0, 250.0]), 75.0)
    for node in (0, 1):
        for ovh in (0.0, 5.0, 10.0):
            lv = charging.efficient_stop_soc(sc, node, 10.0, ovh, 80.0)
            levels = np.arange(10.5, 80.0, 0.5)
            avg = [(ovh + sc.charge_time_min(node, 10.0, x)) / (x - 10.0) for x in levels]
            assert (ovh + sc.charge_time_min(node, 10.0, lv)) / (lv - 10.0) <= min(avg) + 1e-9
    # a longer overhead makes longer stops; a slower site too
    assert charging.efficient_stop_soc(sc, 1, 10, 10, 80) > charging.efficient_stop_soc(sc, 1, 10, 5, 80)
    assert charging.efficient_stop_soc(sc, 0, 10, 5, 80) > charging.efficient_stop_soc(sc, 1, 10, 5, 80)


def test_stop_rate_bound_is_a_lower_bound():
    from vega_core.planners.label_bounds import stop_rate_bound

    sc = charging.site_charging(np.array([72.0, 150.0, 250.0]), 75.0)
    s = charging.soc_grid()
    for reserve, cap, ovh in ((10.0, 80.0, 5.0), (0.0, 80.0, 0.0), (20.0, 60.0, 12.0)):
        r = stop_rate_bound(sc.grids, reserve, cap, ovh / 60.0, 1.0 / 60.0)
        brute = np.inf
        for g in sc.grids:
            m = (s >= reserve) & (s <= cap)
            xs, ts = s[m][::25], g[m][::25]
            d = xs[None, :] - xs[:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                rr = np.where(d > 0, (ovh + ts[None, :] - ts[:, None]) / d, np.inf)
            brute = min(brute, rr.min() / 60.0)
        assert r <= brute + 1e-12 and r >= 0.9 * brute, (reserve, cap, ovh, r, brute)


def test_station_leaves_and_stop_rate_bound_do_not_change_the_optimum(graph_fr, monkeypatch):
    """The two prunings of the exact search (a station leaf only stops; the stop-rate bound in the heap key)
    change how many labels are made, never the optimum (compared with both switched off)."""
    from vega_core.graph import load_region

    g = load_region("fr")
    pairs = [("Paris", "Toulouse"), ("50.63,3.06", "43.70,7.27"), ("48.39,-4.49", "45.76,4.84")]
    fast = {}
    for a, b in pairs:
        s, t = resolve(g, a)[0], resolve(g, b)[0]
        for opts in (PlanOptions(), PlanOptions(initial_soc_pct=50.0, stop_overhead_min=12.0)):
            fast[(a, opts)] = astar.search(g, s, t, VP, opts, astar.OPTIMAL_CONFIG)
    monkeypatch.setattr(astar, "_leaf_sites", lambda graph: np.zeros(graph.n_nodes, np.bool_))
    monkeypatch.setattr(astar, "_stop_rate_cached", lambda *a: 0.0)
    for a, b in pairs:
        s, t = resolve(g, a)[0], resolve(g, b)[0]
        for opts in (PlanOptions(), PlanOptions(initial_soc_pct=50.0, stop_overhead_min=12.0)):
            slow = astar.search(g, s, t, VP, opts, astar.OPTIMAL_CONFIG)
            f = fast[(a, opts)]
            assert f.found and slow.found
            assert f.cost == pytest.approx(slow.cost, abs=2e-3), (a, b, opts)
            assert f.n_labels <= slow.n_labels


def test_policy_sees_stations_folded_and_drives_the_legs(graph_fr):
    """``vega`` runs on the folded view (chargers on road nodes, as trained) and its trip on the real graph
    drives each access leg out and back around every stop, charging at the station's own coordinate."""
    from vega_core.rl.policy_planner import folded_view
    from vega_core.rl.stations_view import fold_stations

    g = graph_fr
    fold = folded_view(g, VP, PlanOptions())
    fg = fold.graph
    assert not fold.identity and not fg.is_site_node.any()
    assert fg.n_nodes == g.n_nodes - int(g.is_site_node.sum())
    assert fg.charger_node.size <= g.charger_node.size and fg.is_charger.sum() == fg.charger_node.size
    # every folded charger is the attach point of a real site, and its legs are real access edges
    for p in fg.charger_node[:20]:
        out, back = int(fold.leg_out[p]), int(fold.leg_in[p])
        real_p = int(fold.node_of[p])
        assert g.edge_source[out] == real_p and g.indices[back] == real_p
        assert g.is_site_node[g.indices[out]] and g.edge_source[back] == g.indices[out]
    # unfold: a charge at a folded charger becomes leg out, charges, leg back
    p = int(fg.charger_node[0])
    e_out = int(fg.indptr[p])
    acts = fold.unfold([-1, -1, e_out], p, -1)
    assert acts == [int(fold.leg_out[p]), -1, -1, int(fold.leg_in[p]), int(fold.edge_of[e_out])]
    # a graph without station nodes folds to itself
    from vega_core.planners.synthetic import random_graph

    assert fold_stations(random_graph(30, seed=1)).identity
    # the real trip
    s, t = resolve(g, "Paris")[0], resolve(g, "Toulouse")[0]
    trip = plan(g, s, t, "vega", VP, PlanOptions())
    assert trip.feasible and trip.options["stations_folded"]
    charges = trip.charges()
    assert charges
    site_xy = {int(n): (float(g.lat_deg[n]), float(g.lon_deg[n])) for n in g.charger_node}
    for c in charges:
        assert g.is_site_node[c["node"]] and (c["lat"], c["lon"]) == site_xy[c["node"]]
    assert trip.metrics()["access_km"] > 0 and min(st.soc_pct for st in trip.steps) >= 10.0 - 1e-9


@pytest.mark.parametrize("region,a,b", [("fr", "Paris", "Toulouse"), ("jp", "Tokyo", "Fukuoka")])
def test_paper_setting_equals_chargers_on_the_road_within_the_access_legs(region, a, b):
    """``--paper`` on the stations graph against the same network with every station folded onto its road
    attach point (chargers on road nodes, as before stations were places): the folded optimum is faster by at
    least the access-leg time of the real plan and by no more than the legs of its own stops (driven, plus the
    charge for their energy)."""
    from vega_core.graph import load_region
    from vega_core.rl.stations_view import fold_stations

    opts = PlanOptions.paper()
    g = load_region(region, chargers=opts.chargers)
    fold = fold_stations(g)
    s, t = resolve(g, a)[0], resolve(g, b)[0]
    fs, ft = (int(np.searchsorted(fold.node_of, x)) for x in (s, t))
    real = plan(g, s, t, "optimal", VP, opts)
    flat = plan(fold.graph, fs, ft, "optimal", VP, opts)
    assert real.feasible and flat.feasible
    leg_h = sum(st.dt_h for st in real.steps if st.leg)
    assert leg_h > 0 and real.metrics()["access_km"] > 0
    t_real, t_flat = real.metrics()["total_h"], flat.metrics()["total_h"]
    assert t_flat <= t_real - leg_h + 1e-3
    # the folded plan's stops driven with their legs (out and back at 30 km/h, the driving time x 1.5 for the
    # charge their energy needs), plus 3 min of slack for a re-planned stop
    stops = [c["node"] for c in flat.charges()]
    legs_km = sum(g.length_km[fold.leg_out[n]] + g.length_km[fold.leg_in[n]] for n in stops)
    assert t_real <= t_flat + legs_km / 30.0 * 1.5 + 0.05, (t_real, t_flat, legs_km)
