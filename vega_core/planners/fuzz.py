"""Seeded exactness fuzz: ``optimal`` against every other planner on random trips and random options.

Used by ``benchmarks/bench_exact_fuzz.py`` (>= 500 US pairs, results in the README) and, small, by
``tests/test_planners_fuzz.py``. A *violation* is a trip where ``optimal`` is infeasible while another
planner arrives, or where another planner's total time beats ``optimal`` by more than ``tol_rel``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vega_core.geo import haversine_km
from vega_core.planners.trip import PlanOptions

#: the issue's tolerance: optimal is never slower than another planner by more than 0.1 % in total time
DEFAULT_TOL_REL = 1e-3


@dataclass(frozen=True)
class FuzzCase:
    """One random trip: start/goal nodes, straight-line distance (km) and random options."""

    start: int
    goal: int
    km: float
    options: PlanOptions


def random_cases(graph, n: int, seed: int = 0, min_km: float = 100.0, max_km: float = 3000.0) -> list[FuzzCase]:
    """``n`` random start/goal pairs of road nodes ``min_km..max_km`` apart (haversine), each with random
    options: reserve U(0, 20) %, cap U(reserve + 15, 100) %, start SoC U(reserve, 100) %, overhead 0 (a quarter
    of the cases) or U(0, 15) min, arrival minimum U(0, 20) %, site power on in three cases of four."""
    rng = np.random.default_rng(seed)
    road = np.flatnonzero(~graph.is_site_node)
    out: list[FuzzCase] = []
    tries = 0
    while len(out) < n:
        tries += 1
        if tries > 1000 * n:
            raise ValueError(f"could not draw {n} pairs {min_km}-{max_km} km apart on {graph.region}")
        a, b = (int(road[x]) for x in rng.integers(road.size, size=2))
        d = float(haversine_km(graph.lat_deg[a], graph.lon_deg[a], graph.lat_deg[b], graph.lon_deg[b]))
        if not min_km <= d <= max_km:
            continue
        reserve = float(rng.uniform(0.0, 20.0))
        cap = float(rng.uniform(reserve + 15.0, 100.0))
        soc = float(rng.uniform(reserve, 100.0))
        overhead = 0.0 if rng.random() < 0.25 else float(rng.uniform(0.0, 15.0))
        arrive = float(rng.uniform(0.0, 20.0))
        site_power = bool(rng.random() < 0.75)
        out.append(FuzzCase(a, b, d, PlanOptions(initial_soc_pct=round(soc, 2), reserve_pct=round(reserve, 2),
                                                 charge_cap_pct=round(cap, 2), stop_overhead_min=round(overhead, 2),
                                                 arrive_pct=round(arrive, 2), site_power=site_power)))
    return out


@dataclass
class FuzzRow:
    case: FuzzCase
    results: dict = field(default_factory=dict)  # planner -> {"feasible", "total_h", "planning_s", "min_soc_pct"}
    violations: list = field(default_factory=list)


def run_case(graph, case: FuzzCase, planners, vehicle=None, tol_rel: float = DEFAULT_TOL_REL) -> FuzzRow:
    """Run every planner on one case and list the violations of ``optimal`` (needs ``"optimal"``)."""
    from vega_core.planners.registry import get_planner
    from vega_core.vehicles.load import load_vehicle

    vehicle = vehicle or load_vehicle()
    row = FuzzRow(case)
    for name in planners:
        trip = get_planner(name).fn(graph, case.start, case.goal, vehicle, case.options)
        m = trip.metrics()
        row.results[name] = {"feasible": bool(trip.feasible), "total_h": m["total_h"] if trip.feasible else None,
                             "planning_s": m["planning_s"], "min_soc_pct": m["min_soc_pct"],
                             "stops": m["charging_stops"]}
        if trip.feasible and m["min_soc_pct"] < case.options.reserve_pct - 1e-6:
            row.violations.append(f"{name} dips to {m['min_soc_pct']:.3f}% below the reserve")
    opt = row.results["optimal"]
    for name, r in row.results.items():
        if name == "optimal" or not r["feasible"]:
            continue
        if not opt["feasible"]:
            row.violations.append(f"optimal infeasible but {name} arrives in {r['total_h']:.3f} h")
        elif opt["total_h"] > r["total_h"] * (1.0 + tol_rel):
            row.violations.append(f"{name} beats optimal: {r['total_h']:.4f} h < {opt['total_h']:.4f} h")
    return row


def summarise(rows: list[FuzzRow], planners) -> dict:
    """Counts, gaps (other / optimal - 1 on trips both complete) and planning times per planner."""
    out: dict = {"cases": len(rows), "violations": sum(len(r.violations) for r in rows), "planners": {}}
    for name in planners:
        feas = [r for r in rows if r.results[name]["feasible"]]
        gaps = [r.results[name]["total_h"] / r.results["optimal"]["total_h"] - 1.0 for r in feas
                if r.results["optimal"]["feasible"] and r.results["optimal"]["total_h"] > 0]
        ts = [r.results[name]["planning_s"] for r in rows]
        out["planners"][name] = {
            "feasible": len(feas),
            "gap_vs_optimal_min": float(min(gaps)) if gaps else None,
            "gap_vs_optimal_median": float(np.median(gaps)) if gaps else None,
            "gap_vs_optimal_max": float(max(gaps)) if gaps else None,
            "planning_s_median": float(np.median(ts)) if ts else None,
            "planning_s_max": float(max(ts)) if ts else None,
        }
    return out
