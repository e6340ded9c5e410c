"""The explorer in a real headless Chromium (software WebGL) on the real ``fr`` graph.

Load the page, wait for the network to render (two equal screenshots in a row, road pixels present), choose
the Paris → Toulouse preset, press Plan, wait for the routes, move the timeline slider, and check from the
screenshots that every planner's route colour is on the map and that the SoC readout changed.
Screenshots are kept in ``artifacts/browser/`` (``VEGA_ARTIFACTS`` overrides the folder).
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path

import numpy as np
import pytest

from vega_viz.browser import (
    chromium_page,
    chromium_path,
    drawn_pixels,
    hue_pixels,
    save_png,
    screenshot_rgb,
    wait_stable,
)
from vega_viz.scene import planner_color

pytestmark = [pytest.mark.browser, pytest.mark.slow]

REPO = Path(__file__).resolve().parent.parent
ARTIFACTS = Path(os.environ.get("VEGA_ARTIFACTS", REPO / "artifacts")) / "browser"
MAP_RIGHT_PX = 990  #: the control panel starts right of this (1400 px wide viewport)


def _require_chromium() -> None:
    if chromium_path() is None:
        msg = "headless Chromium (/usr/bin/chromium) is required: run scripts/setup --dev (apt-get install chromium)"
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(msg)
        pytest.skip(msg)


def _soc_readout(page) -> float | None:
    m = re.search(r"SoC\s+([\d.]+)\s*%\s*·\s*elapsed", page.inner_text("body"))
    return float(m.group(1)) if m else None


def _close_notifications(page) -> None:
    for btn in page.locator(".mantine-Notification-closeButton").all():
        try:
            btn.click(timeout=1000)
        except Exception:  # a notification may close by itself meanwhile
            pass


def test_explorer_in_headless_chromium(mirror):
    _require_chromium()
    from vega_core.geo import region_projection
    from vega_core.graph import load_region
    from vega_viz.app import ExplorerApp

    app = ExplorerApp(load_region("fr"), region_projection("fr"))
    server = app.serve("127.0.0.1", 0, verbose=False)
    try:
        with chromium_page() as page:
            page.goto(f"http://127.0.0.1:{server.get_port()}")
            t0 = time.perf_counter()
            def network_drawn(im):
                return drawn_pixels(im[:, :MAP_RIGHT_PX]) > 8000

            wait_stable(page, network_drawn, 90.0)
            _close_notifications(page)
            img0, _ = wait_stable(page, network_drawn, 30.0)
            save_png(img0, ARTIFACTS / "1_network.png")
            print(f"network rendered in {time.perf_counter() - t0:.1f} s")

            # a click on the map sets a start (ray ∩ map plane, snapped to a node) ...
            sess = next(iter(app.sessions.values()))
            assert sess.start is not None and sess.goal is not None  # the region's preset is ready
            page.mouse.click(450, 560)
            page.get_by_text("Now click the goal.").wait_for(timeout=20000)
            assert sess.goal is None and sess.start.label != "Paris"
            save_png(screenshot_rgb(page), ARTIFACTS / "1b_click.png")
            # ... and choosing the preset sets both ends
            page.get_by_role("combobox", name="Preset").click()
            page.get_by_role("option", name="Paris → Toulouse").click()
            page.get_by_text("Ready: press").wait_for(timeout=20000)
            page.get_by_role("button", name="Plan", exact=True).click()
            page.get_by_text(re.compile(r"Planned \d+/\d+ route")).wait_for(timeout=60000)
            names = list(sess.geoms)
            assert {"astar", "optimal", "dijkstra"} <= set(names), sess.errors
            colors = {n: planner_color(n, i) for i, n in enumerate(names)}

            def routes_drawn(im):
                m = im[:, :MAP_RIGHT_PX]
                return all(hue_pixels(m, c) > 150 + hue_pixels(img0[:, :MAP_RIGHT_PX], c) for c in colors.values())

            img1, _ = wait_stable(page, routes_drawn, 60.0)
            _close_notifications(page)
            img1, _ = wait_stable(page, routes_drawn, 30.0)
            save_png(img1, ARTIFACTS / "2_routes.png")
            soc_before = _soc_readout(page)
            assert soc_before is not None

            track = page.locator(".mantine-Slider-root").nth(1)  # 0: initial SoC, 1: trip time
            box = track.bounding_box()
            page.mouse.click(box["x"] + 0.35 * box["width"], box["y"] + box["height"] / 2)
            deadline = time.perf_counter() + 20
            while _soc_readout(page) == soc_before and time.perf_counter() < deadline:
                time.sleep(0.2)
            img2, _ = wait_stable(page, routes_drawn, 30.0)
            save_png(img2, ARTIFACTS / "3_timeline.png")
            soc_after = _soc_readout(page)
            assert soc_after is not None and soc_after < soc_before, (soc_before, soc_after)
            assert float(sess.panels.time.value) > 0.5
            # the screenshot changed where the readout and the vehicle are
            assert not np.array_equal(img1, img2)
            for n, c in colors.items():
                assert hue_pixels(img2[:, :MAP_RIGHT_PX], c) > 150 + hue_pixels(img0[:, :MAP_RIGHT_PX], c), \
                    f"no {n} route pixels"

            # export the shown route from the UI
            page.get_by_text("Export", exact=True).click()
            with page.expect_download(timeout=20000) as dl:
                page.get_by_role("button", name="Download shown route").click()
            assert dl.value.suggested_filename == "vega_fr_astar.geojson"

            # a second tab gets its own session: its preset trip, untouched by the first tab's plan
            tab2 = page.context.new_page()
            tab2.goto(f"http://127.0.0.1:{server.get_port()}")
            tab2.get_by_text("Ready: press").wait_for(timeout=60000)
            assert len(app.sessions) == 2
            other = next(s for s in app.sessions.values() if s is not sess)
            assert other.trips == {} and other.start.label == "Paris" and sess.trips
            tab2.close()
    finally:
        server.stop()
