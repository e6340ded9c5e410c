"""``vega batch`` throughput: pairs/minute on ``us`` for 1, 2, ... workers, local processes and Ray, with
``optimal`` and ``vega``; and one big run (``--big N`` random US pairs in one ``vega batch`` command: wall time,
peak memory of the whole process tree).

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_batch.py [--pairs 24] [--workers 1 2]
        [--planners optimal vega] [--no-ray] [--big 10000 --big-planners optimal --big-workers 2 [--only-big]]
        [--out benchmarks/results/batch.json]

Each throughput run plans the same random US pairs (``--seed``) from a fresh output, so the wall time
includes starting the workers and loading the graph in each (what a user waits for). Results go to
``$VEGA_CACHE/runs/bench_batch/batch.{json,md}`` unless ``--out`` names the JSON file (the ``.md`` is written
beside it). The big run is resumable: re-running the same command continues it (``--big-resume``), and what
was finished is reported honestly (rows planned, wall time of each attempt).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from datetime import UTC, datetime
from pathlib import Path


def _tree_rss_mb(root: int) -> tuple[float, int]:
    """Resident memory of ``root`` and all its descendants, MB, and their number (from /proc)."""
    try:
        import psutil
    except ImportError:  # pragma: no cover - psutil comes with rerun-sdk
        return 0.0, 0
    try:
        p = psutil.Process(root)
        procs = [p, *p.children(recursive=True)]
    except psutil.Error:
        return 0.0, 0
    total = 0
    for q in procs:
        try:
            total += q.memory_info().rss
        except psutil.Error:
            pass
    return total / 2**20, len(procs)


class PeakMemory:
    """Samples the RSS of a process tree every ``every_s`` in a thread; ``peak_mb`` is the largest sum seen."""

    def __init__(self, pid: int, every_s: float = 0.5) -> None:
        self.pid, self.every_s = pid, every_s
        self.peak_mb, self.peak_procs = 0.0, 0
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            mb, n = _tree_rss_mb(self.pid)
            if mb > self.peak_mb:
                self.peak_mb, self.peak_procs = mb, n
            self._stop.wait(self.every_s)

    def __enter__(self) -> PeakMemory:
        self._t.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._t.join()


def throughput(pairs, planner: str, backend: str, workers: int, out_dir: Path) -> dict:
    """One ``run_batch`` of ``pairs`` with one planner: pairs/min and peak tree RSS (this process + workers)."""
    from vega_core.batch import run_batch

    out = out_dir / f"{planner}_{backend}_{workers}.jsonl"
    with PeakMemory(os.getpid()) as mem:
        res = run_batch(pairs, region="us", planners=(planner,), backend=backend, workers=workers, out=out,
                        overwrite=True)
    plan_s = sorted(r["planning_s"] for r in res.rows if r["planning_s"] is not None)
    return {"planner": planner, "backend": backend, "workers": res.workers, "pairs": res.planned,
            "wall_s": round(res.wall_s, 2), "pairs_per_min": round(res.pairs_per_min, 1), "counts": res.counts,
            "planning_s_sum": round(sum(plan_s), 2),
            "planning_s_median": round(plan_s[len(plan_s) // 2], 3) if plan_s else None,
            "peak_rss_mb": round(mem.peak_mb), "loadavg_after": [round(x, 2) for x in os.getloadavg()]}


def big_run(n: int, seed: int, planners: list[str], workers: int, out: Path, resume: bool) -> dict:
    """``vega batch --region us --random n`` as one command (a child process), with wall time and peak RSS
    of its whole process tree."""
    vega = Path(sys.executable).with_name("vega")
    cmd = [str(vega), "batch", "--region", "us", "--random", str(n), "--seed", str(seed), "--planner",
           ",".join(planners), "--workers", str(workers), "--out", str(out), "--quiet"]
    if not resume:
        cmd.append("--overwrite")
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    with PeakMemory(proc.pid, every_s=1.0) as mem:
        text, _ = proc.communicate()
    wall = time.perf_counter() - t0
    from vega_core.batch import read_rows

    rows = read_rows(out)
    counts = {s: sum(r["status"] == s for r in rows) for s in ("feasible", "infeasible", "error")}
    return {"command": " ".join(["vega", *cmd[1:]]), "returncode": proc.returncode, "wall_s": round(wall, 1),
            "peak_rss_mb": round(mem.peak_mb), "peak_processes": mem.peak_procs, "rows_in_output": len(rows),
            "pairs_done": len({r["pair_id"] for r in rows}), "counts": counts,
            "output_bytes": out.stat().st_size if out.exists() else 0, "summary": text.strip().splitlines()[-2:],
            "loadavg_after": [round(x, 2) for x in os.getloadavg()]}


def to_markdown(res: dict) -> str:
    lines = [f"# vega batch on us ({res['date_utc']}, {res['machine']['cores']} cores, load before "
             f"{res['loadavg_before']})", ""]
    if res["throughput"]:
        lines += ["| planner | backend | workers | pairs | wall (s) | pairs/min | planning median (s) | "
                  "peak RSS (MB) |", "|---|---|---|---|---|---|---|---|"]
        for r in res["throughput"]:
            lines.append(f"| `{r['planner']}` | {r['backend']} | {r['workers']} | {r['pairs']} | {r['wall_s']} | "
                         f"{r['pairs_per_min']} | {r['planning_s_median']} | {r['peak_rss_mb']} |")
    if res.get("big"):
        b = res["big"]
        lines += ["", f"Big run: `{b['command']}`: {b['pairs_done']} pairs / {b['rows_in_output']} rows in the "
                      f"output, wall {b['wall_s']} s, peak RSS of the process tree {b['peak_rss_mb']} MB "
                      f"({b['peak_processes']} processes), return code {b['returncode']}; {b['counts']}."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=24, help="random US pairs per throughput run (default 24)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--planners", nargs="+", default=["optimal", "vega"])
    ap.add_argument("--vega-pairs", type=int, default=None, help="pairs for the vega runs (default: 3 x --pairs)")
    ap.add_argument("--no-ray", action="store_true", help="local processes only")
    ap.add_argument("--only-big", action="store_true", help="skip the throughput runs (the big run alone)")
    ap.add_argument("--big", type=int, default=0, help="also one run of N random US pairs in one command")
    ap.add_argument("--big-planners", nargs="+", default=["optimal"])
    ap.add_argument("--big-workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--big-resume", action="store_true", help="continue the big run's output instead of restarting")
    ap.add_argument("--out", help="output JSON (default $VEGA_CACHE/runs/bench_batch/batch.json; .md beside)")
    a = ap.parse_args(argv)
    from vega_core.batch import random_pairs
    from vega_core.graph import load_region
    from vega_core.paths import runs_dir
    from vega_core.planners.bench import machine_info

    out = Path(a.out) if a.out else runs_dir() / "bench_batch" / "batch.json"
    work = runs_dir() / "bench_batch"
    work.mkdir(parents=True, exist_ok=True)
    res = {"date_utc": datetime.now(UTC).isoformat(timespec="seconds"), "machine": machine_info(),
           "loadavg_before": [round(x, 2) for x in os.getloadavg()], "seed": a.seed, "throughput": []}
    graph = load_region("us", quiet=True)
    backends = ["local"] + ([] if a.no_ray else ["ray"])
    for planner in [] if a.only_big else a.planners:
        n = (a.vega_pairs or 3 * a.pairs) if planner.startswith("vega") else a.pairs
        pairs = random_pairs(graph, n, seed=a.seed)
        for backend in backends:
            for w in a.workers:
                r = throughput(pairs, planner, backend, w, work)
                res["throughput"].append(r)
                print(json.dumps(r), flush=True)
    if a.big:
        res["big"] = big_run(a.big, a.seed, a.big_planners, a.big_workers, work / f"big_{a.big}.jsonl",
                             a.big_resume)
        print(json.dumps(res["big"]), flush=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    out.with_suffix(".md").write_text(to_markdown(res))
    print(to_markdown(res))
    print(f"wrote {out} and {out.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
