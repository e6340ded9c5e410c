"""Benchmark the VEGA policy planners against ``astar`` and the exact ``optimal`` (same graph, vehicle, options).

Routes: SF->NY (us), Paris->Toulouse (fr, zero-shot), Tokyo->Fukuoka (jp, zero-shot) and ``--pairs`` random
long pairs in ``--region`` (haversine distance uniform in [--min-km, --max-km], inside the region's giant
component, fixed seed). ``--region us`` (the default: 500-3000 km, seed 0) gives the 50 benchmark pairs;
``--region fr`` / ``--region jp`` (300-1200 km, seeds :data:`ZERO_SHOT_SEEDS`, fixed before any training on
them) the zero-shot evaluation sets: the policy is trained on the US only.
For each trip: feasibility, total time, stops, min SoC (from the shared simulator's re-simulation) and
planning time; gaps are ``total_h / total_h(reference) - 1`` on trips where both are feasible.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_agent.py [--pairs 50] [--policy FILE] \
        [--region us|fr|jp] [--setting default|flat|paper] [--out benchmarks/results/agent_us.json]

    # zero-shot sets (30 pairs each, 300-1200 km, seeds ZERO_SHOT_SEEDS)
    .venv/bin/python benchmarks/bench_agent.py --region fr --pairs 30 --no-named \
        --planners vega vega-norepair vega-raw optimal --out benchmarks/results/agent_fr.json

``--setting default`` (the default) runs every planner under the realistic defaults (``PlanOptions()``: 10 %
reserve and arrival, 5 min per stop, site power, the most recent charger list, grade-aware energy);
``--setting flat`` the same on flat roads; ``--setting paper`` under ``PlanOptions.paper()``. Writes ``$VEGA_CACHE/runs/bench_agent/agent-<setting>.json`` and ``.md`` unless
``--out`` names the file (pass ``benchmarks/results/agent_us.json``, ``agent_fr.json``, ``agent_jp.json``,
``agent_us_paper.json`` or ``agent_us_failure_finders.json`` to replace the tracked results: see
``benchmarks/results/README.md``).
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

from _results import write_json_md  # noqa: E402  (benchmarks/, beside this script)

from vega_core.graph import load_region  # noqa: E402
from vega_core.planners.registry import get_planner  # noqa: E402
from vega_core.planners.trip import PlanOptions  # noqa: E402
from vega_core.vehicles.load import load_vehicle  # noqa: E402

NAMED = (("sf-ny", "us", (37.7749, -122.4194), (40.7128, -74.0060)),
         ("paris-toulouse", "fr", (48.8566, 2.3522), (43.6047, 1.4442)),
         ("tokyo-fukuoka", "jp", (35.6812, 139.7671), (33.5902, 130.4017)))


#: planners :data:`TIME_LIMIT_S` applies to (the exact searches, whose label count can explode on a few trips)
LIMITED_PLANNERS = ("optimal", "astar")
#: ``--time-limit``: seconds an exact search may take before its row records "no result" (None: no limit)
TIME_LIMIT_S: float | None = None


def run_one(graph, planner: str, s: int, g: int, vp, opts) -> dict:
    """One trip of ``planner`` as a result row; an exact search over :data:`TIME_LIMIT_S` runs in a forked process
    and is stopped there (its row: not feasible, ``"timed_out": True``, so no gap is taken on that trip)."""
    if TIME_LIMIT_S is not None and planner in LIMITED_PLANNERS:
        return _run_limited(graph, planner, s, g, vp, opts, float(TIME_LIMIT_S))
    return _run_row(graph, planner, s, g, vp, opts)


def _run_limited(graph, planner: str, s: int, g: int, vp, opts, limit_s: float) -> dict:
    import multiprocessing as mp

    ctx = mp.get_context("fork")  # the child shares the loaded graph
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=lambda: send.send(_run_row(graph, planner, s, g, vp, opts)), daemon=True)
    t0 = time.perf_counter()
    proc.start()
    row = recv.recv() if recv.poll(limit_s) else None
    proc.join(1.0)
    if proc.is_alive():
        proc.kill()
        proc.join()
    if row is None:
        return {"feasible": False, "timed_out": True, "planning_s": time.perf_counter() - t0,
                "reason": f"{planner} did not finish within the {limit_s:g} s time limit (no result on this trip)"}
    return row


def _run_row(graph, planner: str, s: int, g: int, vp, opts) -> dict:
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
            "min_soc_pct": m["min_soc_pct"], "arrival_soc_pct": m["arrival_soc_pct"], "planning_s": m["planning_s"], "decisions": trip.options.get("decisions"),
            "corridor": trip.options.get("corridor")}


def set_time_limit(seconds: float | None) -> None:
    """``--time-limit``: the exact searches' limit per trip (None: none)."""
    global TIME_LIMIT_S
    if seconds is not None and not seconds > 0:
        raise SystemExit(f"--time-limit must be > 0 seconds (got {seconds})")
    TIME_LIMIT_S = None if seconds is None else float(seconds)


