"""The learned policy across vehicles: ``vega`` vs ``optimal`` on the same random pairs for several presets.

For each vehicle of ``--vehicles`` (any ``--vehicle`` name: preset key, model name, JSON file) every planner of
``--planners`` plans the ``--pairs`` random long pairs of ``benchmarks/bench_agent.py`` in ``--region`` (same
sampler, seed and distance range, per-region defaults included: ``--region fr`` / ``jp`` are the zero-shot sets
of ``ZERO_SHOT_SEEDS``, 300-1200 km; the pairs are drawn once, with the paper's Model 3, so every vehicle drives
the same trips) and
optionally the three named routes. Per vehicle: success rate, mean stops, gap of total time to ``optimal``
(mean, median, worst) and planning time.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_vehicles_agent.py [--pairs 50] \
        [--vehicles "model 3" "ioniq 5" "f-150 lightning" "bolt ev" "lucid air"] [--setting default|paper] \
        [--region us|fr|jp] [--out benchmarks/results/agent_vehicles_us.json]

Writes ``$VEGA_CACHE/runs/bench_agent/agent-vehicles-<setting>.json`` and ``.md`` unless ``--out`` names the file
(the tracked ones: ``benchmarks/results/agent_vehicles_{us,fr,jp}``, ``agent_vehicles_us_failure_finders``,
``agent_vehicles_jp_optimal``; see ``benchmarks/results/README.md``).
The full run (5 vehicles x 50 pairs x 2 planners) takes tens of minutes on a 2-core machine; ``--pairs 2`` is a
smoke test.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_agent import (  # noqa: E402
    NAMED,
    PAIR_DEFAULTS,
    Reference,
    benchmark_pairs,
    failures,
    machine,
    pair_defaults,
    pair_record,
    run_one,
    set_time_limit,
    setting_options,
    summarise,
    write_results,
)

from vega_core.graph import load_region  # noqa: E402
from vega_core.vehicles.load import load_vehicle  # noqa: E402

#: five very different presets (issue 12): a sedan, a crossover, a pickup, a small hatch, a long-range sedan
DEFAULT_VEHICLES = ("model 3", "ioniq 5", "f-150 lightning", "bolt ev", "lucid air")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", nargs="+", default=list(DEFAULT_VEHICLES), help="vehicle names or files")
    ap.add_argument("--pairs", type=int, default=50, help="random long pairs in --region (default 50)")
    ap.add_argument("--region", choices=tuple(PAIR_DEFAULTS), default="us",
                    help="region of the random pairs (default us; fr / jp: the zero-shot sets)")
    ap.add_argument("--min-km", type=float, default=None, help="default: 500 (us), 300 (fr, jp)")
    ap.add_argument("--max-km", type=float, default=None, help="default: 3000 (us), 1200 (fr, jp)")
    ap.add_argument("--seed", type=int, default=None, help="pair seed (default: bench_agent's for the region)")
    ap.add_argument("--planners", nargs="+", default=["vega", "optimal"])
    ap.add_argument("--named", action="store_true", help="also SF-NY / Paris-Toulouse / Tokyo-Fukuoka")
    ap.add_argument("--setting", choices=("default", "flat", "paper"), default="default")
    ap.add_argument("--policy", help="policy checkpoint (default: the shipped one / $VEGA_POLICY)")
    ap.add_argument("--out", help="output JSON (default $VEGA_CACHE/runs/bench_agent/agent-vehicles-SETTING.json)")
    ap.add_argument("--reference", nargs="+", help="earlier result JSON files whose 'optimal' rows are reused where "
                                                    "vehicle, options and endpoints match (bench_agent.Reference)")
    ap.add_argument("--time-limit", type=float, default=None,
                    help="seconds an exact search (optimal, astar) may take per trip; beyond, the trip has no "
                         "result for it and no gap (default: no limit)")
    a = ap.parse_args(argv)
    set_time_limit(a.time_limit)
    a.min_km, a.max_km, a.seed = pair_defaults(a.region, a.min_km, a.max_km, a.seed)
    ref = Reference(a.reference)
    if a.policy:
        os.environ["VEGA_POLICY"] = a.policy
    from dataclasses import asdict

    from rich.progress import Progress

    from vega_core.paths import runs_dir
    from vega_core.rl.policy_planner import policy_path

    opts = setting_options(a.setting)
    vehicles = [load_vehicle(v) for v in a.vehicles]
    out = Path(a.out) if a.out else runs_dir() / "bench_agent" / f"agent-vehicles-{a.setting}.json"
    g = load_region(a.region, chargers=opts.chargers)
    draw: dict = {}
    pairs = benchmark_pairs(g, a.pairs, a.min_km, a.max_km, a.seed, stats=draw)
    result: dict = {"machine": machine(),
                    "policy": str(policy_path()), "planners": a.planners, "setting": a.setting,
                    "options": asdict(opts), "pairs": {"region": a.region, "n": a.pairs, "min_km": a.min_km,
                                                       "max_km": a.max_km, "seed": a.seed,
                                                       "redraws": draw.get("redraws", 0)}, "vehicles": {}}
    with Progress() as bar:
        task = bar.add_task("vehicles x pairs", total=len(vehicles) * (len(pairs) + (len(NAMED) if a.named else 0)))
        for spec, vp in zip(a.vehicles, vehicles, strict=True):
            rows, named = [], {}
            for s, t, d in pairs:
                row = {p: ref.run(g, p, s, t, vp, opts) for p in a.planners}
                row["pair"] = pair_record(g, s, t, d, row, vp, opts)
                rows.append(row)
                bar.advance(task)
            if a.named:
                for key, region, (la1, lo1), (la2, lo2) in NAMED:
                    gr = load_region(region, chargers=opts.chargers)
                    s, _ = gr.nearest_node(la1, lo1)
                    t, _ = gr.nearest_node(la2, lo2)
                    named[key] = {p: run_one(gr, p, s, t, vp, opts) for p in a.planners}
                    bar.advance(task)
            summary = summarise(rows, a.planners) if rows else {}
            if "vega" in summary:  # (summarise gives gap_optimal_max)
                summary["vega"]["failures"] = failures(rows, "vega")
            result["vehicles"][vp.name] = {"spec": spec, "battery_kwh": vp.battery_kwh, "dc_max_kw": vp.dc_max_kw,
                                           "summary": summary, "named": named, "rows": rows}
            print(vp.name, json.dumps(summary.get("vega", {}), default=str))
            result["reused_rows"] = ref.hits
            write_results(out, result, markdown)  # after every vehicle: a long run keeps what it has
    return 0


def markdown(r: dict) -> str:
    def pct(x):
        return "-" if x is None else f"{100 * x:+.1f}%"

    def count(x):
        if "arrived" not in x:
            return ""
        plan = (f"; {x['arrived_with_a_plan']}/{x['with_a_plan']} with a plan"
                if x.get("with_a_plan", x["n"]) < x["n"] else "")
        return f" ({x['arrived']}/{x['n']}{plan})"

    lines = [f"# The learned policy across vehicles\n\npolicy `{r['policy']}`, setting `{r['setting']}`, "
             f"{r['pairs']['n']} random {r['pairs'].get('region', 'us').upper()} pairs "
             f"({r['pairs']['min_km']:g}-{r['pairs']['max_km']:g} km, seed "
             f"{r['pairs']['seed']}), machine {r['machine']}\n",
             "| vehicle | battery kWh | DC kW | `vega` success | mean gap to `optimal` | median | worst | trips with a gap "
             "| `optimal` success | `optimal` over the time limit |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, v in r["vehicles"].items():
        sv, so = v["summary"].get("vega", {}), v["summary"].get("optimal", {})
        lines.append(f"| {name} | {v['battery_kwh']:g} | {v['dc_max_kw'] or '-'} | "
                     f"{100 * sv.get('success_rate', float('nan')):.0f}%{count(sv)} | {pct(sv.get('gap_optimal_mean'))} | "
                     f"{pct(sv.get('gap_optimal_median'))} | {pct(sv.get('gap_optimal_max'))} | "
                     f"{sv.get('gap_optimal_n', '-')} | {100 * so.get('success_rate', float('nan')):.0f}% | "
                     f"{so.get('timed_out', 0)} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
