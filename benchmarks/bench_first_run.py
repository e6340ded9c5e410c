"""How long a new user's first ``vega plan`` takes: wall seconds of one fresh process, in three states.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_first_run.py [--runs 3] [--out FILE.json]

States (each run in a fresh process with its own empty folders, so nothing is shared between runs):

- ``cold``: empty graph cache and empty numba cache: a ``pip install .`` without ``vega warmup`` (the first
  trip compiles every kernel it needs);
- ``after_setup``: empty graph cache, kernels compiled by ``vega warmup`` (what ``scripts/setup`` leaves):
  the first trip builds the region graph;
- ``warm``: graph and kernels cached (every later run).

The trip is Paris -> Toulouse with the default planner (``astar``) and, for the last two states, the learned
``vega`` planner as well. Medians of ``--runs`` runs; the load average is recorded before and after (the
machine is shared). Writes ``$VEGA_CACHE/runs/bench_first_run/first_run.json`` (+ ``.md``) unless ``--out``
names the file. Target (issue 29): <= 10 s wall from an empty graph cache after setup.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _results import write_json_md  # noqa: E402

TRIP = ["plan", "--region", "fr", "--from", "Paris", "--to", "Toulouse"]


def _run(vega: str, args: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    r = subprocess.run([vega, *args], env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed (rc {r.returncode}): {r.stderr[-400:]}")
    return dt


def measure(vega: str, runs: int) -> dict:
    base = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "VEGA_CACHE")}
    out: dict = {}
    warm_numba = Path(tempfile.mkdtemp(prefix="vega-bench-numba-warm-"))
    env_w = dict(base, NUMBA_CACHE_DIR=str(warm_numba), VEGA_CACHE=tempfile.mkdtemp(prefix="vega-bench-cache-"))
    t0 = time.perf_counter()
    subprocess.run([vega, "warmup", "--quiet"], env=env_w, check=True, capture_output=True)
    out["warmup_s"] = round(time.perf_counter() - t0, 2)
    states = {"cold": [("astar", TRIP)], "after_setup": [("astar", TRIP), ("vega", [*TRIP, "--planner", "vega"])],
              "warm": [("astar", TRIP), ("vega", [*TRIP, "--planner", "vega"])]}
    for state, trips in states.items():
        for planner, args in trips:
            times = []
            for _ in range(runs):
                tmp = Path(tempfile.mkdtemp(prefix="vega-bench-first-"))
                env = dict(base, VEGA_CACHE=str(tmp / "cache"))
                env["NUMBA_CACHE_DIR"] = str(tmp / "numba") if state == "cold" else str(warm_numba)
                if state == "warm":
                    env["VEGA_CACHE"] = env_w["VEGA_CACHE"]
                    _run(vega, args, env)  # fills the graph cache once
                times.append(_run(vega, args, env))
                shutil.rmtree(tmp, ignore_errors=True)
            out[f"{state}/{planner}"] = {"median_s": round(statistics.median(times), 2),
                                         "min_s": round(min(times), 2), "max_s": round(max(times), 2)}
            print(state, planner, out[f"{state}/{planner}"], flush=True)
    shutil.rmtree(warm_numba, ignore_errors=True)
    shutil.rmtree(env_w["VEGA_CACHE"], ignore_errors=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs per state and planner (default 3)")
    ap.add_argument("--out", help="output JSON (default $VEGA_CACHE/runs/bench_first_run/first_run.json)")
    a = ap.parse_args(argv)
    from vega_core.paths import runs_dir

    if not os.environ.get("VEGA_MIRROR"):
        raise SystemExit("set VEGA_MIRROR (e.g. ../shared/data): the trip builds the French graph from it")
    out = Path(a.out) if a.out else runs_dir() / "bench_first_run" / "first_run.json"
    vega = str(Path(sys.executable).with_name("vega"))
    doc = {"loadavg_before": [round(x, 2) for x in os.getloadavg()], "cores": os.cpu_count(), "runs": a.runs,
           "trip": " ".join(TRIP)}
    doc["results"] = measure(vega, a.runs)
    doc["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    rows = [f"| {k} | {v['median_s']} | {v['min_s']} | {v['max_s']} |" for k, v in doc["results"].items()
            if isinstance(v, dict)]
    md = (f"# First run: `vega {' '.join(TRIP)}`, fresh process, wall seconds\n\n"
          f"Medians of {a.runs} runs; load average before {doc['loadavg_before']}, after {doc['loadavg_after']} "
          f"({doc['cores']} cores). `vega warmup` itself: {doc['results']['warmup_s']} s.\n\n"
          "- cold: empty graph cache and numba cache (a wheel install without `vega warmup`)\n"
          "- after_setup: empty graph cache, kernels compiled by `vega warmup` (what `scripts/setup` leaves)\n"
          "- warm: everything cached\n\n"
          "| state / planner | median s | min s | max s |\n|---|---|---|---|\n" + "\n".join(rows) + "\n")
    write_json_md(out, doc, md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