class Reference:
    """Rows of earlier result files (this script's or ``bench_vehicles_agent.py``'s) reused for ``planners`` whose
    code and inputs have not changed, so that a policy benchmark does not re-run hours of exact searches.

    A row is reused only when the vehicle name, every trip option and both endpoints' coordinates (5 decimals, so a
    rebuilt graph whose node ids moved does not match) are the same; everything else is planned again. Reused
    rows carry ``"reused_from"``.
    """

    def __init__(self, paths: list[str] | None, planners: tuple[str, ...] = ("optimal",)) -> None:
        self.rows: dict[tuple, dict] = {}
        self.planners = tuple(planners)
        self.hits = 0
        for path in paths or []:
            r = json.loads(Path(path).read_text())
            opts = _opts_key(r.get("options") or {})
            groups = [(v, d.get("rows", [])) for v, d in r.get("vehicles", {}).items()]
            if "pairs" in r and isinstance(r["pairs"], dict) and r["pairs"].get("rows"):
                groups.append((load_vehicle("model3-pino").name, r["pairs"]["rows"]))  # bench_agent: the paper's car
            for vname, rows in groups:
                for row in rows:
                    pr = row.get("pair", {})
                    if "start_latlon" not in pr:
                        continue
                    for p in self.planners:
                        if p in row:
                            key = (p, vname, opts, tuple(pr["start_latlon"]), tuple(pr["goal_latlon"]))
                            self.rows[key] = {**row[p], "reused_from": str(path)}

    def run(self, graph, planner: str, s: int, g: int, vp, opts) -> dict:
        """The reused row when there is one, else :func:`run_one`."""
        from dataclasses import asdict

        if planner in self.planners:
            key = (planner, vp.name, _opts_key(asdict(opts)), tuple(node_latlon(graph, s)),
                   tuple(node_latlon(graph, g)))
            hit = self.rows.get(key)
            if hit is not None:
                self.hits += 1
                return dict(hit)
        return run_one(graph, planner, s, g, vp, opts)


def _opts_key(d: dict) -> str:
    return json.dumps(d, sort_keys=True, default=str)


#: the trip options of ``--setting``
SETTINGS = {"default": PlanOptions, "flat": lambda: PlanOptions(terrain=False), "paper": PlanOptions.paper}


def setting_options(name: str) -> PlanOptions:
    """The PlanOptions of a ``--setting`` name (``default``, ``flat``, ``paper``)."""
    return SETTINGS[name]()


#: seeds of the zero-shot random-pair sets (fr / jp), chosen before any training on them and distinct from every
#: seed used for training or tuning (training 1 and its environments 1000-1015, benchmark 0, tuning 7 / 123,
#: failure-finding 31 / 47 / 500 / 1001 / 1002): never tune on these pairs
ZERO_SHOT_SEEDS = {"fr": 1501, "jp": 1502}

