"""Geography helpers: haversine distance, named places, per-region metric projections.

All angles are degrees at the API edge; distances are km at the API edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

EARTH_RADIUS_KM = 6371.0088  # mean Earth radius (IUGG), km


def haversine_km(lat1, lon1, lat2, lon2):
    """Great-circle distance in km between points given in degrees (numpy-broadcasting)."""
    lat1 = np.radians(lat1)
    lat2 = np.radians(lat2)
    dlat = lat2 - lat1
    dlon = np.radians(np.asarray(lon2) - np.asarray(lon1))
    a = np.sin(dlat / 2.0) ** 2 + np.cos(lat1) * np.cos(lat2) * np.sin(dlon / 2.0) ** 2
    return 2.0 * EARTH_RADIUS_KM * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))


@dataclass(frozen=True)
class Place:
    """A named place used by benchmarks and the UI."""

    name: str
    lat: float
    lon: float
    region: str


#: Benchmark endpoints (city centres, WGS84 degrees). Keys are lower-case, spaces allowed.
PLACES: dict[str, Place] = {
    "san francisco": Place("San Francisco", 37.7749, -122.4194, "us"),
    "new york": Place("New York", 40.7128, -74.0060, "us"),
    "paris": Place("Paris", 48.8566, 2.3522, "fr"),
    "toulouse": Place("Toulouse", 43.6047, 1.4442, "fr"),
    "tokyo": Place("Tokyo", 35.6812, 139.7671, "jp"),
    "fukuoka": Place("Fukuoka", 33.5902, 130.4017, "jp"),
}
PLACE_ALIASES = {"sf": "san francisco", "nyc": "new york", "ny": "new york"}


def parse_place(text: str) -> tuple[float, float, str]:
    """Resolve ``text`` (a named place or ``"lat,lon"``) to ``(lat_deg, lon_deg, label)``.

    Raises
    ------
    ValueError
        for an unknown name or malformed / out-of-range coordinates.
    """
    t = text.strip()
    key = PLACE_ALIASES.get(t.lower(), t.lower())
    if key in PLACES:
        p = PLACES[key]
        return p.lat, p.lon, p.name
    if "," in t:
        parts = t.split(",")
        if len(parts) == 2:
            try:
                lat, lon = float(parts[0]), float(parts[1])
            except ValueError:
                raise ValueError(f"cannot parse coordinates {text!r}: expected 'lat,lon' in degrees") from None
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                raise ValueError(f"coordinates {text!r} out of range (lat in [-90,90], lon in [-180,180])")
            return lat, lon, f"{lat:.5f},{lon:.5f}"
    known = ", ".join(p.name for p in PLACES.values())
    raise ValueError(f"unknown place {text!r}: use one of {known} or 'lat,lon'")
