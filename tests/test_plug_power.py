"""The power of each plug of a French site (IRVE): a car charges at the power of the points it can plug into, not
at the site's highest point. An Ionity site's 350-400 kW points are CCS; its CHAdeMO point gives 50 kW, and a
CHAdeMO car (a Nissan Leaf) charges there at 50 kW. CCS cars charge as before (real data, 2026-04-09 file)."""

from __future__ import annotations

import numpy as np
import pytest

from vega_core.data.irve import CCS2, CHADEMO, read_irve
from vega_core.energy import charging
from vega_core.planners.options import PlanOptions

IRVE = "chargers/fr_irve_statique_2026-04-09.csv.gz"
#: IONITY Auray: 8 DC points, 400 kW CCS, one 50 kW CHAdeMO point
AURAY = "FRIOYP9587711"
LEAF = "nissan-leaf-sv-sl-plus-62-kwh-2022"
ID4 = "volkswagen-id-4-pro-rwd-2024"


@pytest.fixture(scope="module")
def real(mirror):
    return read_irve(mirror / IRVE)


@pytest.fixture(scope="module")
def vehicles():
    from vega_core.vehicles.load import load_vehicle

    return {name: load_vehicle(name) for name in (LEAF, ID4, None)}


def _site(graph, station_id: str) -> int:
    return graph.charger_station_id.index(station_id)


# --- the reader ---------------------------------------------------------------------------------------------

def test_reader_keeps_the_power_of_each_plug(real):
    i = real.station_id.index(AURAY)
    assert real.network[i] == "Ionity" and real.stalls[i] == 8
    assert (real.kw[i], real.kw_ccs[i], real.kw_chademo[i]) == (400.0, 400.0, 50.0)
    # a plug's power is one of the site's DC points: never above the site's; > 0 exactly where the socket is
    assert np.all(real.kw_ccs <= real.kw) and np.all(real.kw_chademo <= real.kw)
    assert np.array_equal(real.kw_ccs > 0, (real.connectors & CCS2) != 0)
    assert np.array_equal(real.kw_chademo > 0, (real.connectors & CHADEMO) != 0)
    # CHAdeMO is usually the slow plug of its site (2,706 CHAdeMO sites, 1,432 slower than the site, median
    # 50 kW against 200 kW); the CCS points are the site's fastest but at 3 sites
    ch = real.kw_chademo > 0
    slow = ch & (real.kw_chademo < real.kw)
    assert (int(ch.sum()), int(slow.sum())) == (2706, 1432)
    assert (np.median(real.kw_chademo[slow]), np.median(real.kw[slow])) == (50.0, 200.0)
    assert int(((real.kw_ccs > 0) & (real.kw_ccs < real.kw)).sum()) == 3
    sel = real.select(np.array([i]))
    assert (sel.kw_ccs[0], sel.kw_chademo[0]) == (400.0, 50.0)


def test_the_graph_carries_the_power_per_plug(graph_fr, graph_fr_tesla, tmp_path):
    from vega_core.graph.road_graph import RoadGraph

    s = _site(graph_fr, AURAY)
    assert graph_fr.has_plug_kw
    assert (graph_fr.charger_kw[s], graph_fr.charger_kw_ccs[s], graph_fr.charger_kw_chademo[s]) == (400, 400, 50)
    # the Tesla list's sites (first in the merged list): 0, their kW applies to every plug; the 15 IRVE Tesla
    # sites the list lacks keep their own
    tesla = np.array([n == "Tesla" for n in graph_fr.charger_network])
    unknown = tesla & (graph_fr.charger_kw_ccs == 0) & (graph_fr.charger_kw_chademo == 0)
    assert (int(tesla.sum()), int(unknown.sum())) == (262, 247) and unknown[:247].all()
    assert not graph_fr_tesla.has_plug_kw  # the Tesla list gives no power per plug
    back = RoadGraph.load(graph_fr.save(tmp_path / "g.npz"))
    assert np.array_equal(back.charger_kw_chademo, graph_fr.charger_kw_chademo)
    assert np.array_equal(back.charger_kw_ccs, graph_fr.charger_kw_ccs)


# --- the charging table -------------------------------------------------------------------------------------

