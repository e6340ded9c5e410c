"""The slow tail of the exact searches: the block-indexed dominance scans of the label kernel.

Each node's labels sit in blocks of ``label_kernel.DOM_BLOCK`` that keep the range of their labels' least cost
and highest SoC, so the two dominance scans of a new label skip whole blocks. That must change nothing but
the speed: the labels are still visited newest first (the order the prefix rule's cuts depend on) and a block
is skipped only when none of its labels would pass the scan's own first tests. Checked here against the
kernel's Python source run with one label per block (the label-by-label scan it replaced) and with blocks of
three, on a synthetic ladder whose Pareto fronts are far larger than a block, and on the tracked tail trip of
the US exactness fuzz (14 s / 29 s before, now a few seconds).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vega_core.planners import astar, label_kernel
from vega_core.planners.synthetic import from_edges
from vega_core.planners.trip import PlanOptions
from vega_core.vehicles.load import load_vehicle

ROOT = Path(__file__).resolve().parents[1]


def _ladder(k: int = 7):
    """start - ladder of ``k`` rungs - junction J, then either a direct road to the goal (300 km, too far on
    what is left at J) or a detour through a charger P (80 km off the line), all one way.

    Each rung offers a fast direct road (130 km/h) and a slower one through a midpoint (85 km/h, same length):
    slower saves energy, and the rung lengths grow geometrically, so every combination of choices is a distinct
    (time, SoC) trade-off: fronts of 2^k labels per node, far more than one block holds. The heuristic sees the
    direct road, about an hour faster than the detour, so the search expands all of them (as on the long US
    trips, where the fronts before the first charger reach 37 k labels at one node)."""
    from vega_core.geo import haversine_km

    km_per_deg = 111.195 * np.cos(np.radians(45.0))
    lat, lon, src, dst, speed = [45.0], [2.0], [], [], []

    def node(x_km, y_km=0.0):
        lat.append(45.0 + y_km / 111.195)
        lon.append(2.0 + x_km / km_per_deg)
        return len(lat) - 1

    def road(a, b, kmh):
        src.append(a)
        dst.append(b)
        speed.append(kmh)

    prev, x = 0, 0.0
    for i in range(k):
        length = 12.0 * 1.37 ** i
        mid, nxt = node(x + length / 2), node(x + length)
        road(prev, nxt, 130.0)
        road(prev, mid, 85.0)
        road(mid, nxt, 85.0)
        prev, x = nxt, x + length
    junction = prev
    charger = node(x + 150.0, 80.0)
    goal = node(x + 300.0)
    road(junction, goal, 130.0)
    road(junction, charger, 100.0)
    road(charger, goal, 100.0)
    src_a, dst_a = np.asarray(src), np.asarray(dst)
    lat_a, lon_a = np.asarray(lat), np.asarray(lon)
    length = haversine_km(lat_a[src_a], lon_a[src_a], lat_a[dst_a], lon_a[dst_a])
    return from_edges("ladder", lat_a, lon_a, src_a, dst_a, length, np.asarray(speed), [charger]), goal


def _search_with_python_kernel(monkeypatch, g, goal, car, options, cfg, block):
    """The search with the kernel's Python source and ``DOM_BLOCK = block``: everything it returns."""
    out = {}
    py_func = label_kernel.label_search_kernel.py_func

    def kernel(*args):
        out["raw"] = py_func(*args)
        return out["raw"]

    with monkeypatch.context() as m:
        m.setattr(label_kernel, "DOM_BLOCK", block)
        m.setattr(label_kernel, "label_search_kernel", kernel)
        res = astar.search(g, 0, goal, car, options, cfg)
    return res, out["raw"]


def _same(raw_a, raw_b):
    status_a, cost_a, n_a, exp_a, nodes_a, edges_a, dep_a = raw_a
    status_b, cost_b, n_b, exp_b, nodes_b, edges_b, dep_b = raw_b
    assert (status_a, n_a, exp_a) == (status_b, n_b, exp_b)
    assert cost_a == cost_b
    np.testing.assert_array_equal(nodes_a, nodes_b)
    np.testing.assert_array_equal(edges_a, edges_b)
    np.testing.assert_array_equal(dep_a, dep_b)


@pytest.mark.parametrize("overhead", [0.0, 5.0])
@pytest.mark.parametrize("cfg", [astar.OPTIMAL_CONFIG, astar.ASTAR_CONFIG], ids=["optimal", "astar"])
def test_block_scans_change_nothing_on_big_fronts(monkeypatch, cfg, overhead):
    g, goal = _ladder()
    car = load_vehicle()
    options = PlanOptions(initial_soc_pct=95.0, reserve_pct=8.0, charge_cap_pct=90.0, arrive_pct=10.0,
                          stop_overhead_min=overhead)
    compiled = {}

    def kernel(*args):
        compiled["raw"] = kernel.orig(*args)
        return compiled["raw"]

    kernel.orig = label_kernel.label_search_kernel
    with monkeypatch.context() as m:
        m.setattr(label_kernel, "label_search_kernel", kernel)
        res = astar.search(g, 0, goal, car, options, cfg)
    assert res.found and res.n_labels > 4 * label_kernel.DOM_BLOCK
    assert any(isinstance(a, astar.ChargeTo) for a in res.actions)  # the stop at P is part of the plan
    one, raw_one = _search_with_python_kernel(monkeypatch, g, goal, car, options, cfg, 1)
    three, raw_three = _search_with_python_kernel(monkeypatch, g, goal, car, options, cfg, 3)
    _same(compiled["raw"], raw_one)
    _same(raw_three, raw_one)
    assert res.cost == one.cost == three.cost and res.actions == one.actions == three.actions


@pytest.mark.slow
def test_tracked_fuzz_tail_trip_is_fast_and_unchanged(graph_us):
    """The slowest trip of the tracked US fuzz (2,488 km, cap 75.7 %, no overhead): 857 k labels whose fronts
    reach 37 k labels at one node before the first charger. Same plan as the tracked result."""
    rows = json.loads((ROOT / "benchmarks/results/exact_fuzz.json").read_text())["rows"]
    row = next(r for r in rows if (r["case"]["start"], r["case"]["goal"]) == (29364, 172951))
    options = PlanOptions(**{k: v for k, v in row["case"]["options"].items() if k in PlanOptions.__dataclass_fields__})
    trip = astar.plan_optimal(graph_us, 29364, 172951, load_vehicle(), options)
    assert trip.feasible
    assert trip.metrics()["total_h"] == pytest.approx(row["results"]["optimal"]["total_h"], rel=1e-9)
    assert trip.metrics()["planning_s"] < 60.0  # 14 s before on an idle machine (a loose bound: shared CPUs)
