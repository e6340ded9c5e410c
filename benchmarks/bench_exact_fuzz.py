"""Exactness fuzz of the ``optimal`` planner (issue 16): seeded random pairs with random SoC, reserve, cap
and overhead; every planner runs on every case and ``optimal`` must never be infeasible where another
arrives, nor slower than another by more than 0.1 % in total time.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_exact_fuzz.py --pairs 500 --out benchmarks/results

Without ``--out`` the JSON / Markdown go to a new folder under ``$VEGA_CACHE/runs`` (printed), so tracked
results are only replaced on request.

The slow tail (low caps on long trips, no overhead) is drawn with ``--cap-range`` / ``--overhead``, which
redraw those options of every case (seeded; the reserve is kept at least 15 % below the cap), e.g.::

    .venv/bin/python benchmarks/bench_exact_fuzz.py --pairs 50 --seed 1 --min-km 1500 --cap-range 35 45 \
        --overhead 0 --planners optimal astar

The Markdown lists the five slowest cases (their options and planning times).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import asdict, replace
from pathlib import Path


def retune(cases, cap_range=None, overhead=None, seed: int = 0):
    """``cases`` with the cap redrawn U(``cap_range``) and the overhead set to ``overhead`` (min), where given
    (seeded by ``seed``; the reserve is lowered to cap - 15 % where needed, the start SoC kept >= the reserve)."""
    import numpy as np

    if cap_range is None and overhead is None:
        return cases
    rng = np.random.default_rng(seed + 7919)
    out = []
    for c in cases:
        o = c.options
        if cap_range is not None:
            cap = round(float(rng.uniform(*cap_range)), 2)
            reserve = min(o.reserve_pct, round(cap - 15.0, 2))
            o = replace(o, charge_cap_pct=cap, reserve_pct=reserve, initial_soc_pct=max(o.initial_soc_pct, reserve))
        if overhead is not None:
            o = replace(o, stop_overhead_min=float(overhead))
        out.append(replace(c, options=o))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--region", default="us")
    ap.add_argument("--pairs", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--min-km", type=float, default=100.0)
    ap.add_argument("--max-km", type=float, default=3000.0)
    ap.add_argument("--planners", nargs="+", default=["optimal", "astar", "dijkstra", "vega"])
    ap.add_argument("--cap-range", type=float, nargs=2, metavar=("LO", "HI"),
                    help="redraw every case's charge cap U(LO, HI) %% (the slow tail: 35 45)")
    ap.add_argument("--overhead", type=float, help="set every case's stop overhead (min), e.g. 0")
    ap.add_argument("--out", help="output folder (default: a new folder under $VEGA_CACHE/runs)")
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
    from vega_core.paths import runs_dir

    out = Path(args.out) if args.out else runs_dir() / time.strftime("exact_fuzz-%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    g = load_region(args.region, quiet=True)
    cases = random_cases(g, args.pairs, seed=args.seed, min_km=args.min_km, max_km=args.max_km)
    cases = retune(cases, args.cap_range, args.overhead, args.seed)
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
                    "max_km": args.max_km, "cap_range": args.cap_range, "overhead": args.overhead,
                    "tol_rel": DEFAULT_TOL_REL, "wall_s": wall,
                    "load_before": load0, "load_after": os.getloadavg(), "machine": machine_info()})
    detail = [{"case": {**asdict(r.case), "options": asdict(r.case.options)}, "results": r.results,
               "violations": r.violations} for r in rows]
    (out / "exact_fuzz.json").write_text(json.dumps({"summary": summary, "rows": detail}, indent=1))
    lines = [f"# Exactness fuzz: {args.pairs} random {args.region} pairs ({args.min_km:g}-{args.max_km:g} km), seed {args.seed}",
             "", "Random options per pair: reserve U(0,20) %, cap U(reserve+15,100) %, start SoC U(reserve,100) %, "
             "overhead 0 (25 %) or U(0,15) min, arrival minimum U(0,20) %, site power on in 75 % (the stations-as-nodes "
             "graph with the region's default charger list). Gap = planner total time / optimal - 1 on trips both "
             "complete."
             + (f" Then redrawn: cap U({args.cap_range[0]:g},{args.cap_range[1]:g}) %" if args.cap_range else "")
             + (f"; overhead {args.overhead:g} min" if args.overhead is not None else ""),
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
    slow = sorted(rows, key=lambda r: -max(r.results[p]["planning_s"] for p in planners))[:5]
    lines += ["", "## Slowest cases", "", "| start -> goal | km | options | " + " | ".join(f"{p} (s)" for p in planners)
              + " |", "|---|---|---|" + "---|" * len(planners)]
    for r in slow:
        o = r.case.options
        opts = (f"SoC {o.initial_soc_pct:g}, reserve {o.reserve_pct:g}, cap {o.charge_cap_pct:g}, overhead "
                f"{o.stop_overhead_min:g} min, arrive {o.arrive_pct:g}, site power {'on' if o.site_power else 'off'}")
        lines.append(f"| {r.case.start} -> {r.case.goal} | {r.case.km:.0f} | {opts} | "
                     + " | ".join(f"{r.results[p]['planning_s']:.2f}" for p in planners) + " |")
    bad = [(r.case, v) for r in rows for v in r.violations]
    if bad:
        lines += ["", "## Violations", ""] + [f"- {c.start}->{c.goal} {asdict(c.options)}: {v}" for c, v in bad[:50]]
    (out / "exact_fuzz.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {out / 'exact_fuzz.json'} and .md")
    return 0 if not bad else 1


if __name__ == "__main__":
    raise SystemExit(main())
