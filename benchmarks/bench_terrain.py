"""Terrain vs flat roads (issue 11): every planner on SF -> NY, the Eisenhower Tunnel check, the profile picture.

    python benchmarks/bench_terrain.py [--runs 3] [--out benchmarks/results] [--figure docs/figures/sfny_profile.png]

Writes ``terrain.json`` and ``terrain.md`` to ``$VEGA_CACHE/runs/terrain`` unless ``--out`` names a folder (the
tracked results are only replaced on purpose). Every number is measured here: planning times are warm
medians over ``--runs`` runs after one warm-up, with the machine's load recorded beside them.

- Denver (39.7392,-104.9903) <-> Silverthorne CO (39.6296,-106.0717) over the Eisenhower Tunnel, ``optimal``
  with the default options: energy each way, terrain and ``--flat``;
- San Francisco -> New York, every planner, defaults with terrain and flat: energy, stops, total time,
  min SoC, climb, planning time;
- ``--figure``: elevation and SoC along the ``optimal`` SF -> NY route (terrain), as a PNG (needs matplotlib).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from dataclasses import replace
from pathlib import Path

from vega_core.graph import load_region
from vega_core.paths import runs_dir
from vega_core.planners.api import plan, resolve
from vega_core.planners.registry import available_planners
from vega_core.planners.trip import PlanOptions

DENVER = "39.7392,-104.9903"
SILVERTHORNE = "39.6296,-106.0717"
PLANNERS = ("optimal", "astar", "dijkstra", "vega")
COLS = ("energy_kwh", "charging_stops", "total_h", "min_soc_pct", "arrival_soc_pct", "climb_m", "distance_km")


def _timed(graph, a: int, b: int, name: str, options: PlanOptions, runs: int):
    trip = plan(graph, a, b, name, None, options)  # warm-up (compilation, per-goal tables)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        trip = plan(graph, a, b, name, None, options)
        times.append(time.perf_counter() - t0)
    return trip, statistics.median(times)


def run(runs: int) -> dict:
    graph = load_region("us")
    out: dict = {"load_avg": list(os.getloadavg()), "cpus": os.cpu_count(), "runs": runs,
                 "terrain": graph.meta.get("terrain"), "tunnel": {}, "sfny": {}}
    den, _ = resolve(graph, DENVER)
    sil, _ = resolve(graph, SILVERTHORNE)
    for label, opts in (("terrain", PlanOptions()), ("flat", PlanOptions(terrain=False))):
        up = plan(graph, den, sil, "optimal", None, opts).metrics()
        down = plan(graph, sil, den, "optimal", None, opts).metrics()
        out["tunnel"][label] = {"denver_to_silverthorne_kwh": up["energy_kwh"],
                                "silverthorne_to_denver_kwh": down["energy_kwh"],
                                "difference_kwh": up["energy_kwh"] - down["energy_kwh"],
                                "climb_m": up["climb_m"], "descent_m": up["descent_m"]}
    sf, _ = resolve(graph, "San Francisco")
    ny, _ = resolve(graph, "New York")
    have = available_planners()
    for name in (p for p in PLANNERS if p in have):
        out["sfny"][name] = {}
        for label, opts in (("terrain", PlanOptions()), ("flat", PlanOptions(terrain=False))):
            trip, med = _timed(graph, sf, ny, name, opts, runs)
            m = trip.metrics()
            out["sfny"][name][label] = {**{k: m[k] for k in COLS}, "feasible": trip.feasible,
                                        "planning_s_median": med}
    out["load_avg_end"] = list(os.getloadavg())
    return out


def to_markdown(res: dict) -> str:
    t = res["tunnel"]
    lines = ["# Terrain vs flat roads", "",
             f"Measured on {res['cpus']} cores, load {res['load_avg'][0]:.1f} at start, "
             f"{res['load_avg_end'][0]:.1f} at the end; planning times are warm medians of {res['runs']} runs.", "",
             "## Denver <-> Silverthorne CO (Eisenhower Tunnel), `optimal`, default options", "",
             "| | Denver -> Silverthorne (kWh) | Silverthorne -> Denver (kWh) | difference (kWh) | climb / descent (m) |",
             "|---|---|---|---|---|"]
    for label in ("terrain", "flat"):
        r = t[label]
        lines.append(f"| {label} | {r['denver_to_silverthorne_kwh']:.2f} | {r['silverthorne_to_denver_kwh']:.2f} | "
                     f"{r['difference_kwh']:.2f} | {r['climb_m']:,.0f} / {r['descent_m']:,.0f} |")
    lines += ["", "## San Francisco -> New York, default options, terrain vs flat", "",
              "| planner | roads | energy (kWh) | stops | total (h) | min SoC (%) | arrival SoC (%) | climb (m) | "
              "distance (km) | planning (s) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, per in res["sfny"].items():
        for label, r in per.items():
            ok = "" if r["feasible"] else " (infeasible)"
            lines.append(f"| `{name}`{ok} | {label} | {r['energy_kwh']:.1f} | {r['charging_stops']} | {r['total_h']:.2f} | "
                         f"{r['min_soc_pct']:.1f} | {r['arrival_soc_pct']:.1f} | {r['climb_m']:,.0f} | "
                         f"{r['distance_km']:,.0f} | {r['planning_s_median']:.2f} |")
    return "\n".join(lines) + "\n"


def figure(path: Path) -> None:
    """Elevation (m) and SoC (%) along the ``optimal`` SF -> NY route with terrain, against distance (km)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    graph = load_region("us")
    sf, _ = resolve(graph, "San Francisco")
    ny, _ = resolve(graph, "New York")
    trip = plan(graph, sf, ny, "optimal", None, PlanOptions())
    flat = plan(graph, sf, ny, "optimal", None, replace(PlanOptions(), terrain=False))
    km = np.cumsum([0.0] + [s.length_km for s in trip.steps])
    z = np.array([trip.start["elevation_m"]] + [s.elevation_m for s in trip.steps])
    soc = np.array([trip.initial_soc_pct] + [s.soc_pct for s in trip.steps])
    km_f = np.cumsum([0.0] + [s.length_km for s in flat.steps])
    soc_f = np.array([flat.initial_soc_pct] + [s.soc_pct for s in flat.steps])
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 5.2), sharex=True, gridspec_kw={"height_ratios": [1, 1.2]})
    ax1.fill_between(km, z, color="#8c6d46", alpha=0.45, lw=0)
    ax1.plot(km, z, color="#5a4322", lw=1.0)
    ax1.set_ylabel("elevation (m)")
    m = trip.metrics()
    ax1.set_title(f"San Francisco -> New York, optimal plan with terrain: climb {m['climb_m']:,.0f} m, "
                  f"descent {m['descent_m']:,.0f} m (ITU-R P.1511 5' grid)", fontsize=10)
    ax2.plot(km, soc, color="#1f77b4", lw=1.2, label=f"terrain: {m['total_h']:.2f} h, {m['charging_stops']} stops")
    mf = flat.metrics()
    ax2.plot(km_f, soc_f, color="#aaaaaa", lw=1.0, ls="--",
             label=f"flat (paper's assumption): {mf['total_h']:.2f} h, {mf['charging_stops']} stops")
    ax2.axhline(10.0, color="#d62728", lw=0.8, ls=":", label="10 % reserve")
    ax2.set_ylabel("SoC (%)")
    ax2.set_xlabel("distance driven (km)")
    ax2.set_ylim(0, 100)
    ax2.legend(loc="upper right", fontsize=8)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="timed runs per planner after one warm-up (default 3)")
    ap.add_argument("--out", type=Path, default=None,
                    help="folder for terrain.json/.md (default $VEGA_CACHE/runs/terrain; tracked results only "
                         "with an explicit --out benchmarks/results)")
    ap.add_argument("--figure", type=Path, default=None, help="also draw the SF -> NY elevation/SoC profile PNG")
    args = ap.parse_args()
    out = args.out or runs_dir() / "terrain"
    res = run(args.runs)
    out.mkdir(parents=True, exist_ok=True)
    (out / "terrain.json").write_text(json.dumps(res, indent=2))
    (out / "terrain.md").write_text(to_markdown(res))
    print(to_markdown(res))
    print(f"wrote {out / 'terrain.json'} and .md")
    if args.figure:
        figure(args.figure)


if __name__ == "__main__":
    main()
