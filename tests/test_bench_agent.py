"""The policy benchmarks' bookkeeping (``benchmarks/bench_agent.py``): the exact searches' time limit and whether a
failed trip has a plan at all."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import bench_agent  # noqa: E402

from vega_core.planners.trip import PlanOptions  # noqa: E402
from vega_core.vehicles.load import load_vehicle  # noqa: E402


@pytest.fixture
def limit():
    yield bench_agent.set_time_limit
    bench_agent.set_time_limit(None)


def test_an_exact_search_over_the_limit_has_no_result_and_no_gap(graph_fr, limit):
    g, car, opts = graph_fr, load_vehicle(None), PlanOptions()
    s, _ = g.nearest_node(48.8566, 2.3522)
    t, _ = g.nearest_node(43.6047, 1.4442)
    limit(1e-3)
    over = bench_agent.run_one(g, "optimal", s, t, car, opts)
    assert over["timed_out"] and not over["feasible"] and "time limit" in over["reason"]
    vega = bench_agent.run_one(g, "vega", s, t, car, opts)  # the policy planners never run under the limit
    assert vega["feasible"] and "timed_out" not in vega
    limit(600.0)
    done = bench_agent.run_one(g, "optimal", s, t, car, opts)  # in a forked process, the same row as in-process
    limit(None)
    here = bench_agent.run_one(g, "optimal", s, t, car, opts)
    assert done["feasible"] and abs(done["total_h"] - here["total_h"]) < 1e-9
    summary = bench_agent.summarise([{"vega": vega, "optimal": over}, {"vega": vega, "optimal": done}],
                                    ["vega", "optimal"])
    assert summary["optimal"]["timed_out"] == 1 and summary["vega"]["gap_optimal_n"] == 1
    with pytest.raises(SystemExit, match="must be > 0"):
        limit(0.0)


def test_a_failed_trip_records_whether_any_plan_exists(graph_fr):
    g, car = graph_fr, load_vehicle(None)
    s, _ = g.nearest_node(48.8566, 2.3522)
    t, _ = g.nearest_node(43.6047, 1.4442)
    ok = {"vega": {"feasible": True}}
    assert "plan_exists" not in bench_agent.pair_record(g, s, t, 600.0, ok, car, PlanOptions())
    failed = {"vega": {"feasible": False}}
    for arrive in (10.0, 90.0):  # Paris -> Toulouse has a plan; arriving above the 80 % charge cap has none
        opts = PlanOptions(arrive_pct=arrive)
        rec = bench_agent.pair_record(g, s, t, 600.0, failed, car, opts)
        assert rec["plan_exists"] == bench_agent.run_one(g, "optimal", s, t, car, opts)["feasible"]
        assert rec["plan_exists"] == (arrive == 10.0)
    rows = [{"vega": {"feasible": False, "planning_s": 0.1, "stops": 0}, "pair": {"plan_exists": False}},
            {"vega": {"feasible": True, "planning_s": 0.1, "stops": 2}, "pair": {}}]
    x = bench_agent.summarise(rows, ["vega"])["vega"]
    assert (x["arrived"], x["with_a_plan"], x["arrived_with_a_plan"]) == (1, 1, 1)
