"""Shared test setup: real data from the mirror, one graph cache per test session.

- ``VEGA_MIRROR`` defaults to ``../shared/data`` next to the repository.
- ``VEGA_CACHE`` is a fresh temporary folder per session, so graphs are built from the real sources once
  per session and reused by all tests. Set ``VEGA_TEST_CACHE=DIR`` to keep and reuse a cache across runs
  while developing.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
_default_mirror = REPO.parent / "shared" / "data"
if not os.environ.get("VEGA_MIRROR") and _default_mirror.is_dir():
    os.environ["VEGA_MIRROR"] = str(_default_mirror)

if os.environ.get("VEGA_MIRROR"):  # absolute, so tests that change directory still find it
    os.environ["VEGA_MIRROR"] = str(Path(os.environ["VEGA_MIRROR"]).expanduser().resolve())
MIRROR = Path(os.environ["VEGA_MIRROR"]) if os.environ.get("VEGA_MIRROR") else None

if os.environ.get("VEGA_TEST_CACHE"):
    os.environ["VEGA_CACHE"] = os.environ["VEGA_TEST_CACHE"]
else:
    import tempfile

    os.environ["VEGA_CACHE"] = tempfile.mkdtemp(prefix="vega-test-cache-")

os.environ.setdefault("OMP_NUM_THREADS", "2")


@pytest.fixture(scope="session")
def mirror() -> Path:
    if MIRROR is None or not MIRROR.is_dir():
        pytest.fail("the real data mirror is required: set VEGA_MIRROR (e.g. ../shared/data)")
    return MIRROR


# ---------------------------------------------------------------------------------------------- region graphs
# Session-scoped real graphs (built from the mirror once per session, memoised by load_region).
@pytest.fixture(scope="session")
def graph_fr(mirror):
    """France's default graph: every DC site of the IRVE file and the 2026 Superchargers (``--chargers all``)."""
    from vega_core.graph import load_region

    return load_region("fr", quiet=True)


@pytest.fixture(scope="session")
def graph_fr_tesla(mirror):
    """France on the 2026 Superchargers alone (``--chargers tesla``, the default before issue 26): the graph the
    measurements of earlier issues were made on."""
    from vega_core.graph import load_region

    return load_region("fr", chargers="tesla", quiet=True)


@pytest.fixture(scope="session")
def graph_jp(mirror):
    from vega_core.graph import load_region

    return load_region("jp", quiet=True)


@pytest.fixture(scope="session")
def graph_us(mirror):
    from vega_core.graph import load_region

    return load_region("us", quiet=True)


@pytest.fixture
def tmp_cache(tmp_path, monkeypatch, mirror):
    """A fresh, empty ``VEGA_CACHE`` for one test; the process's graph memo is set aside and restored."""
    from vega_core.graph import build as gb

    monkeypatch.setenv("VEGA_CACHE", str(tmp_path / "cache"))
    saved = dict(gb._MEMO)
    gb.clear_memo()
    yield tmp_path / "cache"
    gb._MEMO.clear()
    gb._MEMO.update(saved)


@pytest.fixture(scope="module")
def server():
    """One viser server per test module (the explorer tests); modules with a server of their own override it."""
    viser = pytest.importorskip("viser")
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


# ---------------------------------------------------------------------------------------------- browser tests
def in_ci() -> bool:
    """The ``CI`` environment variable is set to a true value (``1``, ``true``, ``yes``)."""
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes", "on")


def require_browser() -> None:
    """Skip (with the reason) when playwright or Chromium is missing; in CI (``CI=1``/``true``) fail instead, so
    a broken setup never passes as skipped browser tests."""
    from vega_viz.browser import browser_missing

    why = browser_missing()
    if why is None:
        return
    if in_ci():
        pytest.fail(f"CI is set, so the browser tests must run: {why}", pytrace=False)
    pytest.skip(why)


@pytest.fixture(scope="module")
def chromium():
    """One headless Chromium per test module (launching it is the slow part); take pages from it with
    ``vega_viz.browser.new_page(chromium, w, h)`` (a fresh context each: milliseconds) and close them."""
    require_browser()
    from vega_viz.browser import chromium_browser

    with chromium_browser() as browser:
        yield browser