#: per-region defaults of the random pairs: (min_km, max_km, seed)
PAIR_DEFAULTS = {"us": (500.0, 3000.0, 0), "fr": (300.0, 1200.0, ZERO_SHOT_SEEDS["fr"]),
                 "jp": (300.0, 1200.0, ZERO_SHOT_SEEDS["jp"])}


def pair_defaults(region: str, min_km: float | None = None, max_km: float | None = None,
                  seed: int | None = None) -> tuple[float, float, int]:
    """``(min_km, max_km, seed)`` of the random pairs of ``region``, explicit values (not None) winning."""
    d_min, d_max, d_seed = PAIR_DEFAULTS[region]
    return (d_min if min_km is None else float(min_km), d_max if max_km is None else float(max_km),
            d_seed if seed is None else int(seed))


def machine() -> dict:
    return {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()}


def benchmark_pairs(graph, n: int, min_km: float, max_km: float, seed: int, stats: dict | None = None,
                    max_redraws: int = 1000) -> list[tuple[int, int, float]]:
    """The ``n`` random long pairs ``(start, goal, d_km)`` of the benchmark: straight-line distance uniform in
    ``[min_km, max_km]``, inside the giant component (sampled with the paper's Model 3 tables), seed ``seed``.

    A distance the region cannot hold (France's giant component spans about 1,050 km: no pair at 1,150 km +-10 %)
    is drawn again from the same generator, so the pairs stay a function of the seed; ``stats["redraws"]``
    counts them (none in the US: its draws are those of the tracked results).
    """
    from vega_core.rl.curriculum import PairSampler
    from vega_core.rl.policy_planner import get_tables

    sampler = PairSampler(get_tables(graph, load_vehicle("model3-pino")))
    rng = np.random.default_rng(seed)
    out, redraws = [], 0
    for _ in range(n):
        while True:
            d = float(rng.uniform(min_km, max_km))
            try:
                s, t = sampler.sample(rng, d, 0.1)
                break
            except ValueError:
                redraws += 1
                if redraws > max_redraws:
                    raise ValueError(f"region {graph.region!r} has almost no pairs in {min_km:g}-{max_km:g} km: "
                                     f"lower --max-km") from None
        out.append((s, t, d))
    if stats is not None:
        stats["redraws"] = redraws
    return out


def node_latlon(graph, node: int) -> list[float]:
    """``[lat, lon]`` of a node (5 decimals), to find a pair on a map."""
    return [round(float(graph.lat_deg[node]), 5), round(float(graph.lon_deg[node]), 5)]


def pair_record(graph, s: int, t: int, d_km: float, row: dict, vp, opts) -> dict:
    """The ``"pair"`` entry of a result row; where a planner of the row did not arrive, also ``plan_exists``:
    whether any plan keeps the reserve and the arrival minimum (:func:`~vega_core.planners.road_paths.rescue_path`,
    exact: the path of the highest charge), so that a failure on a trip with no plan is told apart."""
    out = {"start": s, "goal": t, "d_km": d_km, "start_latlon": node_latlon(graph, s), "goal_latlon": node_latlon(graph, t)}
    if any(isinstance(v, dict) and not v.get("feasible") and not v.get("timed_out") for v in row.values()):
        from vega_core.planners.road_paths import rescue_path
        from vega_core.planners.simulate import conditions

        g2, vp2 = conditions(graph, vp, opts)
        out["plan_exists"] = rescue_path(g2, vp2, opts, s, t) is not None
    return out


def failures(rows: list[dict], planner: str) -> list[dict]:
    """The pairs ``planner`` does not arrive on: index, pair and the planner's reason."""
    return [{"i": i, **r["pair"], "reason": r[planner].get("reason")} for i, r in enumerate(rows)
            if not r[planner].get("feasible")]


