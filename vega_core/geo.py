"""Geometry at the bottom of the house: haversine distance, unit vectors on the sphere, the benchmark endpoints,
metric projections.

All angles are degrees at the API edge; distances are km at the API edge. This module imports nothing of
``vega_core``: what needs a whole region lives above the graph (:func:`vega_core.graph.region_projection` loads an
``osm:`` region to project it; :func:`vega_core.places.parse_place` resolves a name in a region's gazetteer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

EARTH_RADIUS_KM = 6371.0088  # mean Earth radius (IUGG), km


def haversine_km(lat1, lon1, lat2, lon2):
    """Great-circle distance in km between points given in degrees (numpy-broadcasting; four floats take a
    ``math`` path with the same operations, ~10x faster per call, for the environment's per-step
    distances)."""
    if all(isinstance(v, (float, np.floating)) for v in (lat1, lon1, lat2, lon2)):
        p1, p2 = math.radians(lat1), math.radians(lat2)
        sy, sx = math.sin((p2 - p1) / 2.0), math.sin(math.radians(lon2 - lon1) / 2.0)
        a = min(1.0, max(0.0, sy * sy + math.cos(p1) * math.cos(p2) * (sx * sx)))
        return np.float64(2.0 * EARTH_RADIUS_KM * math.asin(math.sqrt(a)))
    lat1 = np.radians(lat1)
    lat2 = np.radians(lat2)
    dlat = lat2 - lat1
    dlon = np.radians(np.asarray(lon2) - np.asarray(lon1))
    a = np.sin(dlat / 2.0) ** 2 + np.cos(lat1) * np.cos(lat2) * np.sin(dlon / 2.0) ** 2
    return 2.0 * EARTH_RADIUS_KM * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))


def unit_xyz(lat_deg, lon_deg) -> np.ndarray:
    """Unit vectors ``(..., 3)`` of points given in degrees (float64): chord distances between them order like
    great-circle ones (``2 R asin(chord / 2)`` is the great-circle distance), so a k-d tree of these answers
    nearest-point queries on the sphere."""
    lat = np.radians(np.asarray(lat_deg, dtype=np.float64))
    lon = np.radians(np.asarray(lon_deg, dtype=np.float64))
    c = np.cos(lat)
    return np.stack([c * np.cos(lon), c * np.sin(lon), np.sin(lat)], axis=-1)


@dataclass(frozen=True)
class Place:
    """A benchmark endpoint (:data:`PLACES`). The gazetteer's richer record is :class:`vega_core.places.Place`."""

    name: str
    lat: float
    lon: float
    region: str


#: The paper's benchmark endpoints (city centres, WGS84 degrees). Keys are lower-case, spaces allowed. The
#: resolver (:mod:`vega_core.places`) pins these coordinates and labels, so the benchmark routes snap to the
#: same graph nodes whatever GeoNames says; every other name comes from the gazetteer.
PLACES: dict[str, Place] = {
    "san francisco": Place("San Francisco", 37.7749, -122.4194, "us"),
    "new york": Place("New York", 40.7128, -74.0060, "us"),
    "paris": Place("Paris", 48.8566, 2.3522, "fr"),
    "toulouse": Place("Toulouse", 43.6047, 1.4442, "fr"),
    "tokyo": Place("Tokyo", 35.6812, 139.7671, "jp"),
    "fukuoka": Place("Fukuoka", 33.5902, 130.4017, "jp"),
}
PLACE_ALIASES = {"sf": "san francisco", "nyc": "new york", "ny": "new york"}


# ---------------------------------------------------------------------------------------------- projections
#: metric projection per region (for the 3D scene): CONUS Albers equal-area, Lambert-93, and a Lambert
#: conformal conic centred on Japan (standard parallels 33/41 N, like JGD2011 national maps). ``osm:`` regions
#: use an azimuthal equidistant projection at the graph's bbox centre.
REGION_CRS: dict[str, str] = {
    "us": "EPSG:5070",
    "us-core": "EPSG:5070",
    "fr": "EPSG:2154",
    "jp": "+proj=lcc +lat_0=36 +lon_0=136 +lat_1=33 +lat_2=41 +x_0=0 +y_0=0 +ellps=GRS80 +units=m +no_defs",
}
REGION_CRS["jp-mlit"] = REGION_CRS["jp"]


class Projection:
    """A WGS84 <-> metric-plane projection (vectorised, pyproj).

    Parameters
    ----------
    crs : str
        Target CRS (``"EPSG:5070"`` or a PROJ string), metres.
    name : str
        Label (region key).
    """

    def __init__(self, crs: str, name: str = ""):
        from pyproj import Transformer

        self.crs = crs
        self.name = name
        self._fwd = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        self._inv = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)

    def forward(self, lat_deg, lon_deg):
        """``(lat_deg, lon_deg)`` (degrees, any shape) -> ``(x_m, y_m)`` (metres, same shape)."""
        x, y = self._fwd.transform(np.asarray(lon_deg, dtype=np.float64), np.asarray(lat_deg, dtype=np.float64))
        return x, y

    def inverse(self, x_m, y_m):
        """``(x_m, y_m)`` (metres) -> ``(lat_deg, lon_deg)`` (degrees, same shape)."""
        lon, lat = self._inv.transform(np.asarray(x_m, dtype=np.float64), np.asarray(y_m, dtype=np.float64))
        return lat, lon

    def __repr__(self) -> str:
        return f"Projection({self.crs!r}, name={self.name!r})"


def local_projection(lat0_deg: float, lon0_deg: float, name: str = "local") -> Projection:
    """Azimuthal equidistant projection centred at ``(lat0_deg, lon0_deg)``."""
    return Projection(f"+proj=aeqd +lat_0={lat0_deg:.6f} +lon_0={lon0_deg:.6f} +x_0=0 +y_0=0 +ellps=WGS84 "
                      f"+units=m +no_defs", name)
