"""Exactness fuzz of the ``optimal`` planner (issue 16): seeded random pairs with random SoC, reserve, cap
and overhead; every planner runs on every case and ``optimal`` must never be infeasible where another
arrives, nor slower than another by more than 0.1 % in total time.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_exact_fuzz.py --pairs 500 --out benchmarks/results

Without ``--out`` the JSON / Markdown go to a temporary folder (printed), so tracked results are only
replaced on request.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from dataclasses import asdict
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--region", default="us")
    ap.add_argument("--pairs", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--min-km", type=float, default=100.0)
    ap.add_argument("--max-km", type=float, default=3000.0)
    ap.add_argument("--planners", nargs="+", default=["optimal", "astar", "dijkstra", "vega"])
    ap.add_argument("--out", help="output folder (default: a new temporary folder)")
    ap.add_argument("--log", help="append one progress line per case to this file")
    ap.add_argument("--part", default="0/1", metavar="K/N",
                    help="run only cases i with i %% N == K and write exact_fuzz.partK.json (run N of them in "
                         "parallel, then --merge)")
    ap.add_argument("--merge", type=int, metavar="N", help="merge exact_fuzz.part0..N-1.json in --out")
    args = ap.parse_args(argv)

    from rich.progress import track

    from vega_core.graph import load_region
    from vega_core.planners.bench import machine_info
    from vega_core.planners.fuzz import DEFAULT_TOL_REL, FuzzRow, random_cases, run_case, summarise

    planners = ["optimal"] + [p for p in args.planners if p != "optimal"]
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="vega-fuzz-"))
    out.mkdir(parents=True, exist_ok=True)
    g = load_region(args.region, quiet=True)
    cases = random_cases(g, args.pairs, seed=args.seed, min_km=args.min_km, max_km=args.max_km)
    k, n_parts = (int(x) for x in args.part.split("/"))
    if args.merge:
        parts = [json.loads((out / f"exact_fuzz.part{i}.json").read_text()) for i in range(args.merge)]
        by_i = {r["i"]: r for p in parts for r in p["rows"]}
        rows = []
        for i, c in enumerate(cases):
            r = by_i[i]
            rows.append(FuzzRow(c, r["results"], r["violations"]))
        wall = sum(p["wall_s"] for p in parts)
        load0 = tuple(max(p["load_before"][j] for p in parts) for j in range(3))
    else:
        run_case(g, cases[0], planners)  # warm the JIT caches
        load0 = os.getloadavg()
        t0 = time.perf_counter()
        mine = [(i, c) for i, c in enumerate(cases) if i % n_parts == k]
        part_rows = []
        for i, c in track(mine, description=f"fuzz {args.region} part {k}/{n_parts}"):
            t1 = time.perf_counter()
            r = run_case(g, c, planners)
            part_rows.append({"i": i, "results": r.results, "violations": r.violations})
            if args.log:
                with open(args.log, "a") as f:
                    f.write(f"{i} {time.perf_counter() - t1:.2f}s {r.results['optimal']} {r.violations}\n")
        wall = time.perf_counter() - t0
        if n_parts > 1:
            (out / f"exact_fuzz.part{k}.json").write_text(json.dumps(
                {"rows": part_rows, "wall_s": wall, "load_before": load0, "load_after": os.getloadavg()}))
            print(f"wrote {out / f'exact_fuzz.part{k}.json'}")
            return 0
        rows = [FuzzRow(cases[r["i"]], r["results"], r["violations"]) for r in part_rows]
    summary = summarise(rows, planners)
    summary.update({"region": args.region, "seed": args.seed, "pairs": args.pairs, "min_km": args.min_km,
                    "max_km": args.max_km, "tol_rel": DEFAULT_TOL_REL, "wall_s": wall,
                    "load_before": load0, "load_after": os.getloadavg(), "machine": machine_info()})
    detail = [{"case": {**asdict(r.case), "options": asdict(r.case.options)}, "results": r.results,
               "violations": r.violations} for r in rows]
    (out / "exact_fuzz.json").write_text(json.dumps({"summary": summary, "rows": detail}, indent=1))
    lines = [f"# Exactness fuzz: {args.pairs} random {args.region} pairs ({args.min_km:g}-{args.max_km:g} km), seed {args.seed}",
             "", "Random options per pair: reserve U(0,20) %, cap U(reserve+15,100) %, start SoC U(reserve,100) %, "
             "overhead 0 (25 %) or U(0,15) min, arrival minimum U(0,20) %, site power on in 75 % (the stations-as-nodes "
             "graph with the region's default charger list). Gap = planner total time / optimal - 1 on trips both "
             "complete.",
             "", f"**Violations** (optimal infeasible where another arrives, or slower by > {DEFAULT_TOL_REL:.1%}): "
             f"**{summary['violations']}**", "",
             "| planner | feasible | gap min | gap median | gap max | planning median (s) | planning max (s) |",
             "|---|---|---|---|---|---|---|"]
    for name, s in summary["planners"].items():
        def pct(v):
            return "" if v is None else f"{100 * v:+.3f} %"
        lines.append(f"| {name} | {s['feasible']}/{len(rows)} | {pct(s['gap_vs_optimal_min'])} | "
                     f"{pct(s['gap_vs_optimal_median'])} | {pct(s['gap_vs_optimal_max'])} | "
                     f"{s['planning_s_median']:.3f} | {s['planning_s_max']:.3f} |")
    lines += ["", f"Wall {wall:.0f} s (summed over parts); load average before {load0[0]:.2f}, after {os.getloadavg()[0]:.2f}; "
              f"{summary['machine']}"]
    bad = [(r.case, v) for r in rows for v in r.violations]
    if bad:
        lines += ["", "## Violations", ""] + [f"- {c.start}->{c.goal} {asdict(c.options)}: {v}" for c, v in bad[:50]]
    (out / "exact_fuzz.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {out / 'exact_fuzz.json'} and .md")
    return 0 if not bad else 1


if __name__ == "__main__":
    raise SystemExit(main())
