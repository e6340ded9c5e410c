"""Planner benchmarks beyond ``vega bench``: cold vs warm JIT and the w_e / stop-overhead sensitivity.

Usage: ``VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_planners.py``
Writes ``benchmarks/results/planners_jit.json`` and ``benchmarks/results/planners_sweep.{json,md}``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from vega_core.planners.bench import DEFAULT_OUT, machine_info, run_sweep

CHILD = """
import time, json
t0 = time.perf_counter()
from vega_core.graph import load_region
from vega_core.planners.api import plan_places
g = load_region('us', quiet=True)
t1 = time.perf_counter()
out = {'graph_load_s': t1 - t0}
for name in ('astar', 'optimal', 'dijkstra'):
    runs = [plan_places(g, 'San Francisco', 'New York', planner=name).planning_s for _ in range(4)]
    out[name] = {'first_s': runs[0], 'warm_s': sorted(runs[1:])[1]}
print(json.dumps(out))
"""


def jit_timings() -> dict:
    """SF->NY planning time in a fresh process with an empty numba cache (cold: compiles) and again with
    the cache just written (warm start: loads machine code)."""
    res = {"machine": machine_info()}
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        for label in ("cold_cache", "warm_cache"):
            p = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
            res[label] = json.loads(p.stdout.strip().splitlines()[-1])
    return res


if __name__ == "__main__":
    out = Path(DEFAULT_OUT)
    out.mkdir(parents=True, exist_ok=True)
    jit = jit_timings()
    (out / "planners_jit.json").write_text(json.dumps(jit, indent=2))
    print(json.dumps(jit, indent=2))
    run_sweep()  # w_e, overhead and bin-width tables (us + fr)
    print((out / "planners_sweep.md").read_text())
