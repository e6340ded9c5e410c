"""Headless Chromium helpers for the browser tests and the first-paint benchmark (dev extra: playwright).

Chromium is the Debian package at ``/usr/bin/chromium`` (``scripts/setup --dev`` installs it); WebGL runs
in software (SwiftShader). Pages are "rendered" when two screenshots in a row are equal *and* the
caller's pixel predicate holds (a blank canvas is stable too).
"""

from __future__ import annotations

import io
import os
import shutil
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

CHROMIUM = os.environ.get("VEGA_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-quic", "--no-first-run", "--disable-component-update", "--disable-sync",
                 "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def chromium_path() -> str | None:
    """Path of the Chromium binary, or None when absent."""
    p = Path(CHROMIUM)
    return str(p) if p.is_file() else shutil.which("chromium")


def browser_missing() -> str | None:
    """Why a headless browser cannot be driven here (playwright or Chromium missing), or None when it can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError as exc:
        return (f"playwright is not installed ({exc}): install the dev extra (scripts/setup --dev, or pip install "
                f"-e '.[dev]'); never 'playwright install': Chromium is the system one")
    if chromium_path() is None:
        return (f"headless Chromium ({CHROMIUM}) is required: run scripts/setup --dev (apt-get install chromium), "
                f"or point VEGA_CHROMIUM at a Chromium binary")
    return None


@contextmanager
def chromium_browser() -> Iterator:
    """One headless Chromium (playwright ``Browser``) for many pages: launching it is the expensive part (seconds
    under load); a context and a page from it (:func:`new_page`) cost milliseconds. Closed afterwards."""
    from playwright.sync_api import sync_playwright

    exe = chromium_path()
    if exe is None:
        raise FileNotFoundError(f"Chromium not found at {CHROMIUM}: install it (apt-get install chromium or "
                                f"scripts/setup --dev)")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, headless=True, args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


def new_page(browser, width: int = 1400, height: int = 860):
    """A page of ``width`` x ``height`` CSS px in a fresh context (own cookies and storage) of ``browser``; close
    it with ``page.context.close()``."""
    ctx = browser.new_context(viewport={"width": width, "height": height}, accept_downloads=True)
    return ctx.new_page()


@contextmanager
def chromium_page(width: int = 1400, height: int = 860) -> Iterator:
    """A fresh headless Chromium page (own browser), closed afterwards."""
    with chromium_browser() as browser:
        page = new_page(browser, width, height)
        try:
            yield page
        finally:
            page.context.close()


def screenshot_rgb(page, clip: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """(H, W, 3) uint8 screenshot of the page, or of the box ``clip = (x0, y0, x1, y1)`` (CSS pixels; a smaller
    PNG to encode and decode when polling part of the page)."""
    from PIL import Image

    kw = {}
    if clip is not None:
        x0, y0, x1, y1 = clip
        kw["clip"] = {"x": x0, "y": y0, "width": x1 - x0, "height": y1 - y0}
    return np.asarray(Image.open(io.BytesIO(page.screenshot(**kw))).convert("RGB"))


def color_pixels(img: np.ndarray, rgb: tuple[int, int, int], tol: int = 24) -> int:
    """Number of pixels within ``tol`` (per channel) of ``rgb``."""
    d = np.abs(img.astype(np.int16) - np.asarray(rgb, np.int16)[None, None, :])
    return int(np.count_nonzero(d.max(axis=-1) <= tol))


def wait_stable(page, predicate: Callable[[np.ndarray], bool] = lambda _img: True, timeout_s: float = 60.0,
                interval_s: float = 0.25, region: tuple[slice, slice] | None = None) -> tuple[np.ndarray, float]:
    """Screenshot until two in a row are equal and ``predicate`` holds; returns (image, seconds waited).

    ``region`` (rows, columns) limits the equality test to part of the page (e.g. the map, away from
    notifications that slide in and out); the predicate always sees the whole image.

    Raises
    ------
    TimeoutError
        when the page does not settle within ``timeout_s``.
    """
    t0 = time.perf_counter()
    prev = None
    while True:
        img = screenshot_rgb(page)
        same = prev is not None and img.shape == prev.shape and (
            np.array_equal(img[region], prev[region]) if region is not None else np.array_equal(img, prev))
        if same and predicate(img):
            return img, time.perf_counter() - t0
        if time.perf_counter() - t0 > timeout_s:
            err = TimeoutError(f"page did not settle within {timeout_s:.0f} s "
                               f"(last two screenshots {'equal' if same else 'differ'}, "
                               f"condition {'met' if predicate(img) else 'not met'})")
            err.image = img  # for the caller's artifacts
            raise err
        prev = img
        time.sleep(interval_s)


def save_png(img: np.ndarray, path: str | Path, max_width: int | None = None) -> Path:
    """Write ``img`` as an optimised PNG (optionally downscaled to ``max_width``)."""
    from PIL import Image

    im = Image.fromarray(img)
    if max_width and im.width > max_width:
        im = im.resize((max_width, round(im.height * max_width / im.width)), Image.LANCZOS)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    im.save(path, optimize=True)
    return path


def _hsv(img: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue (degrees), saturation and value (0-1) of an (H, W, 3) uint8 image."""
    x = img.astype(np.float32) / 255.0
    mx, mn = x.max(axis=-1), x.min(axis=-1)
    c = mx - mn
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    safe = np.where(c > 0, c, 1.0)
    h = np.where(mx == r, ((g - b) / safe) % 6.0, np.where(mx == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0))
    return 60.0 * h, np.where(mx > 0, c / np.where(mx > 0, mx, 1.0), 0.0), mx


def hue_pixels(img: np.ndarray, rgb: tuple[int, int, int], hue_tol_deg: float = 14.0, min_sat: float = 0.45,
               min_val: float = 0.35) -> int:
    """Number of saturated pixels with the hue of ``rgb`` (robust to the renderer's tone mapping)."""
    h, s, v = _hsv(img)
    h0 = float(_hsv(np.asarray(rgb, np.uint8).reshape(1, 1, 3))[0][0, 0])
    d = np.abs((h - h0 + 180.0) % 360.0 - 180.0)
    return int(np.count_nonzero((d <= hue_tol_deg) & (s >= min_sat) & (v >= min_val)))


def drawn_pixels(img: np.ndarray, min_val: int = 70) -> int:
    """Number of pixels brighter than the dark background (anything drawn)."""
    return int(np.count_nonzero(img.max(axis=-1) >= min_val))


def readme_png(src: str | Path, dst: str | Path, width: int = 1120) -> Path:
    """Small README copy of a screenshot: downscaled, 256-colour palette (~70 KB), e.g.::

        python -c "from vega_viz.browser import readme_png; readme_png('artifacts/browser/readme_fr.png',
                   'assets/screenshots/explorer_fr.png', width=1280)"

    (:func:`readme_screenshots` makes the README pictures from scratch.)
    """
    from PIL import Image

    im = Image.open(src).convert("RGB")
    if im.width > width:
        im = im.resize((width, round(im.height * width / im.width)), Image.LANCZOS)
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    im.quantize(colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE).save(dst, optimize=True)
    return dst


# ---------------------------------------------------------------------------------------------- explorer pages
# Helpers that drive the explorer's page as a user does (tests/test_browser.py, README screenshots).

README_VIEWPORT = (1280, 720)  #: viewport of the README screenshots (and of the layout test)
README_PRESETS = {"fr": "Paris → Toulouse", "us": "SF → NY"}
PLANNED_RE = r"Planned \d+/\d+ route"


def poll(predicate: Callable[[], object], timeout_s: float = 30.0, what: str = "condition",
         interval_s: float = 0.1):
    """Call ``predicate`` until it returns a truthy value (returned); TimeoutError saying ``what`` otherwise."""
    t0 = time.perf_counter()
    while True:
        v = predicate()
        if v:
            return v
        if time.perf_counter() - t0 > timeout_s:
            raise TimeoutError(f"timed out after {timeout_s:.0f} s waiting for {what}")
        time.sleep(interval_s)


def field(page, label: str):
    """The input of the GUI row labelled ``label`` (text, number or dropdown box; viser's labels are not tied
    to their inputs, so ``get_by_label`` does not find them)."""
    return page.locator(f"xpath=//label[normalize-space(.)={_xpath_str(label)}]"
                        f"/ancestor::*[.//input][1]//input").first


def _xpath_str(s: str) -> str:
    if "'" not in s:
        return f"'{s}'"
    return "concat(" + ", \"'\", ".join(f"'{p}'" for p in s.split("'")) + ")"


def type_into(page, label: str, text: str, commit: bool = True, key_by_key: bool = True) -> None:
    """Select the row's box and type ``text`` key by key as a user does (``key_by_key=False``: in one go, as a
    paste); with ``commit``, leave the box (Tab)."""
    box = field(page, label)
    box.click()
    box.press("Control+a")
    if key_by_key:
        box.press_sequentially(str(text), delay=40)
    else:
        box.fill(str(text))
    if commit:
        box.press("Tab")


def choose(page, combobox: str, option: str, timeout_s: float = 20.0) -> None:
    """Open the dropdown named ``combobox`` and click its entry ``option`` (exact text)."""
    box = page.get_by_role("combobox", name=combobox, exact=True)
    box.wait_for(timeout=timeout_s * 1000)
    box.click()
    page.get_by_role("option", name=option, exact=True).click(timeout=timeout_s * 1000)


def close_notifications(page) -> None:
    """Close every notification on the page (they slide over the map's top-left corner)."""
    for btn in page.locator(".mantine-Notification-closeButton").all():
        try:
            btn.click(timeout=1000)
        except Exception:  # noqa: BLE001 - a notification may close by itself meanwhile
            pass


def notification_texts(page) -> list[str]:
    """Title and body of every notification on the page."""
    return page.locator(".mantine-Notification-root").all_inner_texts()


def park_mouse(page) -> None:
    """Move the pointer to the bottom-right corner (no tooltip, no hover highlight in screenshots)."""
    vp = page.viewport_size or {"width": 1280, "height": 720}
    page.mouse.move(vp["width"] - 4, vp["height"] - 4)


def canvas_box(page) -> dict:
    """Bounding box (x, y, width, height, CSS px) of the 3D canvas: the map between the docked panels."""
    boxes = page.locator("canvas").evaluate_all(
        "cs => cs.map(c => { const r = c.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; })")
    if not boxes:
        raise RuntimeError("no canvas on the page")
    x, y, w, h = max(boxes, key=lambda b: b[2] * b[3])
    return {"x": x, "y": y, "width": w, "height": h}


def canvas_region(page, margin_px: int = 2) -> tuple[slice, slice]:
    """(rows, columns) of the map canvas in a screenshot (``img[canvas_region(page)]``)."""
    b = canvas_box(page)
    x0, y0 = int(np.ceil(b["x"])) + margin_px, int(np.ceil(b["y"])) + margin_px
    x1, y1 = int(b["x"] + b["width"]) - margin_px, int(b["y"] + b["height"]) - margin_px
    return slice(y0, y1), slice(x0, x1)


def colours_drawn(img: np.ndarray, colors: dict[str, tuple[int, int, int]],
                  baseline: np.ndarray | None = None) -> dict[str, int]:
    """Pixels of each colour (``hue_pixels``) in ``img`` beyond those in ``baseline`` (the map of a screenshot
    without routes), by name: a route is drawn when its count is well above zero (the tests ask for 150)."""
    return {n: hue_pixels(img, c) - (hue_pixels(baseline, c) if baseline is not None else 0)
            for n, c in colors.items()}


def in_viewport(page, box: dict | None) -> bool:
    """``box`` (a playwright bounding box) lies entirely inside the page's viewport."""
    vp = page.viewport_size
    return box is not None and box["x"] >= 0 and box["y"] >= 0 and box["x"] + box["width"] <= vp["width"] + 0.5 \
        and box["y"] + box["height"] <= vp["height"] + 0.5


def wait_first_paint(page, timeout_s: float = 180.0) -> np.ndarray:
    """Wait until the region's network is drawn and the page settles (the WebGL notice closed); the screenshot."""
    def drawn(im):
        try:
            r = canvas_region(page)
        except Exception:  # noqa: BLE001 - the canvas is not there yet
            return False
        return drawn_pixels(im[r]) > 8000

    # drawn at all (one screenshot per try), then, notices closed, settled: two equal pictures of the map
    t0 = time.perf_counter()
    poll(lambda: drawn(screenshot_rgb(page)), timeout_s, "the network's first paint", interval_s=0.25)
    close_notifications(page)
    park_mouse(page)
    left = max(30.0, timeout_s - (time.perf_counter() - t0))
    return wait_stable(page, drawn, left, region=canvas_region(page))[0]


def plan_preset(page, preset: str, timeout_s: float = 180.0) -> np.ndarray:
    """Choose ``preset`` (e.g. "Paris → Toulouse"), press Plan, wait for "Planned" and for the map to settle
    with the route panel open; returns the screenshot (notifications closed, pointer parked)."""
    import re

    page.get_by_role("tab", name="Trip", exact=True).click()
    choose(page, "Preset", preset)
    page.get_by_text("Ready: press").wait_for(timeout=timeout_s * 1000)
    page.get_by_role("button", name="Plan", exact=True).click()
    page.get_by_text(re.compile(PLANNED_RE)).wait_for(timeout=timeout_s * 1000)
    page.get_by_role("tab", name="Itinerary").wait_for(timeout=timeout_s * 1000)
    close_notifications(page)
    park_mouse(page)
    wait_stable(page, timeout_s=60.0, interval_s=0.4)
    # the camera is framed again when the route panel narrows the canvas, and the place labels follow the
    # zoom: settled means two equal screenshots 1.5 s apart as well
    img, _ = wait_stable(page, timeout_s=60.0, interval_s=1.5)
    return img


@contextmanager
def explorer_page(region: str, width: int = README_VIEWPORT[0], height: int = README_VIEWPORT[1],
                  **app_kwargs) -> Iterator:
    """An in-process explorer server for ``region`` and a Chromium page on it, first paint done:
    yields ``(app, page)``; stops both afterwards."""
    from vega_core.graph import load_region, region_projection
    from vega_viz.app import ExplorerApp

    graph = load_region(region, quiet=True)
    app = ExplorerApp(graph, region_projection(graph), **app_kwargs)
    server = app.serve("127.0.0.1", 0, verbose=False)
    try:
        with chromium_page(width, height) as page:
            page.goto(f"http://127.0.0.1:{server.get_port()}")
            wait_first_paint(page)
            yield app, page
    finally:
        app.shutdown(server, timeout_s=60.0)


def readme_screenshots(regions, out_dir: str | Path, raw_dir: str | Path | None = None) -> list[Path]:
    """Make the README pictures: for each region, its preset (``README_PRESETS``) planned at 1280×720, saved
    as ``explorer_<region>.png`` (256 colours) in ``out_dir`` (explicit: pass ``assets/screenshots`` to replace
    the shipped pictures) and the full-colour screenshot in ``raw_dir`` (default ``$VEGA_ARTIFACTS/browser``,
    else ``./artifacts/browser``)::

        VEGA_MIRROR=../shared/data .venv/bin/python -m vega_viz.browser readme fr us --out assets/screenshots
    """
    out_dir = Path(out_dir)
    raw_dir = Path(raw_dir) if raw_dir else Path(os.environ.get("VEGA_ARTIFACTS", "artifacts")) / "browser"
    out = []
    for region in regions:
        with explorer_page(region) as (_app, page):
            img = plan_preset(page, README_PRESETS[region])
            raw = save_png(img, raw_dir / f"readme_{region}.png")
            out.append(readme_png(raw, out_dir / f"explorer_{region}.png", width=README_VIEWPORT[0]))
    return out


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="explorer screenshots in headless Chromium")
    sub = ap.add_subparsers(dest="cmd", required=True)
    rd = sub.add_parser("readme", help="make explorer_<region>.png (the README pictures) in --out")
    rd.add_argument("regions", nargs="*", default=["fr", "us"])
    rd.add_argument("--out", required=True, help="folder (assets/screenshots replaces the shipped pictures)")
    a = ap.parse_args()
    for p in readme_screenshots(a.regions, a.out):
        print(f"{p} ({p.stat().st_size / 1024:.0f} KB)")
