"""France: every DC network (``--chargers all``: the IRVE registry's DC sites plus Tesla) against the Tesla
Superchargers only (``--chargers 2026``), side by side in one run on the same random pairs (issue 26, items 7
and 9).

**Speed** (item 7): ``--pairs`` random French pairs (300-1,000 km straight line,
:func:`vega_core.batch.pairs.random_pairs` on the Tesla-only graph's road nodes, fixed ``--seed``; the same
coordinates snap to the same road nodes of both graphs) x ``--cars`` x ``--planners``, each trip planned on both
graphs. Per planner and charger set: the planning time's median, p90 and max (wall time of
:func:`vega_core.planners.api.plan` by ``time.perf_counter``; the Trip's own ``planning_s`` is kept in every row),
the median per-trip ratio all / Tesla-only, and the arrivals. Targets (printed as PASS / FAIL): per planner
``median(all) <= 3 x median(Tesla-only)`` and ``p90(all) <= 1 s``, over every trip (a trip that cannot start on
Tesla-only, e.g. a CHAdeMO car, counts with its fast refusal; the medians over the trips that arrive both ways
are shown beside them). Both graphs are loaded once, and every (planner, graph, car) plans one throwaway trip
first (numba JIT, per-graph and per-car tables) so that no timed trip pays a first call.

**Value** (item 9): on the first ``--value-pairs`` pairs x cars, the ``optimal`` plans: time saved by all networks
vs Tesla-only (mean and worst = largest, h and % of the Tesla-only time) on trips that arrive both ways, mean
stops both ways, the detour (plan ``distance_km`` minus the length of the fastest road path between the two
endpoints with no charging constraint, :func:`vega_core.planners.road_paths.fastest_path` on the graph's
speed-limit edge times; negative where a plan takes shorter, slower roads that save energy, so the driving-time
detour, plan ``driving_h`` minus that path's time, is given too; and the plain plan distance difference all -
Tesla-only), the networks the all-networks plans stop at, and the arrivals: trips that arrive only with all networks (the CHAdeMO-only Nissan Leaf cannot
plug into a European Supercharger, CCS2) with their time on all networks; and, as a check, trips where all
networks arrive later than Tesla-only (the all list holds the Tesla list, so an exact ``optimal`` should never).

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_networks.py --quick          # 5-pair smoke run
    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_networks.py \
        --pairs 100 --value-pairs 30 --seed 0 --out benchmarks/results/networks_fr.json

Options: ``--cars a,b,c`` (library keys; default a VW ID.4 (CCS), a Tesla Model 3 and a Nissan Leaf 40 kWh
(CHAdeMO only); the library's cars are North American, the market rule gives them their European plugs),
``--planners optimal,astar,vega``, ``--min-km`` / ``--max-km``. Writes ``$VEGA_CACHE/runs/bench_networks/
networks_fr.json`` and ``.md`` unless ``--out`` names the file (``benchmarks/results/networks_fr.json`` replaces
the tracked result).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections import Counter
from dataclasses import asdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _results import write_json_md  # noqa: E402  (benchmarks/, beside this script)

#: the two charger sets, Tesla-only first
SETS = ("2026", "all")
SET_LABEL = {"2026": "Tesla-only (2026)", "all": "all networks"}
DEFAULT_CARS = ("volkswagen-id-4-pro-rwd-2024", "tesla-model-3-long-range-awd-2024", "nissan-leaf-40-kwh-2022")
DEFAULT_PLANNERS = ("optimal", "astar", "vega")
#: targets of issue 26 item 7
TARGET_RATIO, TARGET_P90_S = 3.0, 1.0
#: seed offset of the throwaway warm-up pair (never one of the timed pairs)
WARM_SEED_OFFSET = 1_000_003


def _names(text: str) -> list[str]:
    return [x.strip() for x in str(text).replace(" ", ",").split(",") if x.strip()]


def _latlon(text: str) -> tuple[float, float]:
    la, lo = text.split(",")
    return float(la), float(lo)


def snap_pair(graphs: dict, pair) -> dict:
    """``{set: (start, goal)}``: the pair's coordinates snapped to each graph's nearest road node."""
    (la1, lo1), (la2, lo2) = _latlon(pair.origin), _latlon(pair.destination)
    out = {}
    for cs, g in graphs.items():
        s, _ = g.nearest_node(la1, lo1)
        t, _ = g.nearest_node(la2, lo2)
        out[cs] = (int(s), int(t))
    return out


def run_trip(graph, planner: str, s: int, t: int, vp, opts) -> dict:
    """One timed plan: the row of its metrics (``time_s``: wall time of :func:`plan`)."""
    from vega_core.planners.api import plan

    t0 = time.perf_counter()
    try:
        trip = plan(graph, s, t, planner, vp, opts)
    except (ValueError, RuntimeError) as exc:
        return {"feasible": False, "reason": str(exc), "time_s": time.perf_counter() - t0, "planning_s": None}
    dt = time.perf_counter() - t0
    m = trip.metrics()
    ok = bool(trip.feasible and trip.nodes[-1] == t)
    row = {"feasible": ok, "time_s": dt, "planning_s": m["planning_s"], "total_h": m["total_h"],
           "driving_h": m["driving_h"], "charging_h": m["charging_h"], "stops": m["charging_stops"],
           "distance_km": m["distance_km"], "access_km": m["access_km"], "arrival_soc_pct": m["arrival_soc_pct"]}
    if not ok:
        row["reason"] = trip.reason or "did not reach the goal"
    else:
        row["networks"] = [c.get("network") or "?" for c in trip.charges()]
    return row


def fastest_road(graph, s: int, t: int) -> dict | None:
    """``{"km", "h"}`` of the fastest road path ``s -> t`` at the speed limits (no charging constraint)."""
    from vega_core.planners.road_paths import fastest_path

    time_h = graph.travel_time_h
    edges = fastest_path(graph, time_h, s, t)
    return None if edges is None else {"km": float(graph.length_km[edges].sum()), "h": float(time_h[edges].sum())}


def _stats(xs: list[float]) -> dict:
    if not xs:
        return {"n": 0, "median_s": None, "p90_s": None, "max_s": None, "mean_s": None}
    a = np.asarray(xs, float)
    return {"n": int(a.size), "median_s": float(np.median(a)), "p90_s": float(np.percentile(a, 90)),
            "max_s": float(a.max()), "mean_s": float(a.mean())}


def speed_summary(rows: list[dict], planners: list[str], cars: list[str]) -> dict:
    """Per planner: per charger set the time statistics (every trip, and the trips arriving both ways), the
    arrivals per car, the median per-trip ratio all / Tesla-only and the two targets."""
    out = {}
    for p in planners:
        rp = [r for r in rows if r["planner"] == p]
        both = [r for r in rp if r["2026"]["feasible"] and r["all"]["feasible"]]
        d: dict = {}
        for cs in SETS:
            d[cs] = {**_stats([r[cs]["time_s"] for r in rp]),
                     "arrived_both_ways": _stats([r[cs]["time_s"] for r in both]),
                     "feasible": sum(1 for r in rp if r[cs]["feasible"]),
                     "feasible_by_car": {c: sum(1 for r in rp if r["car"] == c and r[cs]["feasible"]) for c in cars},
                     "planning_s_median": statistics.median(x for r in rp if (x := r[cs]["planning_s"]) is not None)
                     if any(r[cs]["planning_s"] is not None for r in rp) else None}
        ratios = [r["all"]["time_s"] / r["2026"]["time_s"] for r in rp if r["2026"]["time_s"] > 0]
        ratios_both = [r["all"]["time_s"] / r["2026"]["time_s"] for r in both if r["2026"]["time_s"] > 0]
        m26, mall, p90 = d["2026"]["median_s"], d["all"]["median_s"], d["all"]["p90_s"]
        d["trips"] = len(rp)
        d["ratio_median"] = statistics.median(ratios) if ratios else None
        d["ratio_median_arrived_both_ways"] = statistics.median(ratios_both) if ratios_both else None
        d["ratio_of_medians"] = mall / m26 if m26 else None
        d["target_median"] = {"rule": f"median(all) <= {TARGET_RATIO:g} x median(Tesla-only)",
                              "pass": None if m26 is None else bool(mall <= TARGET_RATIO * m26)}
        b26, ball = d["2026"]["arrived_both_ways"]["median_s"], d["all"]["arrived_both_ways"]["median_s"]
        d["target_median_arrived_both_ways"] = {"rule": d["target_median"]["rule"] + " on the trips arriving both ways",
                                                "pass": None if b26 is None else bool(ball <= TARGET_RATIO * b26)}
        d["target_p90"] = {"rule": f"p90(all) <= {TARGET_P90_S:g} s", "pass": None if p90 is None else bool(p90 <= TARGET_P90_S)}
        out[p] = d
    return out


def _mean(xs):
    xs = list(xs)
    return statistics.mean(xs) if xs else None


def value_summary(rows: list[dict], cars: list[str], planner: str = "optimal") -> dict:
    """Item 9 on ``planner``'s rows (the value pairs): per car and over all cars."""
    rv = [r for r in rows if r["planner"] == planner and r.get("value")]

    def one(sel: list[dict]) -> dict:
        both = [r for r in sel if r["2026"]["feasible"] and r["all"]["feasible"]]
        saved = [(r["2026"]["total_h"] - r["all"]["total_h"], r) for r in both]
        pct = [(100.0 * h / r["2026"]["total_h"], r) for h, r in saved if r["2026"]["total_h"] > 0]
        worst_h = max(saved, key=lambda x: x[0]) if saved else None
        worst_pct = max(pct, key=lambda x: x[0]) if pct else None
        only_all = [r for r in sel if r["all"]["feasible"] and not r["2026"]["feasible"]]
        only_26 = [r for r in sel if r["2026"]["feasible"] and not r["all"]["feasible"]]
        slower = [{"pair": r["pair"], "car": r["car"], "saved_h": h} for h, r in saved if h < -1e-6]

        def detour(cs, xs, key="km", of="distance_km"):
            return _mean(r[cs][of] - r["fastest"][cs][key] for r in xs if r["fastest"].get(cs) is not None)

        nets = Counter(n for r in both + only_all for n in r["all"].get("networks", []))
        return {"trips": len(sel), "arrived_both_ways": len(both),
                "saved_h_mean": _mean(h for h, _ in saved), "saved_pct_mean": _mean(x for x, _ in pct),
                "saved_h_median": statistics.median([h for h, _ in saved]) if saved else None,
                "saved_h_worst": None if worst_h is None else {"h": worst_h[0], "pair": worst_h[1]["pair"],
                                                               "car": worst_h[1]["car"]},
                "saved_pct_worst": None if worst_pct is None else {"pct": worst_pct[0], "pair": worst_pct[1]["pair"],
                                                                   "car": worst_pct[1]["car"]},
                "faster_with_all": sum(1 for h, _ in saved if h > 1e-6),
                "stops_mean": {cs: _mean(r[cs]["stops"] for r in both) for cs in SETS},
                "total_h_mean": {cs: _mean(r[cs]["total_h"] for r in both) for cs in SETS},
                "detour_km_mean": {cs: detour(cs, both) for cs in SETS},
                "detour_drive_h_mean": {cs: detour(cs, both, "h", "driving_h") for cs in SETS},
                "distance_diff_km_mean": _mean(r["all"]["distance_km"] - r["2026"]["distance_km"] for r in both),
                "arrive_only_with_all": {"n": len(only_all), "total_h_all_mean": _mean(r["all"]["total_h"] for r in only_all),
                                         "total_h_all_max": max((r["all"]["total_h"] for r in only_all), default=None),
                                         "stops_all_mean": _mean(r["all"]["stops"] for r in only_all),
                                         "detour_km_all_mean": detour("all", only_all),
                                         "reasons_tesla_only": dict(Counter(r["2026"].get("reason", "")[:120]
                                                                            for r in only_all))},
                "arrive_only_with_tesla": len(only_26),
                "arrive_neither": sum(1 for r in sel if not r["2026"]["feasible"] and not r["all"]["feasible"]),
                "all_slower_than_tesla_only": slower,
                "stop_networks_all": dict(nets.most_common())}

    return {"planner": planner, "pairs": len({r["pair"] for r in rv}), "overall": one(rv),
            "by_car": {c: one([r for r in rv if r["car"] == c]) for c in cars},
            "detour_definition": "plan distance_km minus the length of the fastest road path between the two "
                                 "endpoints at the speed limits with no charging constraint (fastest_path on the "
                                 "graph's own roads; negative where the plan takes shorter, slower roads that save "
                                 "energy); detour_drive_h: plan driving_h minus that path's time (>= 0); "
                                 "distance_diff: plan distance all minus Tesla-only"}


