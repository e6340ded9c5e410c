"""Do plans charge at real stations, above the reserve? Every planner, five long routes, both settings.

For SF->NY, Seattle->Miami, LA->Chicago (us), Paris->Toulouse (fr) and Tokyo->Fukuoka (jp), in the realistic
default setting (``PlanOptions()``) and the paper's (``PlanOptions.paper()``), each planner's trip is checked:

- every charge step's lat/lon against the raw site lists (the 2022 CSV, the 2026 US and EU lists, any status):
  distance to the nearest raw site, km (the issue's bar: within 0.3 km);
- the lowest SoC of the trip and the arrival SoC (defaults: never below 10 %);
- stops, access-leg km, total time and planning time.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_stations.py [--out benchmarks/results/stations.json]

Writes ``$VEGA_CACHE/runs/bench_stations/stations.json`` and ``.md`` unless ``--out`` names the JSON file.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

ROUTES = (("sf-ny", "us", "37.7749,-122.4194", "40.7128,-74.0060"),
          ("seattle-miami", "us", "47.6062,-122.3321", "25.7617,-80.1918"),
          ("la-chicago", "us", "34.0522,-118.2437", "41.8781,-87.6298"),
          ("paris-toulouse", "fr", "48.8566,2.3522", "43.6047,1.4442"),
          ("tokyo-fukuoka", "jp", "35.6812,139.7671", "33.5902,130.4017"))
PLANNERS = ("optimal", "astar", "dijkstra", "vega")


def raw_sites() -> tuple[np.ndarray, np.ndarray]:
    """Coordinates of every site of the raw lists (any status), degrees."""
    from vega_core.data.chargers import READERS, read_allsites_json
    from vega_core.data.sources import fetch_file

    lat, lon = [], []
    for key in ("sc-csv-2022", "sc-us-2026", "sc-eu-2026", "sc-allsites-2021"):
        path = fetch_file(key, verify_existing=True)
        s = read_allsites_json(path, open_only=False) if key == "sc-allsites-2021" else READERS[key](path)
        lat.append(s.lat_deg)
        lon.append(s.lon_deg)
    return np.concatenate(lat), np.concatenate(lon)


def nearest_km(lat: float, lon: float, slat: np.ndarray, slon: np.ndarray) -> float:
    from vega_core.geo import haversine_km

    return float(haversine_km(slat, slon, lat, lon).min())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planners", nargs="+", default=list(PLANNERS))
    ap.add_argument("--out", help="output JSON (default $VEGA_CACHE/runs/bench_stations/stations.json)")
    a = ap.parse_args(argv)
    from vega_core.graph import load_region
    from vega_core.paths import runs_dir
    from vega_core.planners.api import plan, resolve
    from vega_core.planners.trip import PlanOptions
    from vega_core.vehicles.load import load_vehicle

    out = Path(a.out) if a.out else runs_dir() / "bench_stations" / "stations.json"
    slat, slon = raw_sites()
    vp = load_vehicle()
    res: dict = {"machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                             "loadavg": [round(x, 2) for x in os.getloadavg()]}, "settings": {}}
    for sname, opts in (("default", PlanOptions()), ("paper", PlanOptions.paper())):
        rows = []
        for key, region, o, d in ROUTES:
            g = load_region(region, chargers=opts.chargers)
            s, _ = resolve(g, o)
            t, _ = resolve(g, d)
            for p in a.planners:
                trip = plan(g, s, t, p, vp, opts)
                m = trip.metrics()
                dist = [nearest_km(st.lat, st.lon, slat, slon) for st in trip.steps if st.action == "charge"]
                rows.append({"route": key, "planner": p, "feasible": trip.feasible, "stops": m["charging_stops"],
                             "charge_steps": len(dist), "max_site_km": max(dist) if dist else None,
                             "min_soc_pct": m["min_soc_pct"], "arrival_soc_pct": m["arrival_soc_pct"],
                             "access_km": m["access_km"], "total_h": m["total_h"],
                             "planning_s": m["planning_s"], "charger_source": g.meta.get("charger_source")})
                print(sname, json.dumps({k: (round(v, 3) if isinstance(v, float) else v)
                                         for k, v in rows[-1].items()}), flush=True)
        ok = [r for r in rows if r["feasible"]]
        res["settings"][sname] = {
            "options": asdict(opts), "rows": rows,
            "all_feasible": len(ok) == len(rows),
            "worst_site_km": max((r["max_site_km"] or 0.0) for r in rows),
            "lowest_soc_pct": min(r["min_soc_pct"] for r in rows)}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    out.with_suffix(".md").write_text(markdown(res))
    print(f"wrote {out}")
    return 0


def markdown(r: dict) -> str:
    lines = ["# Charging at real stations", "", f"machine {r['machine']}", ""]
    for sname, st in r["settings"].items():
        lines += [f"## setting `{sname}`", "", f"options {st['options']}", "",
                  f"all feasible: {st['all_feasible']}; worst charge step to the nearest raw site: "
                  f"{st['worst_site_km']:.3f} km; lowest SoC of any trip: {st['lowest_soc_pct']:.2f} %", "",
                  "| route | planner | feasible | stops | max km to raw site | min SoC % | arrival SoC % | access km "
                  "| total h | plan s |", "|---|---|---|---|---|---|---|---|---|---|"]
        for x in st["rows"]:
            f = lambda v, fmt="{:.2f}": "-" if v is None else fmt.format(v)  # noqa: E731
            lines.append(f"| {x['route']} | {x['planner']} | {x['feasible']} | {x['stops']} | "
                         f"{f(x['max_site_km'], '{:.3f}')} | {f(x['min_soc_pct'])} | {f(x['arrival_soc_pct'])} | "
                         f"{f(x['access_km'])} | {f(x['total_h'])} | {f(x['planning_s'], '{:.3f}')} |")
        lines.append("")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
