"""Benchmark the VEGA policy planners against ``astar`` and the exact ``optimal`` (same graph, vehicle, options).

Routes: SF->NY (us), Paris->Toulouse (fr, zero-shot), Tokyo->Fukuoka (jp, zero-shot) and ``--pairs`` random
long US pairs (haversine distance uniform in [--min-km, --max-km], inside the giant component, fixed seed).
For each trip: feasibility, total time, stops, min SoC (from the shared simulator's re-simulation) and
planning time; gaps are ``total_h / total_h(reference) - 1`` on trips where both are feasible.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_agent.py [--pairs 50] [--policy FILE] \
        [--setting default|flat|paper] [--out benchmarks/results/agent.json]

``--setting default`` (the default) runs every planner under the realistic defaults (``PlanOptions()``: 10 %
reserve and arrival, 5 min per stop, site power, the most recent charger list, grade-aware energy);
``--setting flat`` the same on flat roads; ``--setting paper`` under ``PlanOptions.paper()``. Writes ``$VEGA_CACHE/runs/bench_agent/agent-<setting>.json`` and ``.md`` unless
``--out`` names the file (pass ``benchmarks/results/agent.json`` to replace the tracked results).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from vega_core.energy.physics import load_vehicle  # noqa: E402
from vega_core.graph import load_region  # noqa: E402
from vega_core.planners.registry import get_planner  # noqa: E402
from vega_core.planners.trip import PlanOptions  # noqa: E402

NAMED = (("sf-ny", "us", (37.7749, -122.4194), (40.7128, -74.0060)),
         ("paris-toulouse", "fr", (48.8566, 2.3522), (43.6047, 1.4442)),
         ("tokyo-fukuoka", "jp", (35.6812, 139.7671), (33.5902, 130.4017)))


def run_one(graph, planner: str, s: int, g: int, vp, opts) -> dict:
    t0 = time.perf_counter()
    try:
        trip = get_planner(planner).fn(graph, s, g, vp, opts)
    except (ValueError, RuntimeError) as exc:
        return {"feasible": False, "reason": str(exc), "planning_s": time.perf_counter() - t0}
    m = trip.metrics()
    socs = [trip.initial_soc_pct] + [st.soc_pct for st in trip.steps]
    ok = bool(trip.feasible and trip.nodes[-1] == g and min(socs) > 0.0)  # the trip checks reserve and arrival
    return {"feasible": ok, "reason": trip.reason, "total_h": m["total_h"], "driving_h": m["driving_h"],
            "charging_h": m["charging_h"], "stops": m["charging_stops"], "distance_km": m["distance_km"],
            "min_soc_pct": m["min_soc_pct"], "arrival_soc_pct": m["arrival_soc_pct"], "planning_s": m["planning_s"], "decisions": trip.options.get("decisions")}


#: the trip options of ``--setting``
SETTINGS = {"default": PlanOptions, "flat": lambda: PlanOptions(terrain=False), "paper": PlanOptions.paper}


def setting_options(name: str) -> PlanOptions:
    """The PlanOptions of a ``--setting`` name (``default``, ``flat``, ``paper``)."""
    return SETTINGS[name]()


def machine() -> dict:
    return {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()}


def benchmark_pairs(graph, n: int, min_km: float, max_km: float, seed: int) -> list[tuple[int, int, float]]:
    """The ``n`` random long pairs ``(start, goal, d_km)`` of the benchmark: straight-line distance uniform in
    ``[min_km, max_km]``, inside the giant component (sampled with the paper's Model 3 tables), seed ``seed``."""
    from vega_core.rl.curriculum import PairSampler
    from vega_core.rl.policy_planner import get_tables

    sampler = PairSampler(get_tables(graph, load_vehicle("model3-pino")))
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        d = float(rng.uniform(min_km, max_km))
        s, t = sampler.sample(rng, d, 0.1)
        out.append((s, t, d))
    return out


def write_results(out: Path, result: dict, markdown) -> None:
    """``out`` (JSON) and ``out`` with ``.md`` (``markdown(result)``)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1, default=str))
    out.with_suffix(".md").write_text(markdown(result))
    print(f"wrote {out}")


def gap(a: dict, ref: dict) -> float | None:
    if a.get("feasible") and ref.get("feasible") and ref["total_h"] > 0:
        return a["total_h"] / ref["total_h"] - 1.0
    return None


def summarise(rows: list[dict], planners: list[str]) -> dict:
    out = {}
    for p in planners:
        res = [r[p] for r in rows]
        gaps_a = [x for x in (gap(r[p], r["astar"]) for r in rows) if x is not None] if "astar" in planners else []
        gaps_o = [x for x in (gap(r[p], r["optimal"]) for r in rows) if x is not None] \
            if "optimal" in planners else []
        feas = [x for x in res if x.get("feasible")]
        out[p] = {"n": len(res), "success_rate": len(feas) / len(res) if res else float("nan"),
                  "mean_stops": statistics.mean(x["stops"] for x in feas) if feas else None,
                  "gap_astar_mean": statistics.mean(gaps_a) if gaps_a else None,
                  "gap_astar_median": statistics.median(gaps_a) if gaps_a else None,
                  "gap_optimal_mean": statistics.mean(gaps_o) if gaps_o else None,
                  "gap_optimal_median": statistics.median(gaps_o) if gaps_o else None,
                  "planning_s_median": statistics.median(x["planning_s"] for x in res)}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=50, help="random long US pairs (default 50)")
    ap.add_argument("--min-km", type=float, default=500.0)
    ap.add_argument("--max-km", type=float, default=3000.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--planners", nargs="+", default=["vega", "vega-noexit", "vega-noprogress", "vega-raw", "vega-paper", "vega-paper-guarded", "astar",
                                                    "optimal"])
    ap.add_argument("--policy", help="policy checkpoint (default: the shipped one / $VEGA_POLICY)")
    ap.add_argument("--no-named", action="store_true", help="skip SF-NY / Paris-Toulouse / Tokyo-Fukuoka")
    ap.add_argument("--setting", choices=("default", "flat", "paper"), default="default",
                    help="trip options: the realistic defaults (terrain on), the same on flat roads, or the "
                         "paper's setting (default: default)")
    ap.add_argument("--out", help="output JSON (default $VEGA_CACHE/runs/bench_agent/agent-SETTING.json)")
    a = ap.parse_args(argv)
    if a.policy:
        os.environ["VEGA_POLICY"] = a.policy
    from dataclasses import asdict

    from rich.progress import track

    from vega_core.paths import runs_dir
    from vega_core.rl.policy_planner import policy_path

    vp = load_vehicle("model3-pino")
    opts = setting_options(a.setting)
    out = Path(a.out) if a.out else runs_dir() / "bench_agent" / f"agent-{a.setting}.json"
    result: dict = {"machine": machine(),
                    "policy": str(policy_path()), "planners": a.planners, "setting": a.setting,
                    "options": asdict(opts), "named": {}, "pairs": {}}
    if not a.no_named:
        for key, region, (la1, lo1), (la2, lo2) in NAMED:
            g = load_region(region, chargers=opts.chargers)
            s, _ = g.nearest_node(la1, lo1)
            t, _ = g.nearest_node(la2, lo2)
            row = {p: run_one(g, p, s, t, vp, opts) for p in a.planners}
            # warm re-run of the policy planners for the planning time (first call builds per-graph tables)
            for p in a.planners:
                if p.startswith("vega") and row[p].get("planning_s") is not None:
                    row[p]["first_call_s"] = row[p]["planning_s"]
                    row[p]["planning_s"] = run_one(g, p, s, t, vp, opts)["planning_s"]
            for p in a.planners:
                if "astar" in row:
                    row[p]["gap_astar"] = gap(row[p], row["astar"])
                if "optimal" in row:
                    row[p]["gap_optimal"] = gap(row[p], row["optimal"])
            result["named"][key] = row
            print(key, json.dumps({p: {k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items()
                                       if k in ("feasible", "total_h", "stops", "min_soc_pct", "planning_s",
                                                "gap_astar", "gap_optimal")} for p, r in row.items()}))
    if a.pairs > 0:
        g = load_region("us", chargers=opts.chargers)
        rows = []
        for s, t, d in track(benchmark_pairs(g, a.pairs, a.min_km, a.max_km, a.seed), description="random US pairs"):
            row = {p: run_one(g, p, s, t, vp, opts) for p in a.planners}
            row["pair"] = {"start": s, "goal": t, "d_km": d}
            rows.append(row)
        result["pairs"] = {"n": a.pairs, "min_km": a.min_km, "max_km": a.max_km, "seed": a.seed,
                           "summary": summarise(rows, a.planners), "rows": rows}
        print(json.dumps(result["pairs"]["summary"], indent=1))
    write_results(out, result, markdown)
    return 0


def markdown(r: dict) -> str:
    lines = [f"# VEGA agent benchmark\n\npolicy `{r['policy']}`, machine {r['machine']}, setting "
             f"`{r.get('setting', 'paper')}`: {r.get('options')}\n"]
    if r["named"]:
        lines.append("| route | planner | feasible | total h | stops | min SoC % | plan s | gap vs astar | gap vs optimal |")
        lines.append("|---|---|---|---|---|---|---|---|---|")
        for k, row in r["named"].items():
            for p, x in row.items():
                f = lambda v, fmt="{:.2f}": "-" if v is None else fmt.format(v)  # noqa: E731
                lines.append(f"| {k} | {p} | {x.get('feasible')} | {f(x.get('total_h'))} | {x.get('stops', '-')} | "
                             f"{f(x.get('min_soc_pct'))} | {f(x.get('planning_s'), '{:.3f}')} | "
                             f"{f(x.get('gap_astar'), '{:+.1%}')} | {f(x.get('gap_optimal'), '{:+.1%}')} |")
    if r["pairs"]:
        s = r["pairs"]["summary"]
        lines.append(f"\n## {r['pairs']['n']} random US pairs ({r['pairs']['min_km']:.0f}-{r['pairs']['max_km']:.0f} km)\n")
        lines.append("| planner | success | mean stops | gap vs astar (mean / median) | gap vs optimal (mean / median) | plan s (median) |")
        lines.append("|---|---|---|---|---|---|")
        for p, x in s.items():
            f = lambda v, fmt="{:+.1%}": "-" if v is None else fmt.format(v)  # noqa: E731
            lines.append(f"| {p} | {x['success_rate']:.0%} | {f(x['mean_stops'], '{:.1f}')} | "
                         f"{f(x['gap_astar_mean'])} / {f(x['gap_astar_median'])} | "
                         f"{f(x['gap_optimal_mean'])} / {f(x['gap_optimal_median'])} | {x['planning_s_median']:.3f} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
