"""Plan a fleet of random trips with several planners and compare them to the optimum (``vega batch`` API).

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python examples/batch_fleet.py --region fr --pairs 20 \\
        [--planners optimal astar dijkstra] [--workers 2] [--out fleet.parquet]
"""

from __future__ import annotations

import argparse
import statistics

from vega_core.batch import random_pairs, run_batch
from vega_core.graph import load_region


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--region", default="fr")
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--planners", nargs="+", default=["optimal", "astar", "dijkstra"])
    ap.add_argument("--workers", type=int, default=None, help="local processes (default: one per core)")
    ap.add_argument("--out", default=None, help="also write the table (.parquet, .csv or .jsonl; resumable)")
    a = ap.parse_args()

    pairs = random_pairs(load_region(a.region), a.pairs, seed=a.seed, min_km=100)
    res = run_batch(pairs, region=a.region, planners=a.planners, workers=a.workers, out=a.out, progress=True)
    print(res.summary())
    best = {r["pair_id"]: r["total_h"] for r in res.rows if r["planner"] == "optimal" and r["status"] == "feasible"}
    for planner in a.planners:
        rows = [r for r in res.rows if r["planner"] == planner]
        ok = [r for r in rows if r["status"] == "feasible"]
        gaps = [100 * (r["total_h"] / best[r["pair_id"]] - 1) for r in ok if r["pair_id"] in best]
        gap = f"gap to optimal: median {statistics.median(gaps):+.1f} %" if gaps else "no common feasible pairs"
        print(f"{planner:10s} {len(ok):3d}/{len(rows)} arrive; {gap}; "
              f"planning median {statistics.median(r['planning_s'] for r in ok) if ok else float('nan'):.3f} s")


if __name__ == "__main__":
    main()
