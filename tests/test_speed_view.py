"""The speeds a trip drives (issue 27, item 1): ``--speed-factor`` and ``--max-speed-kmh`` change time and energy
for every planner, through one graph view (real data)."""

from __future__ import annotations

import numpy as np
import pytest

from vega_core.batch.pairs import pair_from_record
from vega_core.planners.api import plan
from vega_core.planners.options import PlanOptions
from vega_core.planners.simulate import conditions, edge_model
from vega_core.planners.speed_view import speed_view
from vega_core.vehicles.load import load_vehicle


@pytest.mark.parametrize("kw", [{"speed_factor": 0.4}, {"speed_factor": 1.6}, {"max_speed_kmh": 10.0},
                                {"max_speed_kmh": 250.0}, {"speed_factor": float("inf")}])
def test_speed_options_out_of_range_are_refused(kw):
    with pytest.raises(ValueError):
        PlanOptions(**kw)


def test_speed_view_scales_caps_and_is_cached(graph_fr):
    assert speed_view(graph_fr) is graph_fr
    assert speed_view(graph_fr, 1.0, 199.0) is graph_fr  # a cap above every speed: the graph itself
    v = speed_view(graph_fr, 0.9, 110.0)
    assert v is speed_view(graph_fr, 0.9, 110.0)
    s0 = graph_fr.speed_kmh.astype(np.float64)
    assert np.allclose(v.speed_kmh, np.minimum(0.9 * s0, 110.0), rtol=1e-6)
    assert v.meta["speed_view"] == {"speed_factor": 0.9, "max_speed_kmh": 110.0}
    assert v.n_nodes == graph_fr.n_nodes and v.indices is graph_fr.indices
    car = load_vehicle(None)
    g2, _ = conditions(graph_fr, car, PlanOptions(max_speed_kmh=110.0))
    em0, em1 = edge_model(graph_fr, car), edge_model(g2, car)
    fast = graph_fr.speed_kmh > 115
    assert np.all(em1.time_h[fast] > em0.time_h[fast]) and np.all(em1.energy_kwh[fast] < em0.energy_kwh[fast])


def test_slower_driving_takes_longer_and_uses_less_energy_for_every_planner(graph_fr):
    s, _ = graph_fr.nearest_node(48.86, 2.35)  # Paris
    t, _ = graph_fr.nearest_node(47.90, 1.90)  # Orleans
    car = load_vehicle(None)
    for planner in ("optimal", "astar", "dijkstra", "vega"):
        base = plan(graph_fr, int(s), int(t), planner, car, PlanOptions()).metrics()
        slow = plan(graph_fr, int(s), int(t), planner, car, PlanOptions(max_speed_kmh=100.0)).metrics()
        assert slow["driving_h"] > base["driving_h"] * 1.05, planner
        assert slow["energy_kwh"] < base["energy_kwh"], planner
    trip = plan(graph_fr, int(s), int(t), "optimal", car, PlanOptions(speed_factor=0.9))
    assert trip.options["speed_factor"] == 0.9 and trip.options["max_speed_kmh"] is None
    p = pair_from_record({"from": "Paris", "to": "Lyon", "speed_factor": "0.95", "max_speed_kmh": 120}, "r1")
    assert not p.error and p.options == {"speed_factor": 0.95, "max_speed_kmh": 120.0}
