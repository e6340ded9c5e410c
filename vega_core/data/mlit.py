"""Japanese expressways from MLIT National Land Numerical Information N06 (ordered per route).

``highway_path.geojson.gz``: one LineString per section between two facilities (IC/JCT/SA/PA), with
``road_name``, ``order``, ``source``/``target`` facility names and ``length`` (km, MLIT). Sections of different
roads meet at identical coordinates (junctions), so the network is joined like Travel Mapping: coordinates
rounded to 1e-6 deg are one node. The geometry is much denser than Travel Mapping's (about 130k vertices vs
about 23k for all of TM Japan), but N06 has expressways only (no national routes).
"""

from __future__ import annotations

import gzip
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class MLITPaths:
    """Vertices of every section LineString, concatenated.

    Attributes
    ----------
    lat_deg, lon_deg : (P,) float64
        Vertex coordinates, degrees.
    section_id : (P,) int32
        Section index of each vertex (sections are contiguous).
    road_name : list[str]
        Road name per section.
    length_km : (S,) float64
        MLIT section length, km.
    """

    lat_deg: np.ndarray
    lon_deg: np.ndarray
    section_id: np.ndarray
    road_name: list[str]
    length_km: np.ndarray


def read_highway_paths(path: str | Path) -> MLITPaths:
    """Read ``highway_path.geojson(.gz)``.

    Raises
    ------
    ValueError
        for an unreadable file or one without LineString features.
    """
    path = Path(path)
    try:
        opener = gzip.open if path.suffix == ".gz" else open
        with opener(path, "rt", encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, EOFError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"MLIT file {path} is unreadable or corrupt ({exc}); delete it and fetch it again") from exc
    feats = [ft for ft in data.get("features", []) if (ft.get("geometry") or {}).get("type") == "LineString"]
    if not feats:
        raise ValueError(f"MLIT file {path} has no LineString features")
    coords = [np.asarray(ft["geometry"]["coordinates"], dtype=np.float64)[:, :2] for ft in feats]
    counts = np.array([c.shape[0] for c in coords])
    xy = np.concatenate(coords)
    return MLITPaths(lat_deg=xy[:, 1].copy(), lon_deg=xy[:, 0].copy(),
                     section_id=np.repeat(np.arange(len(feats), dtype=np.int32), counts),
                     road_name=[str(ft["properties"].get("road_name", "")) for ft in feats],
                     length_km=np.array([float(ft["properties"].get("length") or 0.0) for ft in feats]))
