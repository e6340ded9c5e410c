"""``vega bench``: the paper's routing table (Table III / V rows) for every planner, side by side with
the paper's numbers, written as JSON and Markdown with the machine and median planning times.

Timings: the first call of each planner in the process (``first_call_s``: numba cache load or JIT
compile, plus the per-graph edge model) is reported separately from the median of ``runs`` warm calls.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from vega_core.paths import asset, runs_dir
from vega_core.planners.api import plan, resolve
from vega_core.planners.simulate import Timer
from vega_core.planners.trip import PlanOptions
from vega_core.vehicles.load import load_vehicle

PAPER_RESULTS_FILE = asset("paper_results.json")


def default_out() -> Path:
    """Where ``vega bench`` writes unless told otherwise: ``$VEGA_CACHE/runs/bench`` (the tracked
    ``benchmarks/results`` of a checkout are only replaced with an explicit output folder)."""
    return runs_dir() / "bench"

METRICS = ("distance_km", "access_km", "driving_h", "charging_h", "total_h", "charging_stops", "avg_dwell_min",
           "energy_kwh", "intensity_wh_per_km", "min_soc_pct", "arrival_soc_pct", "planning_s")


def default_settings() -> dict[str, PlanOptions]:
    """The settings ``vega bench`` prints: the paper's lab setting, the realistic defaults on flat roads, and
    the realistic defaults (grade-aware: what ``vega plan`` does)."""
    return {"paper": PlanOptions.paper(), "flat": PlanOptions(terrain=False), "default": PlanOptions()}


@dataclass(frozen=True)
class Route:
    """One benchmark route.

    Attributes
    ----------
    key : str     id used in the paper-results file (``"sf-ny"``)
    region : str  region graph (``"us"``)
    origin : str  place name or ``lat,lon``
    dest : str    place name or ``lat,lon``
    """

    key: str
    region: str
    origin: str
    dest: str


ROUTES = (Route("sf-ny", "us", "San Francisco", "New York"),
          Route("paris-toulouse", "fr", "Paris", "Toulouse"),
          Route("tokyo-fukuoka", "jp", "Tokyo", "Fukuoka"))


@dataclass
class BenchConfig:
    """What ``vega bench`` runs.

    Attributes
    ----------
    routes : tuple of Route  routes to run (default: the paper's three)
    planners : tuple of str  planner names (default: astar, optimal, dijkstra + any other registered)
    runs : int               warm runs per planner for the median planning time
    settings : dict          name -> PlanOptions, each run in turn (default: ``paper``, ``flat``, ``default``)
    vehicle : str            vehicle preset or JSON
    out_dir : Path           where planners.json / planners.md go (default :func:`default_out`)
    """

    routes: tuple = ROUTES
    planners: tuple = ("astar", "optimal", "dijkstra")
    runs: int = 5
    settings: dict = field(default_factory=default_settings)
    vehicle: str = "model3-pino"
    out_dir: Path = field(default_factory=default_out)
    stem: str = "planners"


def machine_info() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "loadavg_1_5_15": load}


def paper_results() -> dict:
    return json.loads(PAPER_RESULTS_FILE.read_text())["routes"]


def run_bench(cfg: BenchConfig, progress: bool = True) -> dict:
    """Run the benchmark in every setting; returns the result dict (also written to ``cfg.out_dir``)."""
    from dataclasses import asdict

    from rich.progress import Progress

    from vega_core.graph import load_region

    vehicle = load_vehicle(cfg.vehicle)
    paper = paper_results()
    results: dict = {"machine": machine_info(), "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                     "vehicle": vehicle.to_dict(), "runs": cfg.runs, "settings": {}}
    total = len(cfg.settings) * len(cfg.routes) * len(cfg.planners) * (cfg.runs + 1)
    with Progress(disable=not progress, transient=True) as bar:
        task = bar.add_task("bench", total=total)
        for sname, options in cfg.settings.items():
            routes: dict = {}
            results["settings"][sname] = {"options": asdict(options), "routes": routes}
            for route in cfg.routes:
                bar.update(task, description=f"{sname}: loading {route.region}")
                with Timer() as tl:
                    graph = load_region(route.region, chargers=options.chargers)
                a, _ = resolve(graph, route.origin)
                b, _ = resolve(graph, route.dest)
                rr: dict = {"region": route.region, "from": route.origin, "to": route.dest, "start_node": a,
                            "goal_node": b, "graph_load_s": tl.s, "graph_nodes": graph.n_nodes,
                            "graph_edges": graph.n_edges, "charger_source": graph.meta.get("charger_source"),
                            "chargers": int(graph.charger_node.size), "planners": {},
                            "paper": paper.get(route.key, {}) if options.is_paper() else {}}
                for name in cfg.planners:
                    bar.update(task, description=f"{sname} {route.key}: {name}")
                    rr["planners"][name] = _bench_one(graph, a, b, name, vehicle, options, cfg.runs,
                                                      lambda: bar.advance(task))
                routes[route.key] = rr
    cfg.out_dir.mkdir(parents=True, exist_ok=True)
    (cfg.out_dir / f"{cfg.stem}.json").write_text(json.dumps(results, indent=2))
    (cfg.out_dir / f"{cfg.stem}.md").write_text(to_markdown(results))
    return results


def _bench_one(graph, a: int, b: int, name: str, vehicle, options: PlanOptions, runs: int, tick) -> dict:
    """One planner on one route: the first call and the median of ``runs`` warm calls."""
    times = []
    trip = None
    first = None
    try:
        for k in range(runs + 1):
            trip = plan(graph, a, b, name, vehicle, options)
            if k == 0:
                first = trip.planning_s
            else:
                times.append(trip.planning_s)
            tick()
    except (ValueError, RuntimeError, FileNotFoundError) as exc:  # e.g. no trained policy yet
        return {"feasible": False, "reason": f"planner failed: {exc}", "metrics": {},
                "first_call_s": None, "planning_runs_s": [], "states_expanded": None}
    m = trip.metrics()
    m["planning_s"] = statistics.median(times) if times else first
    return {"feasible": trip.feasible, "reason": trip.reason, "metrics": m, "first_call_s": first,
            "planning_runs_s": times, "states_expanded": trip.options.get("states_expanded"),
            "charges": [{k: c.get(k) for k in ("name", "lat", "lon", "site_kw", "soc_in_pct", "soc_out_pct",
                                                "dwell_min")} for c in trip.charges()]}


NOTES = """Notes
-----
* Settings: `paper` = the paper's lab setting (`--paper`: reserve 0, arrival 0, no per-stop overhead, the 2022
  charger list, one charging curve for every site); `default` = the realistic defaults (10 % reserve at every
  charger and 10 % on arrival, 5 min per stop, each site's own power, the most recent charger list). Both drive
  to the stations over access legs (`access_km`).
* `optimal` is the time-optimal setting of the exact continuous-SoC search (w_e = 0): its total time is the
  reference optimum; `astar` adds w_e = 0.012 h/kWh (energy priced as the time to recharge it).
* Without a per-stop overhead (the paper's setting) the time-optimal plan makes many short stops in the
  cheap part of the charging curve (marginal 0.24 min/% near 25 % SoC vs 1.1 min/% at 80 %) and arrives
  at chargers nearly empty; the 5 min overhead of the defaults makes fewer, longer stops.
* `dijkstra` charges to the cap (80 %) at every stop, detouring when the SoC falls below its trigger.
* Distances and times depend on the graph (Travel Mapping geometry, speeds from `assets/road_speeds.json`),
  not on the planner; the paper's graph and speeds are not published.
"""


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return f"{v:d}"
    return f"{v:,.2f}" if abs(v) >= 0.01 or v == 0 else f"{v:.4f}"


def to_markdown(results: dict) -> str:
    """Markdown tables: per setting and route, our planners (next to the paper's columns in the paper setting)."""
    m = results["machine"]
    lines = ["# Planner benchmark", "",
             f"Machine: {m['cpu']} ({m['cores']} cores), Python {m['python']}; {results['date_utc']}; "
             f"load average at start {m.get('loadavg_1_5_15')} (the machine is shared: timings scale with load).",
             f"Vehicle: {results['vehicle']['name']}.",
             f"Planning time = median of {results['runs']} warm runs (first call listed separately).", ""]
    for sname, st in results["settings"].items():
        lines += [f"# Setting `{sname}`", "", f"Options: {st['options']}.", ""]
        for key, rr in st["routes"].items():
            lines += _route_table(key, rr)
    return "\n".join(lines) + "\n" + NOTES


def _route_table(key: str, rr: dict) -> list[str]:
    failed = {n: p["reason"] for n, p in rr["planners"].items() if not p["metrics"]}
    names = [n for n in rr["planners"] if n not in failed]
    pnames = [p for p in ("astar", "dijkstra", "vega", "tesla") if p in rr["paper"]]
    lines = [f"## {key} ({rr['region']}: {rr['from']} -> {rr['to']}, graph {rr['graph_nodes']:,} nodes, "
             f"{rr.get('chargers', '?')} chargers from {rr.get('charger_source')})", ""]
    head = ["metric"] + names + [f"paper {p}" for p in pnames]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines.append("| feasible | " + " | ".join(str(rr["planners"][n]["feasible"]) for n in names)
                 + " |" + " |" * len(pnames))
    for met in METRICS:
        row = [met] + [_fmt(rr["planners"][n]["metrics"].get(met)) for n in names]
        row += [_fmt(rr["paper"][p].get(met)) for p in pnames]
        lines.append("| " + " | ".join(row) + " |")
    row = ["first call s"] + [_fmt(rr["planners"][n]["first_call_s"]) for n in names] + ["-"] * len(pnames)
    lines.append("| " + " | ".join(row) + " |")
    row = ["states expanded"] + [_fmt(rr["planners"][n]["states_expanded"]) for n in names]
    lines.append("| " + " | ".join(row + ["-"] * len(pnames)) + " |")
    for n, why in failed.items():
        lines.append(f"\n`{n}`: {why}")
    lines.append("")
    return lines


# ---------------------------------------------------------------------------- sensitivity sweep
SWEEP_W_E = (0.0, 0.006, 0.012, 0.05, 0.2, 1.0)
SWEEP_OVERHEAD_MIN = (0.0, 2.0, 5.0, 10.0, 20.0)
SWEEP_BIN_PCT = (5.0, 2.5, 1.0)


def run_sweep(routes=ROUTES[:2], w_es=SWEEP_W_E, overheads=SWEEP_OVERHEAD_MIN, vehicle: str = "model3-pino",
              out_dir: Path | None = None, stem: str = "planners_sweep") -> dict:
    """Sensitivity of the exact search to ``w_e`` (overhead 0), of the time-optimal plan to the per-stop
    overhead, and of the paper's binned search to the SoC bin width (how much the one-label-per-bin
    discretisation costs against the exact search). Writes ``{stem}.json`` and ``{stem}.md`` to ``out_dir``
    (default :func:`default_out`)."""
    out_dir = default_out() if out_dir is None else Path(out_dir)
    from vega_core.graph import load_region
    from vega_core.planners.astar import SearchConfig, plan_search

    vp = load_vehicle(vehicle)
    out: dict = {"machine": machine_info(), "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                 "vehicle": vp.to_dict(), "w_e": {}, "overhead": {}, "bins": {}}
    for route in routes:
        graph = load_region(route.region, chargers=PlanOptions.paper().chargers)
        a, _ = resolve(graph, route.origin)
        b, _ = resolve(graph, route.dest)
        out["w_e"][route.key] = {str(w): plan_search(graph, a, b, vp, PlanOptions.paper(), SearchConfig(w_e=w)).metrics()
                                 for w in w_es}
        out["overhead"][route.key] = {
            str(ov): plan_search(graph, a, b, vp, PlanOptions.paper(stop_overhead_min=ov), SearchConfig(w_e=0.0),
                                 planner="optimal").metrics()
            for ov in overheads}
        rows = {}
        for name, w in (("astar", SearchConfig().w_e), ("optimal", 0.0)):  # the exact search, for reference
            t = plan_search(graph, a, b, vp, PlanOptions.paper(), SearchConfig(w_e=w), planner=name)
            rows[f"{name} exact"] = dict(t.metrics(), search_cost=t.options["search_cost"],
                                         states_expanded=t.options["states_expanded"])
        for q in SWEEP_BIN_PCT:
            for name, w in (("astar", SearchConfig().w_e), ("optimal", 0.0)):
                t = plan_search(graph, a, b, vp, PlanOptions.paper(), SearchConfig(w_e=w, soc_bin_pct=q, method="binned"),
                                planner=name)
                rows[f"{name} q={q:g}"] = dict(t.metrics(), search_cost=t.options["search_cost"],
                                               states_expanded=t.options["states_expanded"])
        out["bins"][route.key] = rows
    cols = ("distance_km", "driving_h", "charging_h", "total_h", "charging_stops", "avg_dwell_min", "energy_kwh",
            "intensity_wh_per_km", "min_soc_pct", "planning_s")
    lines = ["# Planner sensitivity", "", f"Machine: {out['machine']['cpu']}; {out['date_utc']}; "
             f"vehicle {vp.name}; the paper's setting (PlanOptions.paper()): initial SoC 80 %, reserve 0 %, "
             "cap 80 %, one curve for every site, 2022 chargers.", ""]
    for kind, label in (("w_e", "w_e (h/kWh), overhead 0"), ("overhead", "stop overhead (min), time-optimal"),
                        ("bins", "SoC bin width q (%): search cost (h) vs bin width")):
        cc = cols + (("search_cost", "states_expanded") if kind == "bins" else ())
        for key, rows in out[kind].items():
            lines += [f"## {key}: {label}", "", "| " + " | ".join((kind,) + cc) + " |", "|" + "---|" * (len(cc) + 1)]
            for k, m in rows.items():
                lines.append("| " + " | ".join([k] + [f"{m[c]:.5f}" if c == "search_cost" else _fmt(m[c])
                                                      for c in cc]) + " |")
            lines.append("")
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{stem}.json").write_text(json.dumps(out, indent=2))
    (out_dir / f"{stem}.md").write_text("\n".join(lines) + "\n")
    return out
