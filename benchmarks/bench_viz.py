"""Explorer timings in headless Chromium (software WebGL): first paint, and Plan click to routes, broken down.

Each run starts ``vega serve --region R`` in a subprocess (the clock starts before the process does) through a
thin wrapper that timestamps the server side (``BENCH {json}`` lines on its stdout: plan request received, job
start and end, per-planner seconds, drawing, bytes sent to the tab by message type), opens the page in Chromium,
waits for the network to render (two equal screenshots of the map in a row with drawn pixels), chooses the
region's preset trip, presses Plan and polls screenshots of the map until every planned route's colour is on it
and the map stopped changing. Server and browser timestamps share one clock (``time.monotonic``, system-wide).

Reported per run and as medians over ``--repeat N`` runs (fresh server and browser each):

- ``server_ready_s``, ``first_paint_s`` (both from the server process start);
- ``planners_s`` (each planner's seconds, as the server measured them: they run concurrently on the plan pool),
  ``click_to_planned_s`` (click to the last planner done, server side), ``server_draw_s`` (geometry and messages),
  ``click_to_sent_s`` (click to the server's job end: everything sent);
- ``click_to_status_s`` ("Planned N/M route(s)" visible), ``click_to_first_route_s`` (first screenshot with a
  planner colour), ``click_to_all_routes_s`` (first screenshot with every expected colour),
  ``click_to_routes_s`` (the map then stable: two equal screenshots; the number earlier versions reported),
  ``client_s`` (``click_to_all_routes_s - click_to_sent_s``: the browser receiving and drawing);
- ``sent_bytes`` by message type during the plan, and the load average (1 min) at the start and end of each run.

Screenshots cover only the map box (``--map-box``, default :data:`MAP_BOX`): the canvas between the route panel
and the control panel. Since 2026-12 the box starts right of the route panel (x = 452 CSS px, was 420: 20 px of
the panel were in it, so panel content changing delayed the "two equal screenshots" check of
``click_to_routes_s``); the record and its summary name the box used.

Usage::

    VEGA_MIRROR=../shared/data nice .venv/bin/python benchmarks/bench_viz.py --region us --repeat 3 \\
        --out /tmp/bench_viz_us.json

Prints a Markdown summary and the JSON record; writes them (``.json``, ``.md`` and screenshots next to it) only
to an explicit ``--out``. Needs /usr/bin/chromium and the built region graph (built on demand).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

#: the map between the route panel (docked left once routes exist, ``vega_viz.panels.ROUTE_PANEL_WIDTH_PX`` = 440
#: px wide, plus a 12 px margin for its edge) and the control panel (right), below the notifications, in CSS
#: pixels of the 1400 x 860 page: (x0, y0, x1, y1). Until 2026-12 the box began at x = 420, 20 px inside the route
#: panel, so the panel's own content (the itinerary filling in) kept the "map stable" check waiting; pass
#: ``--map-box 420,160,980,860`` to measure the old way.
MAP_BOX = (452, 160, 980, 860)
OLD_MAP_BOX = (420, 160, 980, 860)  #: the box before 2026-12 (it overlapped the route panel)
#: pixels of a planner's colour (beyond those before the click) that count as its route drawn: routes run side by
#: side, a few pixels apart at the overview, and the selected one (wider, on top) hides much of the others
ROUTE_PX = 40


# ---------------------------------------------------------------------------- server side (the wrapper)
def _serve_instrumented(argv: list[str]) -> int:
    """``vega serve`` with timestamps of the plan job on stdout (``BENCH {json}``); the app is not changed,
    a few of its methods are wrapped (each one only where it exists)."""
    from vega_viz import app as app_mod

    def emit(ev: str, **kw) -> None:
        print("BENCH " + json.dumps({"ev": ev, "t": time.monotonic(), **kw}, default=str), flush=True)

    sent: dict[str, list[int]] = {}
    rec = {"on": False}
    try:  # bytes per message type sent to the tabs while a plan runs (viser internals: optional)
        import msgspec
        from viser.infra import _infra

        orig_queue = _infra.WebsockClientConnection.queue_message

        def queue_message(self, message):
            if rec["on"]:
                try:
                    n = len(msgspec.msgpack.encode(message.as_serializable_dict()))
                except Exception:  # noqa: BLE001 - sizes are a diagnostic only
                    n = 0
                key = type(message).__name__
                name = getattr(message, "name", None)
                if isinstance(name, str) and name.startswith("/trip/"):
                    key += " " + "/".join(name.split("/")[:3])
                c = sent.setdefault(key, [0, 0])
                c[0] += 1
                c[1] += n
            return orig_queue(self, message)

        _infra.WebsockClientConnection.queue_message = queue_message
    except Exception as exc:  # noqa: BLE001
        emit("no_sizes", reason=str(exc))

    sess_cls = app_mod.ExplorerSession

    def wrap(name: str, before=None, after=None) -> None:
        fn = getattr(sess_cls, name, None)
        if fn is None:
            emit("missing", method=name)
            return

        def wrapped(self, *a, **k):
            if before:
                before(self)
            try:
                return fn(self, *a, **k)
            finally:
                if after:
                    after(self)

        setattr(sess_cls, name, wrapped)

    def on_request(_s) -> None:
        sent.clear()
        rec["on"] = True
        emit("request")

    def on_job_end(s) -> None:
        rec["on"] = False
        emit("job_end", timings=getattr(s, "timings", {}), routes=list(getattr(s, "geoms", {})),
             points={n: int(g.xy.shape[0]) for n, g in getattr(s, "geoms", {}).items()},
             sent={k: {"n": v[0], "bytes": v[1]} for k, v in sent.items()})

    wrap("request_plan", before=on_request)
    wrap("_run_job", before=lambda s: emit("job_start"), after=on_job_end)
    wrap("_draw_routes", before=lambda s: emit("draw_start"), after=lambda s: emit("draw_routes_end"))
    from vega_core.cli import main as cli_main

    return cli_main(argv)


# ---------------------------------------------------------------------------- browser side
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _median(values):
    vals = [v for v in values if isinstance(v, int | float)]
    return statistics.median(vals) if vals else None


def run_once(args, out: Path | None, k: int) -> dict:
    """One fresh server + browser: first paint, then the preset trip's Plan click."""
    import numpy as np

    from vega_viz.app import TRIP_PRESETS
    from vega_viz.browser import (
        chromium_page,
        drawn_pixels,
        hue_pixels,
        save_png,
        screenshot_rgb,
        wait_stable,
    )
    from vega_viz.scene import planner_color

    preset = next((p for p, v in TRIP_PRESETS.items() if v[2] == args.region), None)
    box = args.map_box
    port = _free_port()
    cmd = [sys.executable, str(Path(__file__).resolve()), "_serve", "serve", "--region", args.region,
           "--port", str(port)]
    if args.max_segments:
        cmd += ["--max-segments", str(args.max_segments)]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    if args.no_frame:
        env["VEGA_VIZ_NO_FRAME"] = "1"
    rec: dict = {"run": k, "load_avg_1min_at_start": round(os.getloadavg()[0], 2)}
    events: list[dict] = []
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        banner = []
        for line in proc.stdout:
            banner.append(line.rstrip())
            if line.startswith("Open http"):
                break
        else:
            raise RuntimeError("vega serve exited early:\n" + "\n".join(banner))
        rec["server_ready_s"] = time.monotonic() - t0
        rec["server_banner"] = [b for b in banner if b.startswith("VEGA explorer")]
        m = re.search(r"drawn with ([\d,]+) of ([\d,]+) segments", " ".join(banner))
        if m:
            rec["segments_drawn"] = int(m.group(1).replace(",", ""))
            rec["segments_full"] = int(m.group(2).replace(",", ""))

        def reader() -> None:  # keep the pipe drained; collect the wrapper's timestamps
            for line in proc.stdout:
                if line.startswith("BENCH "):
                    try:
                        events.append(json.loads(line[6:]))
                    except ValueError:
                        pass

        threading.Thread(target=reader, daemon=True).start()
        region = (slice(box[1], box[3]), slice(box[0], box[2]))
        with chromium_page() as page:
            page.goto(f"http://127.0.0.1:{port}")
            img0, _ = wait_stable(page, lambda im: drawn_pixels(im[region]) > 8000, args.timeout, region=region)
            rec["first_paint_s"] = time.monotonic() - t0
            if out is not None:
                save_png(img0, out.with_name(f"{out.stem}.run{k}.network.png"), max_width=1000)
            if not preset:
                return rec
            page.get_by_role("combobox", name="Preset").click()
            page.get_by_role("option", name=preset).click()
            page.get_by_text("Ready: press").wait_for(timeout=args.timeout * 1000)
            time.sleep(0.5)
            base = screenshot_rgb(page, box)
            status = page.get_by_text(re.compile(r"Planned \d+/\d+ route"))
            colors = {n: planner_color(n, i) for i, n in enumerate(("astar", "optimal", "dijkstra", "vega"))}
            base_px = {n: hue_pixels(base, c) for n, c in colors.items()}
            t1 = time.monotonic()
            page.get_by_role("button", name="Plan", exact=True).click()
            frames, prev, settled = [], None, None
            while time.monotonic() - t1 < args.timeout:
                img = screenshot_rgb(page, box)
                t = time.monotonic() - t1
                px = {n: hue_pixels(img, c) - base_px[n] for n, c in colors.items()}
                shown = {n for n, v in px.items() if v > args.route_px}
                seen = rec.get("click_to_status_s") is not None or status.count() > 0
                if seen and rec.get("click_to_status_s") is None:
                    rec["click_to_status_s"] = time.monotonic() - t1
                frames.append({"t": round(t, 3), "px": px})
                expected = _expected(events)
                if shown and rec.get("click_to_first_route_s") is None:
                    rec["click_to_first_route_s"] = t
                done = expected is not None and set(expected) & set(colors) <= shown
                if done and rec.get("click_to_all_routes_s") is None:
                    rec["click_to_all_routes_s"] = t
                if done and prev is not None and np.array_equal(img, prev):
                    settled = img
                    rec["click_to_routes_s"] = time.monotonic() - t1
                    break
                prev = img if done else None
            rec["frames"] = frames
            if settled is None:
                if out is not None:
                    save_png(img, out.with_name(f"{out.stem}.run{k}.timeout.png"))
                raise TimeoutError(f"routes not drawn within {args.timeout:.0f} s: last pixels {frames[-1:]}, "
                                   f"server events {[e['ev'] for e in events]}")
            if out is not None:
                save_png(screenshot_rgb(page), out.with_name(f"{out.stem}.run{k}.routes.png"), max_width=1000)
        _server_breakdown(rec, events, t1)
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
    rec["load_avg_1min_at_end"] = round(os.getloadavg()[0], 2)
    return rec


