"""Server-side Plan timing of the explorer: the region's preset trip with the default (ticked) planners, run
serially (``plan_workers = 1``) and concurrently (``plan_workers = 2``), alternating, no browser.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_plan_threads.py [--region us] [--reps 4]

Writes ``$VEGA_CACHE/runs/bench_plan_threads/plan_threads_<region>.json`` (per-run totals and per-planner seconds,
medians) unless ``--out`` names the file (pass ``benchmarks/results/plan_threads_us.json`` to replace the tracked one).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--region", default="us")
    ap.add_argument("--reps", type=int, default=4)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    import viser

    from vega_core.graph import load_region, region_projection
    from vega_viz.app import ExplorerApp, ExplorerSession

    app = ExplorerApp(load_region(a.region, quiet=True), region_projection(a.region))
    app.warm_up()
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        s = ExplorerSession(app, srv.scene, srv.gui)
        preset = app.preset_names[0]
        runs: dict[int, list] = {1: [], 2: []}
        for _ in range(a.reps):
            for w in runs:
                app.plan_workers = w
                s.apply_preset(preset)
                if not s.request_plan(blocking=True):
                    raise RuntimeError(s.messages[-1])
                runs[w].append({"total_s": s.timings["total_s"], "planners_s": dict(s.timings["planners_s"])})
                print(w, round(s.timings["total_s"], 3), flush=True)
    finally:
        srv.stop()
    res = {"region": a.region, "preset": preset, "planners": list(s.trips), "load_avg": os.getloadavg(),
           "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()},
           "median_total_s": {str(w): statistics.median(r["total_s"] for r in v) for w, v in runs.items()},
           "runs": {str(w): v for w, v in runs.items()}}
    from vega_core.paths import runs_dir

    out = Path(a.out) if a.out else runs_dir() / "bench_plan_threads" / f"plan_threads_{a.region}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    print(json.dumps(res["median_total_s"]), f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
