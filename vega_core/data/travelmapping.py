"""Travel Mapping (TM) highway waypoint files: read ``.wpt`` routes straight from a tarball.

Format (TravelMapping/HighwayData ``hwy_data/<REGION>/<system>/<route>.wpt``): one waypoint per line,
``LABEL [ALTLABEL ...] URL`` where the OpenStreetMap-style URL carries ``lat=..&lon=..`` (degrees).
Hidden shaping points have labels starting with ``+``; they are kept (they carry the road geometry).
Consecutive lines of a file are road segments; junctions between routes share identical coordinates.
``systems.csv`` (``;``-separated, UTF-8 with BOM) lists ``System;CountryCode;Name;Color;Tier;Level``.

The reader accepts both the mirror's packaging (``hwy_data/...`` at the archive root) and a GitHub archive of
the whole repository (``HighwayData-<commit>/hwy_data/...``).
"""

from __future__ import annotations

import re
import tarfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_LATLON = re.compile(rb"lat=(-?[0-9.]+)&lon=(-?[0-9.]+)")

#: US state/district codes of the contiguous 48 states + DC (TM region directory names)
CONUS_REGIONS: frozenset[str] = frozenset(
    "AL AZ AR CA CO CT DE DC FL GA ID IL IN IA KS KY LA ME MD MA MI MN MS MO MT NE NV NH NJ NM NY NC ND "
    "OH OK OR PA RI SC SD TN TX UT VT VA WA WV WI WY".split()
)


@dataclass
class TMRoutes:
    """All waypoints of the selected routes, concatenated.

    Attributes
    ----------
    lat_deg, lon_deg : (P,) float64
        Waypoint coordinates in file order, degrees.
    route_id : (P,) int32
        Index into :attr:`routes` of the route each waypoint belongs to (routes are contiguous).
    routes : list[tuple[str, str, str]]
        ``(region, system, route file stem)`` per route.
    systems : dict[str, dict]
        ``systems.csv`` rows keyed by system code (``country``, ``name``, ``tier``, ``level``).
    lines_skipped : int
        Non-empty lines without coordinates that were skipped.
    """

    lat_deg: np.ndarray
    lon_deg: np.ndarray
    route_id: np.ndarray
    routes: list[tuple[str, str, str]]
    systems: dict[str, dict]
    lines_skipped: int = 0

    @property
    def route_system(self) -> list[str]:
        return [r[1] for r in self.routes]


def parse_wpt(data: bytes) -> tuple[np.ndarray, np.ndarray, int]:
    """Parse one ``.wpt`` file's bytes into ``(lat_deg, lon_deg, n_skipped)`` (file order).

    Non-empty lines without a ``lat=..&lon=..`` URL are skipped and counted (upstream has a few, e.g. a stray
    ``systems.csv`` row at the top of ``jpn.hie5.wpt``).

    Raises
    ------
    ValueError
        when the file has non-empty lines but no waypoint at all, or a coordinate is out of range.
    """
    pairs = _LATLON.findall(data)
    n_lines = sum(1 for ln in data.splitlines() if ln.strip())
    skipped = n_lines - len(pairs)
    if not pairs:
        if n_lines:
            raise ValueError(f"malformed .wpt: {n_lines} lines but no 'lat=..&lon=..' URL")
        return np.zeros(0), np.zeros(0), 0
    a = np.array(pairs, dtype=np.float64)
    if np.any(np.abs(a[:, 0]) > 90.0) or np.any(np.abs(a[:, 1]) > 180.0):
        raise ValueError("malformed .wpt: coordinates out of range")
    return a[:, 0].copy(), a[:, 1].copy(), max(skipped, 0)


def _parse_systems_csv(text: str) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for line in text.lstrip("\ufeff").splitlines()[1:]:
        parts = line.split(";")
        if len(parts) >= 6:
            out[parts[0]] = {"country": parts[1], "name": parts[2], "tier": int(parts[4] or 0), "level": parts[5]}
    return out


def read_tm_tarball(path: str | Path, systems: Iterable[str] | None = None,
                    regions: Iterable[str] | None = None,
                    progress: Callable[[int], None] | None = None) -> TMRoutes:
    """Read the routes of ``systems`` in ``regions`` from a Travel Mapping tarball.

    Parameters
    ----------
    path : path
        ``.tar.xz`` / ``.tar.gz`` holding ``hwy_data/<REGION>/<system>/*.wpt`` and ``systems.csv``.
    systems : iterable of str, optional
        System codes to keep (e.g. ``{"usai", "usaus"}``); None keeps every system.
    regions : iterable of str, optional
        TM region directory names to keep (e.g. :data:`CONUS_REGIONS`); None keeps all.
    progress : callable, optional
        Called with the number of archive members read since the last call.

    Raises
    ------
    ValueError
        for an unreadable/corrupt archive, a malformed waypoint file or when nothing matched.
    """
    path = Path(path)
    sys_set = None if systems is None else set(systems)
    reg_set = None if regions is None else set(regions)
    lats: list[np.ndarray] = []
    lons: list[np.ndarray] = []
    routes: list[tuple[str, str, str]] = []
    systems_csv: dict[str, dict] = {}
    skipped = 0
    try:
        with tarfile.open(path, mode="r:*") as tf:
            n_since = 0
            for m in tf:
                n_since += 1
                if progress is not None and n_since >= 500:
                    progress(n_since)
                    n_since = 0
                if not m.isfile():
                    continue
                name = m.name
                if name.endswith("systems.csv") and name.count("/") <= 1 and "_systems" not in name:
                    systems_csv = _parse_systems_csv(tf.extractfile(m).read().decode("utf-8"))
                    continue
                if not name.endswith(".wpt"):
                    continue
                i = name.find("hwy_data/")
                if i < 0:
                    continue
                parts = name[i + 9:].split("/")
                if len(parts) != 3:
                    continue
                region, system, fname = parts
                if (sys_set is not None and system not in sys_set) or (reg_set is not None and region not in reg_set):
                    continue
                try:
                    la, lo, nskip = parse_wpt(tf.extractfile(m).read())
                except ValueError as exc:
                    raise ValueError(f"{path.name}:{name}: {exc}") from None
                skipped += nskip
                if la.size:
                    lats.append(la)
                    lons.append(lo)
                    routes.append((region, system, fname[:-4]))
            if progress is not None and n_since:
                progress(n_since)
    except (tarfile.TarError, EOFError, OSError) as exc:
        # lzma.LZMAError subclasses Exception only; caught below
        raise ValueError(f"Travel Mapping archive {path} is unreadable or truncated ({exc}); "
                         f"delete it and run 'vega data fetch' again") from exc
    except Exception as exc:
        if type(exc).__name__ in ("LZMAError", "BadGzipFile", "ReadError", "CompressionError"):
            raise ValueError(f"Travel Mapping archive {path} is corrupt ({exc}); delete it and run "
                             f"'vega data fetch' again") from exc
        raise
    if not routes:
        raise ValueError(f"no Travel Mapping routes matched systems={sorted(sys_set or [])} "
                         f"regions={sorted(reg_set or [])[:8]} in {path}")
    counts = np.array([a.size for a in lats])
    return TMRoutes(
        lat_deg=np.concatenate(lats), lon_deg=np.concatenate(lons),
        route_id=np.repeat(np.arange(len(routes), dtype=np.int32), counts),
        routes=routes, systems=systems_csv, lines_skipped=skipped,
    )
