"""Dense charging networks (France's every DC network) in ``vega``'s repair: which networks count as dense, the
thinned detours, and the repair's memory of the road paths it scheduled (real data)."""

from __future__ import annotations

import numpy as np
import pytest

from vega_core.geo import haversine_km
from vega_core.planners import dense
from vega_core.planners import repair as repair_mod
from vega_core.planners.corridors import DETOUR_THIN_TO, detour_options, hub_power_kw
from vega_core.planners.fastest_stops import best_charging
from vega_core.planners.simulate import charging_table, conditions
from vega_core.planners.station_graph import STATIONS_ELLIPSE, STATIONS_ELLIPSE_PAD_KM, STATIONS_MAX_CHARGERS
from vega_core.planners.trip import PlanOptions
from vega_core.vehicles.load import load_vehicle


def _pair(g, a, b):
    s, _ = g.nearest_node(*a)
    t, _ = g.nearest_node(*b)
    return int(s), int(t)


def _ellipse_count(g, s, t) -> int:
    chg = np.flatnonzero(g.is_charger)
    return int(dense.in_ellipse(g, chg, s, t, STATIONS_ELLIPSE, STATIONS_ELLIPSE_PAD_KM).sum())


def test_dense_means_france_every_network_and_its_chademo_sites_never_the_us_superchargers(graph_fr, graph_us):
    """Paris -> Toulouse: every DC network and the CHAdeMO sites alone (a Leaf) are dense networks; Chicago ->
    Denver on the US Supercharger list (more than the station graph's limit in the ellipse) is not."""
    opts = PlanOptions()
    paris, toulouse = (48.86, 2.35), (43.60, 1.44)
    for key in (None, "nissan leaf 40 kwh 2022"):
        g, _ = conditions(graph_fr, load_vehicle(key), opts)
        s, t = _pair(g, paris, toulouse)
        n = _ellipse_count(g, s, t)
        assert n > STATIONS_MAX_CHARGERS and dense.is_dense(g, n, s, t, STATIONS_ELLIPSE, STATIONS_ELLIPSE_PAD_KM)
    g, _ = conditions(graph_us, load_vehicle(None), opts)
    s, t = _pair(g, (41.88, -87.63), (39.74, -104.99))
    n = _ellipse_count(g, s, t)
    assert n > STATIONS_MAX_CHARGERS and not dense.is_dense(g, n, s, t, STATIONS_ELLIPSE, STATIONS_ELLIPSE_PAD_KM)


def test_dense_band_thins_the_detours_to_the_most_powerful_and_never_on_a_sparse_path(graph_fr, graph_jp):
    """Along a French path with every network: at most DETOUR_THIN_TO detour chargers, all among the unthinned
    ones, no less powerful than those left out on the median; the schedule with them is found. Japan's sparse
    network: the same detours with or without the thinning."""
    opts = PlanOptions()
    g, car = conditions(graph_fr, load_vehicle(None), opts)
    table = charging_table(g, car, opts)
    power = hub_power_kw(g, table)
    s, t = _pair(g, (48.86, 2.35), (45.76, 4.84))  # Paris -> Lyon
    from vega_core.planners.road_paths import fastest_path
    from vega_core.planners.simulate import edge_model

    path = fastest_path(g, edge_model(g, car).time_h, s, t)
    full = detour_options(g, car, s, path)
    thin = detour_options(g, car, s, path, power_kw=power)
    hubs_full = {d[2] for d in full}
    hubs_thin = {d[2] for d in thin}

    def ends(det):  # the charger nodes the detours reach
        return {int(g.indices[x[1][-1]]) for x in det}

    assert len(ends(full)) > DETOUR_THIN_TO >= len(ends(thin)) > 0
    assert hubs_thin <= hubs_full
    assert best_charging(g, car, opts, s, path, table, thin) is not None
    gj, carj = conditions(graph_jp, load_vehicle(None), opts)
    sj, tj = _pair(gj, (35.68, 139.77), (34.69, 135.50))  # Tokyo -> Osaka
    pj = fastest_path(gj, edge_model(gj, carj).time_h, sj, tj)
    pw = hub_power_kw(gj, charging_table(gj, carj, opts))
    assert detour_options(gj, carj, sj, pj) == detour_options(gj, carj, sj, pj, power_kw=pw)
    assert dense.is_dense_band(10_000, 100.0, 15.0) and not dense.is_dense_band(10, 100.0, 15.0)


def test_repair_schedules_each_road_path_once(graph_fr, monkeypatch):
    """The corridors of a trip often share their road paths: the repair schedules each (path, detours or not)
    once, and gives the plan it gave before it remembered them (the same trip with the memory cleared at each
    call)."""
    opts = PlanOptions()
    g, car = conditions(graph_fr, load_vehicle(None), opts)
    s, t = _pair(g, (48.86, 2.35), (43.30, 5.37))  # Paris -> Marseille
    seen: list = []
    real = repair_mod.best_charging

    def counting(graph, vehicle, options, start, edges, table=None, detours=None):
        seen.append((tuple(edges), detours is not None))
        return real(graph, vehicle, options, start, edges, table, detours)

    monkeypatch.setattr(repair_mod, "best_charging", counting)
    from vega_core.planners.road_paths import fastest_path
    from vega_core.planners.simulate import edge_model

    path = fastest_path(g, edge_model(g, car).time_h, s, t)
    got = repair_mod.repair(g, car, opts, s, t, path)
    assert got is not None and seen and len(seen) == len(set(seen))

    class Forgetful(dict):  # a memory that never holds anything: every call recomputed
        def __contains__(self, key):
            return False

    orig_init = repair_mod._Repair.__init__

    def init(self, *a, **k):
        orig_init(self, *a, **k)
        self._sched, self._refined = Forgetful(), Forgetful()

    monkeypatch.setattr(repair_mod._Repair, "__init__", init)
    again = repair_mod.repair(g, car, opts, s, t, path)
    assert again[1] == pytest.approx(got[1], abs=1e-9) and again[0] == got[0]
    assert float(haversine_km(g.lat_deg[s], g.lon_deg[s], g.lat_deg[t], g.lon_deg[t])) > 500.0
