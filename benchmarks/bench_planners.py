"""Planner benchmarks beyond ``vega bench``: cold vs warm JIT, the w_e / stop-overhead / bin-width
sensitivity, and random US routes (feasibility, time gap of the 5 % bins vs 1 % bins).

Usage: ``VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_planners.py``
Writes ``planners_jit.json``, ``planners_sweep.{json,md}`` and ``planners_random.json`` to
``$VEGA_CACHE/runs/bench_planners/`` (copy them to ``benchmarks/results/`` to replace the tracked results).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from vega_core.planners.bench import machine_info, run_sweep

CHILD = """
import time, json
t0 = time.perf_counter()
from vega_core.graph import load_region
from vega_core.planners.api import plan_places
g = load_region('us', quiet=True)
t1 = time.perf_counter()
out = {'graph_load_s': t1 - t0}
for name in ('astar', 'optimal', 'dijkstra'):
    runs = [plan_places(g, 'San Francisco', 'New York', planner=name).planning_s for _ in range(4)]
    out[name] = {'first_s': runs[0], 'warm_s': sorted(runs[1:])[1]}
print(json.dumps(out))
"""


def jit_timings() -> dict:
    """SF->NY planning time in a fresh process with an empty numba cache (cold: compiles) and again with
    the cache just written (warm start: loads machine code)."""
    res = {"machine": machine_info()}
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        for label in ("cold_cache", "warm_cache"):
            p = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
            res[label] = json.loads(p.stdout.strip().splitlines()[-1])
    return res


def random_routes(n: int = 15, seed: int = 1, region: str = "us") -> dict:
    """``n`` random node pairs with random initial SoC (10-90 %): every planner's feasibility and total
    time, and the time-optimal search with 5 % vs 1 % SoC bins (how far the binned optimum is from a
    finer one)."""
    import numpy as np
    from rich.progress import track

    from vega_core.graph import load_region
    from vega_core.planners.api import plan
    from vega_core.planners.astar import SearchConfig, search
    from vega_core.planners.trip import PlanOptions

    g = load_region(region, quiet=True)
    rng = np.random.default_rng(seed)
    rows = []
    for _ in track(range(n), description=f"random {region} routes"):
        a, b = (int(x) for x in rng.integers(g.n_nodes, size=2))
        if a == b:
            continue
        o = PlanOptions(initial_soc_pct=float(rng.uniform(10, 90)))
        row = {"start": a, "goal": b, "soc": o.initial_soc_pct}
        for name in ("astar", "optimal", "dijkstra"):
            t = plan(g, a, b, name, options=o)
            row[name] = {"feasible": t.feasible, "total_h": t.metrics()["total_h"], "planning_s": t.planning_s,
                         "distance_km": t.metrics()["distance_km"], "stops": t.metrics()["charging_stops"]}
        if row["optimal"]["feasible"]:
            row["optimal_q1_cost_h"] = search(g, a, b, None, o, SearchConfig(w_e=0.0, soc_bin_pct=1.0)).cost
        rows.append(row)
    feas = [r for r in rows if r["optimal"]["feasible"]]
    gap_q1 = [r["optimal"]["total_h"] / r["optimal_q1_cost_h"] - 1 for r in feas]
    gap_astar = [r["astar"]["total_h"] / r["optimal"]["total_h"] - 1 for r in feas if r["astar"]["feasible"]]
    summary = {"routes": len(rows), "feasible": {k: sum(r[k]["feasible"] for r in rows)
                                                  for k in ("astar", "optimal", "dijkstra")},
               "optimal_q5_vs_q1_gap_max": max(gap_q1, default=0.0),
               "optimal_q5_vs_q1_gap_median": float(np.median(gap_q1)) if gap_q1 else 0.0,
               "astar_minus_optimal_total_rel_min": min(gap_astar, default=0.0),
               "astar_planning_s_median": float(np.median([r["astar"]["planning_s"] for r in rows])),
               "optimal_planning_s_median": float(np.median([r["optimal"]["planning_s"] for r in rows])),
               "dijkstra_planning_s_median": float(np.median([r["dijkstra"]["planning_s"] for r in rows]))}
    return {"machine": machine_info(), "region": region, "summary": summary, "rows": rows}


if __name__ == "__main__":
    from vega_core.paths import runs_dir

    out = Path(runs_dir(), "bench_planners")  # never the tracked results (benchmarks/results) by default
    out.mkdir(parents=True, exist_ok=True)
    jit = jit_timings()
    (out / "planners_jit.json").write_text(json.dumps(jit, indent=2))
    print(json.dumps(jit, indent=2))
    run_sweep(out_dir=out)  # w_e, overhead and bin-width tables (us + fr)
    rnd = random_routes()
    (out / "planners_random.json").write_text(json.dumps(rnd, indent=2))
    print(json.dumps(rnd["summary"], indent=2))
    print((out / "planners_sweep.md").read_text())
