"""The browser tests' setup rule (fast, no browser): without playwright or Chromium they skip with the reason,
except in CI (``CI=1``/``true``), where they fail: a CI run never passes with its browser tests skipped."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from _pytest.outcomes import Failed, Skipped

import vega_viz.browser as vb

REPO = Path(__file__).resolve().parent.parent


def _require_browser():
    from conftest import require_browser

    require_browser()


@pytest.mark.parametrize("ci", ["1", "true", "True"])
def test_missing_browser_fails_in_ci(monkeypatch, ci):
    monkeypatch.setattr(vb, "browser_missing", lambda: "headless Chromium (/nowhere) is required")
    monkeypatch.setenv("CI", ci)
    with pytest.raises(Failed, match=r"CI is set, so the browser tests must run: headless Chromium"):
        _require_browser()


@pytest.mark.parametrize("ci", [None, "", "0", "false"])
def test_missing_browser_skips_outside_ci(monkeypatch, ci):
    monkeypatch.setattr(vb, "browser_missing", lambda: "playwright is not installed")
    if ci is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", ci)
    with pytest.raises(Skipped, match="playwright is not installed"):
        _require_browser()


def test_browser_missing_names_what_is_missing(monkeypatch):
    monkeypatch.setattr(vb, "CHROMIUM", "/nowhere/chromium")
    monkeypatch.setattr(shutil, "which", lambda _name: None)
    pytest.importorskip("playwright.sync_api")
    why = vb.browser_missing()
    assert why and "/nowhere/chromium" in why and "scripts/setup --dev" in why
    monkeypatch.setitem(sys.modules, "playwright.sync_api", None)  # as if playwright were not installed
    assert "playwright is not installed" in vb.browser_missing()


def test_a_ci_run_without_chromium_fails_the_browser_tests(tmp_path):
    """End to end: ``CI=1`` and no Chromium: the browser test module errors (setup failure), it does not skip."""
    env = {"CI": "1", "VEGA_CHROMIUM": str(tmp_path / "no-chromium"), "PATH": str(Path(sys.executable).parent),
           "HOME": str(tmp_path)}
    env.update({k: v for k, v in os.environ.items() if k.startswith("VEGA_") and k != "VEGA_CHROMIUM"})
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_browser.py",
                        "-k", "test_typing_charge_cap_key_by_key and fr", "-o", "addopts="],
                       cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    out = r.stdout + r.stderr
    assert r.returncode != 0, out[-3000:]
    assert "CI is set, so the browser tests must run" in out and " skipped" not in out, out[-3000:]
