"""``vega serve`` under load: N concurrent tabs each asking for a plan, peak server memory and time per plan.

Starts the explorer's viser server on 127.0.0.1 (port chosen by the OS) for the region in a child process,
gives it ``--clients`` stand-in tabs (``ExplorerSession`` on the server's GUI and scene, the way the tests
drive the app without a browser), and has every tab press **Plan** at the same moment: the region's preset trip (SF → NY for
``us``) for every tab (``--trips preset``) or seeded random long pairs (``--trips random``). A tab refused because the queue is full
retries every ``--retry-s`` seconds, like a user pressing Plan again. Measured:

- peak RSS of the server process: the kernel's high-water mark (``ru_maxrss``, includes loading the graph)
  and the RSS sampled by this (parent) process every 20 ms while the tabs plan, with the baseline before;
- per tab, from its first Plan press to its routes drawn (``request_to_routes_s``: queue wait + planners +
  drawing, server side; no browser): median and max, with the refusals and queue positions it saw;
- the queue: workers, bound, most waiting, refusals; the machine's load average before and after.

``--compare-unbounded`` also runs the old behaviour in a second child process (every tab's planners at once:
``plan_workers = clients x planners``, no refusals) for the comparison.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_serve.py [--region us] [--clients 20]
        [--trips preset|random] [--plan-workers N] [--compare-unbounded] [--out benchmarks/results/serve.json]

Writes ``benchmarks/results/serve.json`` and ``serve.md`` (refuses to overwrite another file without --out).
Traffic: none on the network beyond binding 127.0.0.1; bounded by ``--timeout`` seconds per run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DEFAULT_OUT = ROOT / "benchmarks" / "results" / "serve.json"  #: the tracked results (written only with --out)
TARGET_PEAK_MB = 2048.0


# ---------------------------------------------------------------------------------------------- child: the server
def _random_pairs(graph, n: int, seed: int, min_km: float = 2000.0) -> list[tuple[int, int]]:
    import numpy as np

    from vega_core.geo import haversine_km

    rng = np.random.default_rng(seed)
    out: list[tuple[int, int]] = []
    while len(out) < n:
        a, b = (int(x) for x in rng.integers(0, graph.n_nodes, 2))
        if haversine_km(graph.lat_deg[a], graph.lon_deg[a], graph.lat_deg[b], graph.lon_deg[b]) >= min_km:
            out.append((a, b))
    return out


def run_server(a: argparse.Namespace) -> dict:
    """Child process: the server with ``a.clients`` stand-in tabs planning at once; returns the record."""
    import resource

    import viser

    from vega_core.graph import load_region, region_projection
    from vega_viz.app import ExplorerApp, ExplorerSession

    t0 = time.perf_counter()
    graph = load_region(a.region, quiet=True)
    app = ExplorerApp(graph, region_projection(a.region), plan_workers=a.plan_workers, max_queued=a.max_queued,
                      max_rss_mb=a.max_rss_mb)
    if a.unbounded:  # the old behaviour: every tab's planners at once, nothing refused
        app.queue.configure(a.clients * len(app.planners), a.clients, None)
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        app.attach(srv)
        warm = app.warm_up()
        tabs = [ExplorerSession(app, srv.scene, srv.gui) for _ in range(a.clients)]
        if a.trips == "random":
            for s, (u, v) in zip(tabs, _random_pairs(graph, a.clients, a.seed), strict=True):
                s.set_trip(app.endpoint(u), app.endpoint(v))
        else:
            for s in tabs:
                s.apply_preset(app.preset_names[0])
        ready_s = time.perf_counter() - t0
        print("READY", flush=True)
        sys.stdin.readline()  # the parent has its RSS baseline: go
        go = threading.Barrier(a.clients)
        recs: list[dict] = [{} for _ in tabs]

        def tab(i: int, s: ExplorerSession) -> None:
            go.wait()
            t_first = time.perf_counter()
            refusals = 0
            while not s.request_plan():
                refusals += 1
                if time.perf_counter() - t_first > a.timeout:
                    recs[i] = {"error": s.messages[-1] if s.messages else "refused"}
                    return
                time.sleep(a.retry_s)
            t_accept = time.perf_counter()
            if not s.wait(a.timeout):
                recs[i] = {"error": "timed out"}
                return
            t_end = time.perf_counter()
            recs[i] = {"first_press_to_routes_s": t_end - t_first, "accepted_to_routes_s": t_end - t_accept,
                       "refusals": refusals,
                       "first_position": list(s.queue_positions[0]) if s.queue_positions else None,
                       "positions_shown": len(s.queue_positions), "queued_s": s.timings.get("queued_s"),
                       "planning_and_drawing_s": s.timings.get("total_s"),
                       "feasible": {n: t.feasible for n, t in s.trips.items()}, "errors": dict(s.errors)}

        threads = [threading.Thread(target=tab, args=(i, s)) for i, s in enumerate(tabs)]
        t_run = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join(a.timeout + 30)
        wall = time.perf_counter() - t_run
    finally:
        srv.stop()
    ok = [r for r in recs if "first_press_to_routes_s" in r]
    times = [r["first_press_to_routes_s"] for r in ok]
    q = app.queue
    return {
        "config": "unbounded (old behaviour)" if a.unbounded else "bounded queue",
        "clients": a.clients, "trips": a.trips if a.trips == "random" else app.preset_names[0],
        "planners": [n for n in app.planners if tabs[0].panels.planner_enabled(n)],
        "graph_nodes": graph.n_nodes, "plan_workers": q.workers, "max_queued": q.max_pending,
        "max_rss_mb_bound": q.max_rss_mb, "server_ready_s": ready_s, "warm_up_s": warm,
        "wall_s": wall, "completed": len(ok), "failed": [r for r in recs if "error" in r],
        "median_plan_s": statistics.median(times) if times else None, "max_plan_s": max(times) if times else None,
        "median_accepted_to_routes_s": statistics.median(r["accepted_to_routes_s"] for r in ok) if ok else None,
        "refusals_total": sum(r["refusals"] for r in ok), "tabs_refused_at_least_once": sum(r["refusals"] > 0
                                                                                            for r in ok),
        "queue_stats": dict(q.stats), "ru_maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "tabs": recs,
    }


# ---------------------------------------------------------------------------------------------- parent: measure
def measure(a: argparse.Namespace, unbounded: bool) -> dict:
    import psutil

    cmd = [sys.executable, __file__, "--child", "--region", a.region, "--clients", str(a.clients), "--trips",
           a.trips, "--seed", str(a.seed), "--retry-s", str(a.retry_s), "--timeout", str(a.timeout)]
    for flag, v in (("--plan-workers", a.plan_workers), ("--max-queued", a.max_queued),
                    ("--max-rss-mb", a.max_rss_mb)):
        if v is not None:
            cmd += [flag, str(v)]
    if unbounded:
        cmd.append("--unbounded")
    load0 = os.getloadavg()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        for line in proc.stdout:
            if line.startswith("READY"):
                break
        else:
            raise RuntimeError(f"the server child exited early ({proc.wait()})")
        ps = psutil.Process(proc.pid)
        base = ps.memory_info().rss / 2**20
        samples: list[float] = []
        stop = threading.Event()

        def sample() -> None:
            while not stop.is_set():
                try:
                    samples.append(ps.memory_info().rss / 2**20)
                except psutil.Error:
                    return
                time.sleep(0.02)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        proc.stdin.write("go\n")
        proc.stdin.flush()
        out = proc.stdout.read()
        proc.wait(a.timeout + 60)
        stop.set()
        sampler.join(2)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    if proc.returncode != 0:
        raise RuntimeError(f"the server child failed with exit code {proc.returncode}")
    rec = json.loads(out.strip().splitlines()[-1])
    rec["rss_baseline_mb"] = base
    rec["rss_peak_sampled_mb"] = max(samples) if samples else None
    rec["rss_samples"] = len(samples)
    rec["load_avg_before"] = list(load0)
    rec["load_avg_after"] = list(os.getloadavg())
    return rec


def markdown(res: dict) -> str:
    lines = [f"# `vega serve` under load: {res['clients']} concurrent tabs, region {res['region']}", "",
             f"{res['machine']['cores']} cores ({res['machine']['cpu']}), {res['date']}; trips: {res['trips']}; "
             f"planners: {', '.join(res['runs'][0]['planners'])}. Per tab: first Plan press to routes drawn "
             "(server side, queue wait included; a refused tab retries every "
             f"{res['retry_s']:g} s). Peak RSS: the server process's high-water mark (ru_maxrss, includes "
             "loading the graph) and the RSS sampled every 20 ms while the tabs plan." +
             (f" {res['note']}" if res.get("note") else ""), "",
             "| run | workers | queue bound | peak RSS (MB) | sampled peak (MB) | baseline (MB) | median plan (s) | "
             "max plan (s) | wall (s) | completed | refusals | most waiting | load avg before → after |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in res["runs"]:
        lines.append(
            f"| {r['config']} | {r['plan_workers']} | {r['max_queued']} | {r['ru_maxrss_mb']:,.0f} | "
            f"{r['rss_peak_sampled_mb'] or 0:,.0f} | {r['rss_baseline_mb']:,.0f} | {r['median_plan_s'] or 0:.2f} | "
            f"{r['max_plan_s'] or 0:.2f} | {r['wall_s']:.1f} | {r['completed']}/{r['clients']} | "
            f"{r['refusals_total']} ({r['tabs_refused_at_least_once']} tabs) | {r['queue_stats']['max_pending']} | "
            f"{r['load_avg_before'][0]:.2f} → {r['load_avg_after'][0]:.2f} |")
    b = res["runs"][0]
    lines += ["", f"Target: peak < {TARGET_PEAK_MB:,.0f} MB with {res['clients']} tabs: "
              f"**{'met' if b['ru_maxrss_mb'] < TARGET_PEAK_MB else 'not met'}** "
              f"({b['ru_maxrss_mb']:,.0f} MB, bounded queue)."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--region", default="us")
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--trips", choices=("preset", "random"), default="preset",
                    help="preset: the region's preset trip for every tab (SF → NY for us); random: long pairs")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plan-workers", type=int, default=None, help="default: one per core (the app's default)")
    ap.add_argument("--max-queued", type=int, default=None, help="default: 4 x plan workers")
    ap.add_argument("--max-rss-mb", type=float, default=None)
    ap.add_argument("--retry-s", type=float, default=0.5, help="a refused tab presses Plan again after this")
    ap.add_argument("--timeout", type=float, default=240.0, help="seconds per run at most")
    ap.add_argument("--compare-unbounded", action="store_true", help="also run the old behaviour (more memory!)")
    ap.add_argument("--out", default=None, help=f"JSON output (default $VEGA_CACHE/runs/bench_serve/serve.json; pass "
                                                f"{DEFAULT_OUT.relative_to(ROOT)} to replace the tracked results; .md beside)")
    ap.add_argument("--note", default="", help="free text stored with the results (e.g. which planner code ran)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--unbounded", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if not 1 <= a.clients <= 64:
        ap.error("--clients must be in 1..64")
    if a.child:
        print(json.dumps(run_server(a)), flush=True)
        return 0
    from vega_core.paths import runs_dir

    out = Path(a.out) if a.out else runs_dir() / "bench_serve" / "serve.json"
    if a.out is None and out.exists() and '"benchmark": "vega serve under load"' not in out.read_text(errors="replace"):
        ap.error(f"{out} exists and is not this benchmark's: pass --out to overwrite it")
    runs = [measure(a, unbounded=False)]
    print(json.dumps({k: v for k, v in runs[0].items() if k != "tabs"}, indent=1), flush=True)
    if a.compare_unbounded:
        runs.append(measure(a, unbounded=True))
        print(json.dumps({k: v for k, v in runs[1].items() if k != "tabs"}, indent=1), flush=True)
    res = {"benchmark": "vega serve under load", "region": a.region, "clients": a.clients, "trips": a.trips,
           "seed": a.seed, "retry_s": a.retry_s, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                       "host": platform.node()},
           "note": a.note, "target_peak_mb": TARGET_PEAK_MB, "runs": runs}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    out.with_suffix(".md").write_text(markdown(res))
    print(markdown(res))
    print(f"wrote {out} and {out.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