def worst_pairs(rows: list[dict], planners: list[str], k: int = 5) -> dict:
    """Per planner (not ``optimal``): the pairs it does not arrive on, then the ``k`` largest gaps to ``optimal``
    (none without it)."""
    out = {}
    for p in planners:
        if p == "optimal":
            continue
        fails = failures(rows, p)
        if "optimal" not in planners:
            out[p] = {"failures": fails, "largest_gaps": []}
            continue
        gaps = sorted(((gap(r[p], r["optimal"]), i) for i, r in enumerate(rows)),
                      key=lambda x: (x[0] is None, -(x[0] or 0.0)))
        top = [{"i": i, **rows[i]["pair"], "gap_optimal": x, "total_h": rows[i][p]["total_h"],
                "optimal_h": rows[i]["optimal"]["total_h"], "stops": rows[i][p]["stops"],
                "optimal_stops": rows[i]["optimal"]["stops"]} for x, i in gaps[:k] if x is not None]
        out[p] = {"failures": fails, "largest_gaps": top}
    return out


def write_results(out: Path, result: dict, markdown) -> None:
    """``out`` (JSON) and ``out`` with ``.md`` (``markdown(result)``)."""
    write_json_md(out, result, markdown(result))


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
        possible = [r for r in rows if r.get("pair", {}).get("plan_exists", True)]
        out[p] = {"n": len(res), "arrived": len(feas), "success_rate": len(feas) / len(res) if res else float("nan"),
                  "with_a_plan": len(possible), "arrived_with_a_plan": sum(1 for r in possible if r[p].get("feasible")),
                  "mean_stops": statistics.mean(x["stops"] for x in feas) if feas else None,
                  "gap_astar_mean": statistics.mean(gaps_a) if gaps_a else None,
                  "gap_astar_median": statistics.median(gaps_a) if gaps_a else None,
                  "gap_optimal_mean": statistics.mean(gaps_o) if gaps_o else None,
                  "gap_optimal_median": statistics.median(gaps_o) if gaps_o else None,
                  "gap_optimal_max": max(gaps_o) if gaps_o else None,
                  "gap_optimal_n": len(gaps_o),
                  "timed_out": sum(1 for x in res if x.get("timed_out")),
                  "planning_s_median": statistics.median(x["planning_s"] for x in res)}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=50, help="random long pairs in --region (default 50)")
    ap.add_argument("--region", choices=tuple(PAIR_DEFAULTS), default="us",
                    help="region of the random pairs (default us; fr / jp: the zero-shot sets)")
    ap.add_argument("--min-km", type=float, default=None, help="default: 500 (us), 300 (fr, jp)")
    ap.add_argument("--max-km", type=float, default=None, help="default: 3000 (us), 1200 (fr, jp)")
    ap.add_argument("--seed", type=int, default=None,
                    help=f"pair seed (default: 0 for us, {ZERO_SHOT_SEEDS} for the zero-shot sets)")
    ap.add_argument("--planners", nargs="+", default=["vega", "vega-noexit", "vega-noprogress", "vega-raw", "vega-paper", "vega-paper-guarded", "astar",
                                                    "optimal"])
    ap.add_argument("--policy", help="policy checkpoint (default: the shipped one / $VEGA_POLICY)")
    ap.add_argument("--no-named", action="store_true", help="skip SF-NY / Paris-Toulouse / Tokyo-Fukuoka")
    ap.add_argument("--setting", choices=("default", "flat", "paper"), default="default",
                    help="trip options: the realistic defaults (terrain on), the same on flat roads, or the "
                         "paper's setting (default: default)")
    ap.add_argument("--out", help="output JSON (default $VEGA_CACHE/runs/bench_agent/agent-SETTING.json)")
    ap.add_argument("--reference", nargs="+", help="earlier result JSON files whose 'optimal' rows are reused where "
                                                    "vehicle, options and endpoints match (see Reference)")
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
        g = load_region(a.region, chargers=opts.chargers)
        rows, draw = [], {}
        load0 = os.getloadavg()
        pairs = benchmark_pairs(g, a.pairs, a.min_km, a.max_km, a.seed, stats=draw)
        for s, t, d in track(pairs, description=f"random {a.region} pairs"):
            row = {p: ref.run(g, p, s, t, vp, opts) for p in a.planners}
            row["pair"] = pair_record(g, s, t, d, row, vp, opts)
            rows.append(row)
        result["pairs"] = {"region": a.region, "n": a.pairs, "min_km": a.min_km, "max_km": a.max_km, "seed": a.seed,
                           "charger_source": g.meta.get("charger_source"), "chargers": int(g.charger_node.size),
                           "load_before": load0, "load_after": os.getloadavg(),
                           "redraws": draw.get("redraws", 0), "reused_rows": ref.hits, "summary": summarise(rows, a.planners),
                           "worst": worst_pairs(rows, a.planners), "rows": rows}
        print(json.dumps(result["pairs"]["summary"], indent=1))
    write_results(out, result, markdown)
    return 0


