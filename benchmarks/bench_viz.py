"""Explorer timings in headless Chromium (software WebGL): server start to first paint, and Plan click to routes.

Starts ``vega serve --region R`` as a subprocess (the clock starts before the process does), opens the
page in Chromium, waits for the network to render (two equal screenshots in a row with drawn pixels), then
chooses the region's preset trip, presses Plan and waits until every planned route's colour is on the map.

Usage::

    VEGA_MIRROR=../shared/data .venv/bin/python benchmarks/bench_viz.py --region us --out artifacts/bench_viz_us.json

Writes a JSON record (and prints it). Needs /usr/bin/chromium and the built region graph (built on demand).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from vega_viz.app import TRIP_PRESETS  # noqa: E402
from vega_viz.browser import (  # noqa: E402
    chromium_page,
    drawn_pixels,
    hue_pixels,
    save_png,
    screenshot_rgb,
    wait_stable,
)
from vega_viz.scene import planner_color  # noqa: E402

MAP_RIGHT_PX = 990
#: the map without the notification column (top left) and the control panel (right)
MAP_REGION = (slice(0, None), slice(330, MAP_RIGHT_PX))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--region", default="us")
    ap.add_argument("--out", default=None, help="JSON output (default artifacts/bench_viz_<region>.json)")
    ap.add_argument("--max-segments", type=int, default=None, help="passed to vega serve (network LOD budget)")
    ap.add_argument("--no-frame", action="store_true", help="keep the camera still after planning")
    ap.add_argument("--timeout", type=float, default=180.0, help="seconds to wait for each stage")
    args = ap.parse_args(argv)
    out = Path(args.out or REPO / "artifacts" / f"bench_viz_{args.region}.json")
    preset = next((k for k, v in TRIP_PRESETS.items() if v[2] == args.region), None)

    port = _free_port()
    cmd = [sys.executable, "-m", "vega_core.cli", "serve", "--region", args.region, "--port", str(port)]
    if args.max_segments:
        cmd += ["--max-segments", str(args.max_segments)]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    if args.no_frame:
        env["VEGA_VIZ_NO_FRAME"] = "1"
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)
    rec: dict = {"region": args.region, "preset": preset, "max_segments": args.max_segments,
                 "frame_camera": not args.no_frame, "host": platform.node(), "python": platform.python_version(),
                 "renderer": "headless Chromium, SwiftShader (software WebGL)", "cpu_count": os.cpu_count(),
                 "load_avg_1min_at_start": os.getloadavg()[0]}
    try:
        banner = []
        for line in proc.stdout:
            banner.append(line.rstrip())
            if line.startswith("Open http"):
                break
        else:
            raise RuntimeError("vega serve exited early:\n" + "\n".join(banner))
        rec["server_ready_s"] = time.perf_counter() - t0
        rec["server_banner"] = [b for b in banner if b.startswith("VEGA explorer")]
        m = re.search(r"drawn with ([\d,]+) of ([\d,]+) segments", " ".join(banner))
        if m:
            rec["segments_drawn"] = int(m.group(1).replace(",", ""))
            rec["segments_full"] = int(m.group(2).replace(",", ""))
        with chromium_page() as page:
            page.goto(f"http://127.0.0.1:{port}")
            img0, _ = wait_stable(page, lambda im: drawn_pixels(im[:, :MAP_RIGHT_PX]) > 8000, args.timeout,
                                  region=MAP_REGION)
            rec["first_paint_s"] = time.perf_counter() - t0
            save_png(img0, out.with_suffix(".network.png"), max_width=1000)
            if preset:
                page.get_by_role("combobox", name="Preset").click()
                page.get_by_role("option", name=preset).click()
                page.get_by_text("Ready: press").wait_for(timeout=args.timeout * 1000)
                base = screenshot_rgb(page)
                t1 = time.perf_counter()
                page.get_by_role("button", name="Plan", exact=True).click()
                page.get_by_text(re.compile(r"Planned \d+/\d+ route")).wait_for(timeout=args.timeout * 1000)
                rec["plan_done_s"] = time.perf_counter() - t1
                status = page.inner_text("body")
                names = [n for n in ("astar", "optimal", "dijkstra", "vega") if f"| {n}" in status or n in status]
                colors = [planner_color(n, i) for i, n in enumerate(names[:3])]

                def drawn(im):
                    m_ = im[:, :MAP_RIGHT_PX]
                    return all(hue_pixels(m_, c) > 150 + hue_pixels(base[:, :MAP_RIGHT_PX], c) for c in colors)

                try:
                    img1, _ = wait_stable(page, drawn, args.timeout, interval_s=0.1, region=MAP_REGION)
                except TimeoutError as exc:
                    save_png(exc.image, out.with_suffix(".timeout.png"))
                    print({n: hue_pixels(exc.image[:, :MAP_RIGHT_PX], c) for n, c in zip(names, colors, strict=False)},
                          names)
                    raise
                rec["click_to_routes_s"] = time.perf_counter() - t1
                save_png(img1, out.with_suffix(".routes.png"), max_width=1000)
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
    rec["load_avg_1min_at_end"] = os.getloadavg()[0]
    rec["targets"] = {"first_paint_s": 15.0, "click_to_routes_s": 3.0}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rec, indent=2))
    print(json.dumps(rec, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
