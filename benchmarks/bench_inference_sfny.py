"""Warm planning time of one planner on SF->NY (default ``vega``, the US graph, the paper's PINO Model 3, the default
trip options): in this fresh process one plan to warm up, then ``--runs`` timed plans; prints one JSON line
(median, min, load before, trip hours, the code's git revision).

Side by side against other code: run it alternately with ``PYTHONPATH`` pointing at a git worktree of that code,
e.g.::

    git worktree add /tmp/base REV
    for b in 1 2 3; do
        PYTHONPATH=/tmp/base .venv/bin/python benchmarks/bench_inference_sfny.py
        .venv/bin/python benchmarks/bench_inference_sfny.py
    done

Writes nothing unless ``--out FILE`` (appends the JSON line).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planner", default="vega")
    ap.add_argument("--runs", type=int, default=15, help="timed plans after the warm-up (default 15)")
    ap.add_argument("--out", help="append the JSON line to this file")
    a = ap.parse_args(argv)
    if a.runs < 1:
        raise SystemExit("--runs must be >= 1")

    import vega_core
    from vega_core.graph import load_region
    from vega_core.planners.api import resolve
    from vega_core.planners.bench import ROUTES
    from vega_core.planners.registry import get_planner
    from vega_core.planners.trip import PlanOptions
    from vega_core.vehicles.load import load_vehicle

    root = Path(vega_core.__file__).resolve().parents[1]
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        rev = "unknown"
    g = load_region("us", quiet=True)
    route = next(r for r in ROUTES if r.key == "sf-ny")
    (s, _), (t, _) = resolve(g, route.origin), resolve(g, route.dest)
    car, opts = load_vehicle("model3-pino"), PlanOptions()
    fn = get_planner(a.planner).fn
    trip = fn(g, s, t, car, opts)
    load0 = os.getloadavg()[0]
    times = []
    for _ in range(a.runs):
        t0 = time.perf_counter()
        trip = fn(g, s, t, car, opts)
        times.append(time.perf_counter() - t0)
    row = {"code": rev, "root": str(root), "planner": a.planner, "median_s": statistics.median(times),
           "min_s": min(times), "runs": a.runs, "load_before": load0, "trip_h": trip.metrics()["total_h"],
           "corridor": trip.options.get("corridor")}
    print(json.dumps(row))
    if a.out:
        with open(a.out, "a") as f:
            f.write(json.dumps(row) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
