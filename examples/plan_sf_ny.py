"""Plan San Francisco -> New York with every planner and print the paper's Table III metrics.

    VEGA_MIRROR=../shared/data .venv/bin/python examples/plan_sf_ny.py [--region fr --from Paris --to Toulouse] [--paper]

The realistic defaults (10 % reserve and arrival, 5 min per stop, each site's own power, the newest chargers),
or with ``--paper`` the paper's setting (``PlanOptions.paper()``).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

from vega_core.graph import load_region
from vega_core.planners.api import plan_places
from vega_core.planners.trip import PlanOptions


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--region", default="us")
    ap.add_argument("--from", dest="from_", default="San Francisco")
    ap.add_argument("--to", default="New York")
    ap.add_argument("--overhead", type=float, default=None, help="minutes per charging stop (default 5; paper 0)")
    ap.add_argument("--paper", action="store_true", help="the paper's setting")
    args = ap.parse_args()

    options = PlanOptions.paper() if args.paper else PlanOptions()
    if args.overhead is not None:
        options = replace(options, stop_overhead_min=args.overhead)
    # built from the sources on first use, then loaded from the cache; one graph per charger network
    graph = load_region(args.region, chargers=options.chargers)
    print(f"{'planner':10s} {'km':>8s} {'drive h':>8s} {'charge h':>9s} {'total h':>8s} {'stops':>6s} {'min SoC':>8s} "
          f"{'arrival':>8s}")
    for planner in ("optimal", "astar", "dijkstra", "vega"):
        try:
            trip = plan_places(graph, args.from_, args.to, planner=planner, options=options)
        except (ValueError, FileNotFoundError) as exc:
            print(f"{planner:10s} failed: {exc}")
            continue
        m = trip.metrics()
        print(f"{planner:10s} {m['distance_km']:8.1f} {m['driving_h']:8.2f} {m['charging_h']:9.2f} "
              f"{m['total_h']:8.2f} {m['charging_stops']:6d} {m['min_soc_pct']:7.1f}% {m['arrival_soc_pct']:7.1f}%"
              + ("" if trip.feasible else f"  INFEASIBLE: {trip.reason}"))


if __name__ == "__main__":
    main()
