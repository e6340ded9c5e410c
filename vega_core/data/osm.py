"""OpenStreetMap extracts (``.osm.pbf``) via pyosmium: the major road network with speed limits.

Kept ways: ``highway`` in :data:`OSM_CLASSES` (motorway, trunk, primary and their ``_link``\\ s).

- ``oneway``: ``yes|true|1`` forward only, ``-1|reverse`` backward only, ``no|false|0`` both ways;
  when missing, ``junction=roundabout|circular`` and ``highway=motorway`` imply ``oneway=yes``.
- ``maxspeed`` (and ``maxspeed:forward``/``maxspeed:backward``): plain numbers are km/h, ``"55 mph"`` is
  converted (1 mph = 1.609344 km/h, so 55 mph = 88.5 km/h), country-coded values such as ``FR:rural`` use the
  table in ``assets/road_speeds.json``; multiple values (``"50;70"``) take the lowest; ``none`` and ``walk``
  have fixed values; anything else falls back to the per-country, per-class default.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from vega_core.paths import asset

OSM_CLASSES: tuple[str, ...] = ("motorway", "trunk", "primary", "motorway_link", "trunk_link", "primary_link")
_NUM_UNIT = re.compile(r"^\s*([0-9]+(?:[.,][0-9]+)?)\s*(mph|km/h|kmh|kph|knots)?\s*$", re.I)


@lru_cache(maxsize=1)
def speed_table() -> dict:
    """The parsed ``assets/road_speeds.json``."""
    with open(asset("road_speeds.json"), encoding="utf-8") as f:
        return json.load(f)


def parse_maxspeed(value: str | None, country: str | None = None) -> float | None:
    """Parse an OSM ``maxspeed`` value to km/h (None when missing or unparseable).

    Examples
    --------
    >>> parse_maxspeed("55 mph")
    88.51392
    >>> parse_maxspeed("FR:rural")
    80.0
    """
    if value is None:
        return None
    tab = speed_table()["osm"]
    mph = float(speed_table()["mph_to_kmh"])
    best: float | None = None
    for part in str(value).split(";"):
        p = part.strip()
        if not p:
            continue
        v: float | None = None
        m = _NUM_UNIT.match(p)
        if m:
            x = float(m.group(1).replace(",", "."))
            unit = (m.group(2) or "").lower()
            v = x * mph if unit == "mph" else x * 1.852 if unit == "knots" else x
        elif p in tab["maxspeed_codes_kmh"]:
            v = float(tab["maxspeed_codes_kmh"][p])
        elif p.lower() in tab["maxspeed_words_kmh"]:
            v = float(tab["maxspeed_words_kmh"][p.lower()])
        if v is not None and v > 0 and (best is None or v < best):
            best = v
    return best


def guess_country(lat_deg: float, lon_deg: float) -> str:
    """ISO code of the first ``country_bbox`` containing the point ('' when none)."""
    for cc, bb in speed_table()["osm"]["country_bbox"].items():
        if cc.startswith("_"):
            continue
        if bb[0] <= lat_deg <= bb[2] and bb[1] <= lon_deg <= bb[3]:
            return cc
    return ""


def default_speed_kmh(highway: str, country: str) -> float:
    """Default speed (km/h) of an OSM road class in ``country`` (generic table when unknown)."""
    d = speed_table()["osm"]["defaults_kmh"]
    return float(d.get(country, d["_generic"])[highway])


def _oneway(tags) -> int:
    """+1 forward only, -1 backward only, 0 both."""
    ow = tags.get("oneway")
    if ow is None:
        if tags.get("junction") in ("roundabout", "circular") or tags.get("highway") in \
                speed_table()["osm"]["implied_oneway"]:
            return 1
        return 0
    ow = ow.strip().lower()
    if ow in ("yes", "true", "1"):
        return 1
    if ow in ("-1", "reverse"):
        return -1
    return 0


@dataclass
class OSMEdges:
    """Directed edges read from an extract (before graph cleaning).

    Attributes
    ----------
    lat_deg, lon_deg : (N,) float64
        Node coordinates of every referenced OSM node, degrees.
    osm_id : (N,) int64
        OSM node id of each node.
    u, v : (E,) int64
        Edge tail/head node indices.
    speed_kmh : (E,) float64
        Speed from ``maxspeed`` or the class default.
    road_class : (E,) int8
        Index into :data:`OSM_CLASSES`.
    country : str
        Country used for defaults ('' = generic).
    n_ways : int
        Ways kept.
    n_maxspeed_tagged : int
        Kept ways whose maxspeed parsed.
    """

    lat_deg: np.ndarray
    lon_deg: np.ndarray
    osm_id: np.ndarray
    u: np.ndarray
    v: np.ndarray
    speed_kmh: np.ndarray
    road_class: np.ndarray
    country: str
    n_ways: int
    n_maxspeed_tagged: int


def read_osm(path: str | Path, country: str | None = None) -> OSMEdges:
    """Read the motorway/trunk/primary network of an ``.osm.pbf`` (or ``.osm``/``.osm.bz2``) file.

    Parameters
    ----------
    path : path
        OSM extract.
    country : str, optional
        ISO code for default speeds; guessed from the extract's bbox centre when None.

    Raises
    ------
    ValueError
        when the file is missing, unreadable, or holds no kept road with valid node locations.
    """
    import osmium

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"OSM file {path} does not exist")
    cls_index = {c: i for i, c in enumerate(OSM_CLASSES)}
    refs: list[np.ndarray] = []
    lats: list[np.ndarray] = []
    lons: list[np.ndarray] = []
    way_meta: list[tuple[int, int, float | None, float | None, str]] = []  # class, oneway, fwd, bwd, raw
    try:
        fp = osmium.FileProcessor(str(path), osmium.osm.NODE | osmium.osm.WAY).with_locations()
        for o in fp:
            if not o.is_way():
                continue
            tags = o.tags
            hw = tags.get("highway")
            if hw not in cls_index:
                continue
            pts = [(n.ref, n.lat, n.lon) for n in o.nodes if n.location.valid()]
            if len(pts) < 2:
                continue
            a = np.array(pts, dtype=np.float64)
            refs.append(np.array([p[0] for p in pts], dtype=np.int64))
            lats.append(a[:, 1])
            lons.append(a[:, 2])
            ms = tags.get("maxspeed")
            way_meta.append((cls_index[hw], _oneway(tags), tags.get("maxspeed:forward") or ms,
                             tags.get("maxspeed:backward") or ms, ms))
    except RuntimeError as exc:
        raise ValueError(f"cannot read OSM file {path} ({exc}); is it a valid .osm.pbf?") from exc
    if not refs:
        raise ValueError(f"OSM file {path} has no motorway/trunk/primary roads with node locations")
    all_lat = np.concatenate(lats)
    all_lon = np.concatenate(lons)
    if country is None:
        country = guess_country(float(np.median(all_lat)), float(np.median(all_lon)))
    all_ref = np.concatenate(refs)
    uniq, first, inv = np.unique(all_ref, return_index=True, return_inverse=True)
    us, vs, sp, rc = [], [], [], []
    n_tagged = 0
    off = 0
    for r, (ci, ow, fwd, bwd, raw) in zip(refs, way_meta, strict=True):
        idx = inv[off:off + r.size]
        off += r.size
        default = default_speed_kmh(OSM_CLASSES[ci], country)
        s_f = parse_maxspeed(fwd, country) or default
        s_b = parse_maxspeed(bwd, country) or default
        n_tagged += parse_maxspeed(raw, country) is not None
        if ow >= 0:
            us.append(idx[:-1])
            vs.append(idx[1:])
            sp.append(np.full(idx.size - 1, s_f))
            rc.append(np.full(idx.size - 1, ci, np.int8))
        if ow <= 0:
            us.append(idx[1:])
            vs.append(idx[:-1])
            sp.append(np.full(idx.size - 1, s_b))
            rc.append(np.full(idx.size - 1, ci, np.int8))
    return OSMEdges(lat_deg=all_lat[first], lon_deg=all_lon[first], osm_id=uniq,
                    u=np.concatenate(us).astype(np.int64), v=np.concatenate(vs).astype(np.int64),
                    speed_kmh=np.concatenate(sp), road_class=np.concatenate(rc), country=country,
                    n_ways=len(way_meta), n_maxspeed_tagged=int(n_tagged))