def _expected(events: list[dict]) -> list[str] | None:
    for e in events:
        if e["ev"] == "job_end":
            return list(e.get("routes") or [])
    return None


def _server_breakdown(rec: dict, events: list[dict], t_click: float) -> None:
    """Server-side stages relative to the click (same monotonic clock)."""
    at = {}
    for e in events:
        at.setdefault(e["ev"], e)
    if "request" in at:
        rec["click_to_request_s"] = at["request"]["t"] - t_click
    if "draw_start" in at:
        rec["click_to_planned_s"] = at["draw_start"]["t"] - t_click
    end = at.get("job_end")
    if end is None:
        return
    rec["click_to_sent_s"] = end["t"] - t_click
    tm = end.get("timings") or {}
    rec["planners_s"] = {n: round(v, 3) for n, v in (tm.get("planners_s") or {}).items()}
    for key in ("draw_s", "total_s", "queued_s"):
        if key in tm:
            rec[f"server_{key}"] = tm[key]
    rec["route_points"] = end.get("points")
    rec["sent_bytes"] = end.get("sent")
    if "click_to_all_routes_s" in rec:
        rec["client_s"] = rec["click_to_all_routes_s"] - rec["click_to_sent_s"]


SUMMARY_KEYS = ("server_ready_s", "first_paint_s", "click_to_request_s", "click_to_planned_s", "server_draw_s",
                "click_to_sent_s", "click_to_status_s", "click_to_first_route_s", "click_to_all_routes_s",
                "click_to_routes_s", "client_s", "load_avg_1min_at_start", "load_avg_1min_at_end")