def test_a_chademo_car_gets_the_chademo_power(graph_fr, vehicles):
    from vega_core.planners.simulate import charging_table

    leaf = vehicles[LEAF]
    node = int(graph_fr.charger_node[_site(graph_fr, AURAY)])
    table = charging_table(graph_fr, leaf, PlanOptions())
    assert table.cap_kw[table.curve_of[node]] == 50.0
    assert table.power_kw_at(node, 20.0, leaf.battery_kwh) <= 50.0 + 1e-9
    # the same car told it has a CCS plug: the site's CCS power, capped by the car's DC maximum (its own table,
    # not the cached CHAdeMO one)
    ccs = charging_table(graph_fr, leaf, PlanOptions(connectors=("CCS2",)))
    assert ccs is not table
    cap = ccs.cap_kw[ccs.curve_of[node]]
    assert not np.isfinite(cap) or cap == pytest.approx(leaf.dc_max_kw)
    # plugs not checked (uniform power): nothing changes
    assert charging_table(graph_fr, leaf, PlanOptions(site_power=False)).cap_kw.tolist() == [np.inf]


@pytest.mark.parametrize("name", [ID4, None])
def test_ccs_cars_charge_as_before(graph_fr, vehicles, name):
    """A CCS car's site power is the site's rating but at the 2 attached sites whose fastest point has no CCS
    socket (Lidl 125 kW CHAdeMO point beside 120 kW CCS; TotalEnergies Bussy-Saint-Georges 400 kW point naming
    no DC socket beside 300 kW CCS)."""
    from vega_core.planners.charger_filter import usable_plugs
    from vega_core.planners.simulate import charging_table, node_site_kw

    vp = vehicles[name]
    plugs = usable_plugs(graph_fr, vp, PlanOptions())
    assert plugs == CCS2
    now, rated = node_site_kw(graph_fr, plugs), node_site_kw(graph_fr)
    nodes = graph_fr.charger_node
    changed = sorted(graph_fr.charger_station_id[graph_fr.charger_site_of_node[int(n)]]
                     for n in nodes[now[nodes] != rated[nodes]])
    assert changed == ["FRHPCPNF059775TOTEMSA", "FRLDLPLFR3586EVCP"]
    table = charging_table(graph_fr, vp, PlanOptions())
    old = charging.site_charging(rated, vp.battery_kwh, charging.vehicle_curve(vp) or None, vp.dc_max_kw)
    same = now[nodes] == rated[nodes]
    assert np.array_equal(table.cap_kw[table.curve_of[nodes[same]]], old.cap_kw[old.curve_of[nodes[same]]])


# --- the trip -----------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def ionity_trips(graph_fr, vehicles):
    from vega_core.planners.api import plan, resolve_endpoint

    a, _ = resolve_endpoint(graph_fr, "Paris")
    b, _ = resolve_endpoint(graph_fr, "Lyon")
    opts = PlanOptions(networks=("Ionity",))
    return {name: plan(graph_fr, a, b, "optimal", vehicles[name], opts) for name in (LEAF, ID4)}


def test_the_leaf_is_capped_at_the_chademo_point_in_the_trip(graph_fr, vehicles, ionity_trips):
    trip = ionity_trips[LEAF]
    stops = trip.charges()
    assert trip.feasible and stops
    for c in stops:
        s = graph_fr.charger_site_of_node[c["node"]]
        assert c["network"] == "Ionity" and c["site_kw"] == float(graph_fr.charger_kw[s])  # the site's rating
        want = float(graph_fr.charger_kw_chademo[s]) or c["site_kw"]
        if want < vehicles[LEAF].dc_max_kw:
            assert c["power_cap_kw"] == pytest.approx(want)
        assert c["car_peak_kw"] <= min(want, vehicles[LEAF].dc_max_kw) + 1e-6
    slow = [c for c in stops if c["site_kw"] >= 300 and c["power_cap_kw"] == 50.0]
    assert slow, "no stop at an Ionity site of a 50 kW CHAdeMO point"
    assert all(45.0 <= c["car_peak_kw"] <= 50.0 + 1e-6 for c in slow)


def test_a_ccs_car_gets_the_ionity_power(graph_fr, vehicles, ionity_trips):
    trip = ionity_trips[ID4]
    dc_max = vehicles[ID4].dc_max_kw
    assert trip.feasible and trip.charges()
    for c in trip.charges():
        assert c["power_cap_kw"] in (None, pytest.approx(min(c["site_kw"], dc_max)))
        assert c["car_peak_kw"] > 50.0