def _plan_note(x: dict) -> str:
    return {True: "; a plan exists", False: "; no plan exists"}.get(x.get("plan_exists"), "")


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
        pr = r["pairs"]
        region = pr.get("region", "us")
        lines.append(f"\n## {pr['n']} random {region.upper()} pairs "
                     f"({pr['min_km']:.0f}-{pr['max_km']:.0f} km, seed {pr['seed']})\n")
        if pr.get("charger_source"):
            lines.append(f"chargers `{pr['charger_source']}` ({pr['chargers']:,} sites); load average before "
                         f"{pr['load_before'][0]:.2f}, after {pr['load_after'][0]:.2f}\n")
        lines.append("| planner | success | mean stops | gap vs astar (mean / median) | gap vs optimal (mean / median / max) | plan s (median) |")
        lines.append("|---|---|---|---|---|---|")
        for p, x in s.items():
            f = lambda v, fmt="{:+.1%}": "-" if v is None else fmt.format(v)  # noqa: E731
            arrived = f" ({x['arrived']}/{x['n']})" if "arrived" in x else ""
            if x.get("timed_out"):
                arrived += f", {x['timed_out']} over the time limit"
            if x.get("with_a_plan", x["n"]) < x["n"]:
                arrived += f"; {x['arrived_with_a_plan']}/{x['with_a_plan']} of the trips with a plan"
            lines.append(f"| {p} | {x['success_rate']:.0%}{arrived} | {f(x['mean_stops'], '{:.1f}')} | "
                         f"{f(x['gap_astar_mean'])} / {f(x['gap_astar_median'])} | "
                         f"{f(x['gap_optimal_mean'])} / {f(x['gap_optimal_median'])} / {f(x.get('gap_optimal_max'))} | "
                         f"{x['planning_s_median']:.3f} |")
        for p, w in pr.get("worst", {}).items():
            lines.append(f"\n`{p}`: {len(w['failures'])} failure(s)"
                         + "".join(f"; pair {x['i']} ({x['start']} -> {x['goal']}, {x['d_km']:.0f} km"
                                   f"{_plan_note(x)}): {x['reason']}" for x in w["failures"]))
            if not w["largest_gaps"]:
                continue
            lines.append("\n| pair | start -> goal | km | gap | h | optimal h | stops | optimal stops |")
            lines.append("|---|---|---|---|---|---|---|---|")
            for x in w["largest_gaps"]:
                lines.append(f"| {x['i']} | {x['start']} -> {x['goal']} | {x['d_km']:.0f} | {x['gap_optimal']:+.1%} | "
                             f"{x['total_h']:.2f} | {x['optimal_h']:.2f} | {x['stops']} | {x['optimal_stops']} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
