"""Benchmark: build / load the region graphs and query nearest nodes; writes JSON (and prints it).

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_graph.py [--regions us fr jp us-core]
        [--repeats 5] [--out benchmarks/results/graph.json]

Each build runs in a fresh temporary cache (``VEGA_CACHE``) from the source tarball (decompression, parsing,
junction dedupe, SCC, CSR, stations attached as nodes with access legs, terrain from the DEM grids (node
elevations, per-edge profiles in sub-segments of at most 1 km; ``terrain_s`` is that step alone), atomic save);
loading is timed in fresh subprocesses
(``load_region`` from the cache, content hash verified) and in-process (``RoadGraph.load``). Nearest-node
timing: scalar queries (one point at a time, KD-tree built beforehand) and one batched query.
Targets (issue 2; the build with terrain, issue 11): build ``us`` < 60 s, load < 0.5 s, nearest node < 1 ms.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))


def _load_subprocess(region: str, env: dict) -> float:
    code = ("import time; t=time.perf_counter(); from vega_core.graph import load_region; "
            f"g=load_region({region!r}, quiet=True); print(time.perf_counter()-t)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def bench_region(region: str, repeats: int) -> dict:
    from vega_core.graph import RoadGraph, build_region
    from vega_core.graph import build as gb

    with tempfile.TemporaryDirectory(prefix="vega-bench-") as tmp:
        os.environ["VEGA_CACHE"] = tmp
        gb.clear_memo()
        t = time.perf_counter()
        build_region(region, quiet=True)  # includes copying sources from the mirror
        first_build_s = time.perf_counter() - t
        builds = []
        for _ in range(max(1, repeats // 2)):
            gb.clear_memo()
            t = time.perf_counter()
            g = build_region(region, force=True, quiet=True)
            builds.append(time.perf_counter() - t)
        path = gb.cache_path(region)
        loads = []
        for _ in range(repeats):
            t = time.perf_counter()
            RoadGraph.load(path)
            loads.append(time.perf_counter() - t)
        env = dict(os.environ, VEGA_CACHE=tmp, OMP_NUM_THREADS="1")
        import_s = float(subprocess.run([sys.executable, "-c", "import time; t=time.perf_counter(); "
                                         "import vega_core.graph; print(time.perf_counter()-t)"], env=env,
                                        capture_output=True, text=True, check=True).stdout.strip())
        sub_loads = [_load_subprocess(region, env) for _ in range(repeats)]
        # nearest-node queries
        rng = np.random.default_rng(0)
        lat0, lon0, lat1, lon1 = g.bbox
        q_lat = rng.uniform(lat0, lat1, 2000)
        q_lon = rng.uniform(lon0, lon1, 2000)
        t = time.perf_counter()
        g.nearest_node(q_lat[0], q_lon[0])  # builds the KD-tree
        kdtree_s = time.perf_counter() - t
        t = time.perf_counter()
        for a, b in zip(q_lat, q_lon, strict=True):
            g.nearest_node(float(a), float(b))
        scalar_ms = (time.perf_counter() - t) / q_lat.size * 1e3
        t = time.perf_counter()
        g.nearest_node(q_lat, q_lon)
        batch_us = (time.perf_counter() - t) / q_lat.size * 1e6
        size_mb = path.stat().st_size / 1e6
    return {
        "region": region, "nodes": g.n_nodes, "edges": g.n_edges, "chargers": int(g.charger_node.size),
        "components_dropped": g.meta["components_dropped"], "cache_file_mb": round(size_mb, 2),
        "first_build_s": round(first_build_s, 3), "build_s_median": round(statistics.median(builds), 3),
        "build_s_all": [round(b, 3) for b in builds],
        "load_s_median_inprocess": round(statistics.median(loads), 4),
        "load_s_median_fresh_process": round(statistics.median(sub_loads), 4),
        "load_s_all_fresh_process": [round(x, 4) for x in sub_loads],
        "import_vega_core_graph_s": round(import_s, 4),
        "kdtree_build_s": round(kdtree_s, 4), "nearest_node_ms_scalar": round(scalar_ms, 4),
        "nearest_node_us_batched": round(batch_us, 3),
        "terrain_s": g.meta["terrain"]["terrain_s"], "sub_segments": g.meta["terrain"]["sub_segments"],
        "terrain_nodes_by_grid": {r["grid"]: r["nodes"] for r in g.meta["terrain"]["grids"]},
        "elev_m_range": [round(x, 1) for x in g.meta["terrain"]["elev_m_range"]],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--regions", nargs="+", default=["us", "us-core", "fr", "jp", "jp-mlit"])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=None, help="output JSON (default $VEGA_CACHE/runs/bench_graph/graph.json; pass "
                                                "benchmarks/results/graph.json to replace the tracked results)")
    args = ap.parse_args(argv)
    if not os.environ.get("VEGA_MIRROR") and (REPO.parent / "shared" / "data").is_dir():
        os.environ["VEGA_MIRROR"] = str(REPO.parent / "shared" / "data")
    from rich.progress import track

    load_before = os.getloadavg()[0]
    rows = [bench_region(r, args.repeats) for r in track(args.regions, description="bench graph")]
    us = next((r for r in rows if r["region"] == "us"), None)
    result = {
        "benchmark": "graph build/load/nearest-node",
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(),
                    # 1-min load average before / after: other processes sharing the cores slow every timing
                    "load_avg_1min": [round(load_before, 2), round(os.getloadavg()[0], 2)]},
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "targets": {"us_build_s": 60, "us_load_s": 0.5, "nearest_node_ms": 1.0},
        "meets_targets": None if us is None else {
            "us_build": us["first_build_s"] < 60, "us_load": us["load_s_median_fresh_process"] < 0.5,
            "nearest_node": us["nearest_node_ms_scalar"] < 1.0},
        "regions": rows,
    }
    from vega_core.paths import runs_dir

    out = Path(args.out) if args.out else runs_dir() / "bench_graph" / "graph.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
