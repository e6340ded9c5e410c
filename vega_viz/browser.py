"""Headless Chromium helpers for the browser tests and the first-paint benchmark (dev extra: playwright).

Chromium is the Debian package at ``/usr/bin/chromium`` (``scripts/setup --dev`` installs it); WebGL runs
in software (SwiftShader). Pages are "rendered" when two screenshots in a row are equal *and* the
caller's pixel predicate holds (a blank canvas is stable too).
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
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


@contextmanager
def chromium_page(width: int = 1400, height: int = 860) -> Iterator:
    """A fresh headless Chromium page (own user-data dir), closed afterwards."""
    from playwright.sync_api import sync_playwright

    exe = chromium_path()
    if exe is None:
        raise FileNotFoundError(f"Chromium not found at {CHROMIUM}: install it (apt-get install chromium or "
                                f"scripts/setup --dev)")
    profile = tempfile.mkdtemp(prefix="vega-chromium-")
    try:
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(profile, executable_path=exe, headless=True,
                                                        args=CHROMIUM_ARGS,
                                                        viewport={"width": width, "height": height})
            try:
                page = ctx.pages[0] if ctx.pages else ctx.new_page()
                yield page
            finally:
                ctx.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def screenshot_rgb(page) -> np.ndarray:
    """(H, W, 3) uint8 screenshot of the page."""
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))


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

        python -c "from vega_viz.browser import readme_png; readme_png('artifacts/browser/3_timeline.png',
                   'assets/screenshots/explorer.png')"
    """
    from PIL import Image

    im = Image.open(src).convert("RGB")
    if im.width > width:
        im = im.resize((width, round(im.height * width / im.width)), Image.LANCZOS)
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    im.quantize(colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE).save(dst, optimize=True)
    return dst
