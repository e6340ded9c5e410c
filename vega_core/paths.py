"""Where VEGA keeps things: repository assets, the user cache (built graphs) and the raw-data directory.

Environment variables
---------------------
VEGA_CACHE   root of the user cache (default: the platform's user cache dir, e.g. ``~/.cache/vega``)
VEGA_DATA    where raw source files are stored (default: ``$VEGA_CACHE/data``)
VEGA_MIRROR  a local folder laid out like ``shared/data``; when set, sources are copied from it
             instead of downloaded (offline work, tests, CI)
"""

from __future__ import annotations

import os
from pathlib import Path

from platformdirs import user_cache_dir

REPO_ROOT = Path(__file__).resolve().parent.parent
ASSETS_DIR = REPO_ROOT / "assets"


def cache_dir() -> Path:
    """Root of the user cache (created on demand)."""
    p = Path(os.environ.get("VEGA_CACHE") or user_cache_dir("vega"))
    p.mkdir(parents=True, exist_ok=True)
    return p


def data_dir() -> Path:
    """Directory holding raw downloaded/copied source files (created on demand)."""
    p = Path(os.environ.get("VEGA_DATA") or (cache_dir() / "data"))
    p.mkdir(parents=True, exist_ok=True)
    return p


def graphs_dir() -> Path:
    """Directory holding built graphs (created on demand)."""
    p = cache_dir() / "graphs"
    p.mkdir(parents=True, exist_ok=True)
    return p


def mirror_dir() -> Path | None:
    """The ``VEGA_MIRROR`` folder, or None when unset. Raises if set but missing."""
    m = os.environ.get("VEGA_MIRROR")
    if not m:
        return None
    p = Path(m).expanduser().resolve()
    if not p.is_dir():
        raise FileNotFoundError(f"VEGA_MIRROR={m!r} is not a directory")
    return p