def summarize(runs: list[dict]) -> dict:
    med = {k: _median([r.get(k) for r in runs]) for k in SUMMARY_KEYS}
    names = sorted({n for r in runs for n in (r.get("planners_s") or {})})
    med["planners_s"] = {n: _median([(r.get("planners_s") or {}).get(n) for r in runs]) for n in names}
    kinds = sorted({n for r in runs for n in (r.get("sent_bytes") or {})})
    med["sent_bytes"] = {n: _median([((r.get("sent_bytes") or {}).get(n) or {}).get("bytes") for r in runs])
                         for n in kinds}
    return med


def markdown(rec: dict) -> str:
    med, runs = rec["median"], rec["runs"]

    def f(v):
        return "–" if v is None else f"{v:.2f}"

    lines = [f"# Explorer timings, region `{rec['region']}` ({rec['preset']}), {len(runs)} run(s)", "",
             f"{rec['renderer']}; host {rec['host']}, {rec['cpu_count']} cores; load average (1 min) "
             f"{f(med['load_avg_1min_at_start'])} at the start, {f(med['load_avg_1min_at_end'])} at the end "
             f"(medians); `uptime` at the start: {rec.get('uptime_start', '')}", "",
             f"Map box polled (CSS px, x0,y0,x1,y1): {','.join(str(v) for v in rec.get('map_box') or [])}"
             + (" (the route panel excluded; the box before 2026-12 was 420,160,980,860, 20 px inside the panel)"
                if tuple(rec.get('map_box') or ()) == MAP_BOX else
                " (the old box, 20 px inside the route panel)" if tuple(rec.get('map_box') or ()) == OLD_MAP_BOX
                else ""), "",
             "| stage (s) | median | runs |", "|---|---:|---|"]
    for k in SUMMARY_KEYS:
        if k.startswith("load_avg"):
            continue
        lines.append(f"| {k} | {f(med.get(k))} | {', '.join(f(r.get(k)) for r in runs)} |")
    for n, v in med["planners_s"].items():
        lines.append(f"| planner {n} | {f(v)} | {', '.join(f((r.get('planners_s') or {}).get(n)) for r in runs)} |")
    if med["sent_bytes"]:
        lines += ["", "| sent during the plan | bytes (median) |", "|---|---:|"]
        for n, v in sorted(med["sent_bytes"].items(), key=lambda x: -(x[1] or 0)):
            lines.append(f"| {n} | {v:,.0f} |" if v is not None else f"| {n} | – |")
    pts = runs[-1].get("route_points") if runs else None
    if pts:
        lines += ["", "Route points (full detail): " + ", ".join(f"{n} {p:,}" for n, p in pts.items())]
    lines += ["", f"Targets: first paint < {rec['targets']['first_paint_s']:g} s, click to all routes < "
                  f"{rec['targets']['click_to_routes_s']:g} s."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["_serve"]:
        return _serve_instrumented(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--region", default="us")
    ap.add_argument("--out", default=None,
                    help="write the JSON record here (and a .md summary and screenshots next to it); default: print only")
    ap.add_argument("--repeat", type=int, default=1, help="runs (fresh server and browser each); medians reported")
    ap.add_argument("--max-segments", type=int, default=None, help="passed to vega serve (network LOD budget)")
    ap.add_argument("--no-frame", action="store_true", help="keep the camera still after planning")
    ap.add_argument("--timeout", type=float, default=180.0, help="seconds to wait for each stage")
    ap.add_argument("--route-px", type=int, default=ROUTE_PX,
                    help="new pixels of a planner's colour that count as its route drawn (default %(default)s)")
    ap.add_argument("--map-box", type=lambda s: tuple(int(v) for v in s.split(",")), default=MAP_BOX,
                    help="x0,y0,x1,y1: the page box (CSS px) polled for the map (default %(default)s)")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    out = Path(args.out) if args.out else None
    from vega_viz.app import TRIP_PRESETS

    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    rec: dict = {"region": args.region,
                 "preset": next((p for p, v in TRIP_PRESETS.items() if v[2] == args.region), None),
                 "max_segments": args.max_segments, "frame_camera": not args.no_frame, "host": platform.node(),
                 "python": platform.python_version(), "renderer": "headless Chromium, SwiftShader (software WebGL)",
                 "cpu_count": os.cpu_count(), "uptime_start": uptime, "map_box": list(args.map_box),
                 "targets": {"first_paint_s": 15.0, "click_to_routes_s": 3.0}}
    runs = []
    for k in range(args.repeat):
        r = run_once(args, out, k)
        runs.append(r)
        print(f"run {k}: " + ", ".join(f"{key} {r[key]:.2f}" for key in SUMMARY_KEYS
                                        if isinstance(r.get(key), float)), flush=True)
    rec["uptime_end"] = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    rec["runs"] = runs
    rec["median"] = summarize(runs)
    md = markdown(rec)
    print(md)
    print(json.dumps({k: v for k, v in rec.items() if k != "runs"}, indent=2))
    if out is not None:
        from _results import write_json_md

        write_json_md(out, rec, md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