def _f(v, fmt="{:.3f}"):
    return "-" if v is None else fmt.format(v)


def _min(h):
    return _f(None if h is None else 60.0 * h, "{:.1f}")


def _pf(x):
    return "-" if x is None else ("PASS" if x else "FAIL")


def markdown(doc: dict) -> str:
    a = doc["args"]
    lines = [f"# All networks vs Tesla-only, France ({doc['trips_per_set']} trips per charger set)", "",
             f"{a['pairs']} random pairs ({a['min_km']:g}-{a['max_km']:g} km straight line, "
             f"`random_pairs` seed {a['seed']}) x cars {', '.join(f'`{c}`' for c in a['cars'])} x planners "
             f"{', '.join(a['planners'])}, each trip on both graphs. Graphs: "
             + "; ".join(f"`{cs}` {g['charger_source']}: {g['sites']} sites, {g['networks']} networks, "
                         f"{g['nodes']} nodes" for cs, g in doc["graphs"].items())
             + f". Options: {doc['options']}.", "",
             "## Speed (item 7)", "",
             "Planning time: wall time of `plan()` (time.perf_counter), warm (one throwaway trip per planner, "
             "graph and car first). Every trip counts (a refused Tesla-only CHAdeMO trip too); the last column "
             "gives the medians over the trips that arrive both ways.", "",
             "| planner | chargers | median s | p90 s | max s | arrived (by car) | median s, arrived both ways |",
             "|---|---|---|---|---|---|---|"]
    for p, d in doc["speed"].items():
        for cs in SETS:
            x = d[cs]
            byc = ", ".join(str(v) for v in x["feasible_by_car"].values())
            lines.append(f"| {p} | {SET_LABEL[cs]} | {_f(x['median_s'])} | {_f(x['p90_s'])} | {_f(x['max_s'])} | "
                         f"{x['feasible']}/{x['n']} ({byc}) | {_f(x['arrived_both_ways']['median_s'])} |")
    lines += ["", "| planner | median ratio all / Tesla-only (per trip) | same, arrived both ways | ratio of medians | "
              f"median(all) <= {TARGET_RATIO:g} x median(Tesla) | same, arrived both ways | p90(all) <= {TARGET_P90_S:g} s |",
              "|---|---|---|---|---|---|---|"]
    for p, d in doc["speed"].items():
        lines.append(f"| {p} | {_f(d['ratio_median'], '{:.2f}')} | {_f(d['ratio_median_arrived_both_ways'], '{:.2f}')} | "
                     f"{_f(d['ratio_of_medians'], '{:.2f}')} | {_pf(d['target_median']['pass'])} | "
                     f"{_pf(d['target_median_arrived_both_ways']['pass'])} | "
                     f"{_pf(d['target_p90']['pass'])} |")
    v = doc.get("value")
    if v:
        lines += ["", f"## Value (item 9): `{v['planner']}` on the first {v['pairs']} pairs", "",
                  f"Saved = Tesla-only total time - all-networks total time, on trips arriving both ways (worst: "
                  f"the largest saving). Detour: {v['detour_definition']}.", "",
                  "| car | trips | both ways | saved h mean | saved % mean | saved h worst | saved % worst | stops Tesla / all | "
                  "detour km Tesla / all | detour drive min Tesla / all | distance all - Tesla km | only with all (mean h on all) | "
                  "only Tesla | neither | all slower |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, s in [*v["by_car"].items(), ("**all cars**", v["overall"])]:
            w, wp, oa = s["saved_h_worst"], s["saved_pct_worst"], s["arrive_only_with_all"]
            lines.append(
                f"| {name} | {s['trips']} | {s['arrived_both_ways']} | {_f(s['saved_h_mean'], '{:.3f}')} | "
                f"{_f(s['saved_pct_mean'], '{:.1f}')} | {_f(w and w['h'], '{:.3f}')} | {_f(wp and wp['pct'], '{:.1f}')} | "
                f"{_f(s['stops_mean']['2026'], '{:.2f}')} / {_f(s['stops_mean']['all'], '{:.2f}')} | "
                f"{_f(s['detour_km_mean']['2026'], '{:.1f}')} / {_f(s['detour_km_mean']['all'], '{:.1f}')} | "
                f"{_min(s['detour_drive_h_mean']['2026'])} / {_min(s['detour_drive_h_mean']['all'])} | "
                f"{_f(s['distance_diff_km_mean'], '{:+.1f}')} | {oa['n']} ({_f(oa['total_h_all_mean'], '{:.2f}')}) | "
                f"{s['arrive_only_with_tesla']} | {s['arrive_neither']} | {len(s['all_slower_than_tesla_only'])} |")
        nets = v["overall"]["stop_networks_all"]
        if nets:
            lines += ["", "Stops of the all-networks plans by network: "
                      + ", ".join(f"{k} {n}" for k, n in list(nets.items())[:12])]
    m = doc["machine"]
    lines += ["", f"Wall {doc['wall_s']:.0f} s (timed part), graphs loaded in {doc['load_graphs_s']:.1f} s, warm-up "
              f"{doc['warm_s']:.1f} s; load average (1/5/15 min) before {doc['load_before']}, after {doc['load_after']}; "
              f"{m['cpu']}, {m['cores']} cores, Python {m['python']}; {doc['date']}"]
    return "\n".join(lines) + "\n"


def print_targets(doc: dict) -> None:
    for p, d in doc["speed"].items():
        print(f"{p:8s} median Tesla-only {_f(d['2026']['median_s'])} s, all {_f(d['all']['median_s'])} s, "
              f"p90 all {_f(d['all']['p90_s'])} s, median ratio {_f(d['ratio_median'], '{:.2f}')}: "
              f"{d['target_median']['rule']} {_pf(d['target_median']['pass'])} "
              f"(arrived both ways: {_pf(d['target_median_arrived_both_ways']['pass'])}); "
              f"{d['target_p90']['rule']} {_pf(d['target_p90']['pass'])}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pairs", type=int, default=100, help="random French pairs of the speed part (default 100)")
    ap.add_argument("--value-pairs", type=int, default=30,
                    help="the first N pairs also get the value part (optimal's plans; default 30)")
    ap.add_argument("--seed", type=int, default=0, help="seed of random_pairs (default 0)")
    ap.add_argument("--min-km", type=float, default=300.0)
    ap.add_argument("--max-km", type=float, default=1000.0)
    ap.add_argument("--cars", default=",".join(DEFAULT_CARS), help="comma-separated vehicle library keys")
    ap.add_argument("--planners", nargs="+", default=[",".join(DEFAULT_PLANNERS)],
                    help="planners, comma- or space-separated (default optimal,astar,vega)")
    ap.add_argument("--quick", action="store_true", help="smoke run: 5 pairs (value part on them too)")
    ap.add_argument("--out", help="output JSON (default $VEGA_CACHE/runs/bench_networks/networks_fr.json; "
                                  "benchmarks/results/networks_fr.json replaces the tracked result)")
    a = ap.parse_args(argv)
    planners = [p for x in a.planners for p in _names(x)]
    cars = _names(a.cars)
    if a.quick:
        a.pairs, a.value_pairs = 5, min(a.value_pairs, 5)
    if a.pairs < 1:
        raise SystemExit("--pairs must be >= 1")
    a.value_pairs = max(0, min(a.value_pairs, a.pairs))

    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from vega_core.batch.pairs import random_pairs
    from vega_core.geo import haversine_km
    from vega_core.graph import load_region
    from vega_core.paths import runs_dir
    from vega_core.planners.bench import machine_info
    from vega_core.planners.registry import get_planner
    from vega_core.planners.trip import PlanOptions
    from vega_core.vehicles.load import load_vehicle

    for p in planners:
        get_planner(p)  # an unknown name fails here, before any work
    vehicles = {c: load_vehicle(c) for c in cars}
    out = Path(a.out) if a.out else runs_dir() / "bench_networks" / "networks_fr.json"

    t0 = time.perf_counter()
    graphs = {cs: load_region("fr", chargers=cs, quiet=True) for cs in SETS}
    load_graphs_s = time.perf_counter() - t0
    opts = {cs: PlanOptions(chargers=cs) for cs in SETS}
    pairs = random_pairs(graphs["2026"], a.pairs, seed=a.seed, min_km=a.min_km, max_km=a.max_km)
    snapped = [snap_pair(graphs, p) for p in pairs]

    # warm-up: one throwaway trip per (planner, graph, car) on a pair that is not timed
    t0 = time.perf_counter()
    warm = snap_pair(graphs, random_pairs(graphs["2026"], 1, seed=a.seed + WARM_SEED_OFFSET, min_km=a.min_km,
                                          max_km=a.max_km)[0])
    for vp in vehicles.values():
        for cs, g in graphs.items():
            for p in planners:
                run_trip(g, p, *warm[cs], vp, opts[cs])
    warm_s = time.perf_counter() - t0

    load0 = [round(x, 2) for x in os.getloadavg()]
    rows: list[dict] = []
    cols = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
            TextColumn("eta"), TimeRemainingColumn())
    t0 = time.perf_counter()
    with Progress(*cols) as prog:
        task = prog.add_task("fr pairs x cars", total=len(pairs) * len(cars))
        for i, sn in enumerate(snapped):
            value = i < a.value_pairs
            fast = {cs: fastest_road(graphs[cs], *sn[cs]) for cs in SETS} if value else {}
            for c, vp in vehicles.items():
                for p in planners:
                    row = {"pair": i, "car": c, "planner": p, "value": value}
                    for cs in SETS:
                        row[cs] = run_trip(graphs[cs], p, *sn[cs], vp, opts[cs])
                    if value:
                        row["fastest"] = fast
                    rows.append(row)
                prog.advance(task)
    wall = time.perf_counter() - t0
    load1 = [round(x, 2) for x in os.getloadavg()]

    pair_info = []
    for i, (pair, sn) in enumerate(zip(pairs, snapped, strict=True)):
        (la1, lo1), (la2, lo2) = _latlon(pair.origin), _latlon(pair.destination)
        pair_info.append({"i": i, "id": pair.id, "from": pair.origin, "to": pair.destination,
                          "d_km": float(haversine_km(la1, lo1, la2, lo2)), "nodes": sn})
    doc = {"benchmark": "bench_networks", "region": "fr",
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "args": {"pairs": a.pairs, "value_pairs": a.value_pairs, "seed": a.seed, "min_km": a.min_km,
                    "max_km": a.max_km, "cars": cars, "planners": planners, "quick": a.quick},
           "timing": "wall time of vega_core.planners.api.plan() by time.perf_counter (rows also keep the Trip's "
                     "planning_s)",
           "graphs": {cs: {"charger_source": g.meta.get("charger_source"), "sites": int(np.sum(g.is_site_node)),
                           "networks": len(g.networks()), "nodes": int(g.n_nodes)} for cs, g in graphs.items()},
           "options": {k: v for k, v in asdict(opts["all"]).items() if k != "chargers"},
           "vehicles": {c: {"name": vp.name, "connectors": list(vp.connectors)} for c, vp in vehicles.items()},
           "trips_per_set": len(rows), "load_graphs_s": load_graphs_s, "warm_s": warm_s, "wall_s": wall,
           "load_before": load0, "load_after": load1, "machine": machine_info(),
           "speed": speed_summary(rows, planners, cars),
           "value": value_summary(rows, cars) if "optimal" in planners and a.value_pairs else None,
           "pair_list": pair_info, "rows": rows}
    md = markdown(doc)
    print(md)
    print_targets(doc)
    write_json_md(out, doc, md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
