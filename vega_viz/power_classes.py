"""Charging sites by power class: the classes, their colours and dot sizes, and the per-class point sets the map
draws (one point cloud per class, so the ~6,000 sites of France's every-network list cost a handful of draw calls,
never one scene object per site).

Dot sizes are in scene units, like the rest of the map, so they follow the zoom as the basemap's levels do
(:class:`ChargerView`, one per tab, swapped by the camera's distance): at the overview of a whole region (~100
units across the canvas) a dot is 1-4 px and the classes read as density along the corridors; zoomed in to a
region (:data:`REGIONAL_DISTANCE` units away) the bigger, brighter dots of the high-power sites stand out at 3-7 px,
and closer still the dots shrink in scene units by powers of two so they stay that size on screen (never blobs
over a city). A site of unknown power (0 kW in its list) is its own class, drawn only where there is one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PowerClass:
    """One power class: sites rated ``lo <= kW < hi``."""

    key: str  #: scene node name part
    label: str  #: legend text
    lo: float
    hi: float
    rgb: tuple[int, int, int]
    size: float  #: dot diameter, scene units


#: the classes, lowest power first: dim small dots to bright big ones (the chargers' red, brighter with power)
POWER_CLASSES: tuple[PowerClass, ...] = (
    PowerClass("lt50", "< 50 kW", 0.0, 50.0, (125, 86, 96), 0.13),
    PowerClass("kw50", "50–149 kW", 50.0, 150.0, (190, 72, 88), 0.18),
    PowerClass("kw150", "150–249 kW", 150.0, 250.0, (232, 72, 85), 0.24),
    PowerClass("kw250", "≥ 250 kW", 250.0, float("inf"), (255, 160, 168), 0.30),
)
#: sites whose list gives no power
UNRATED = PowerClass("unrated", "kW unknown", float("nan"), float("nan"), (150, 150, 150), 0.22)


def power_class(kw) -> np.ndarray:
    """(C,) int: the index into :data:`POWER_CLASSES` of each site's rated power ``kw`` (kW); ``-1`` for a site
    without a rating (0, negative or not finite)."""
    k = np.asarray(kw, dtype=np.float64).reshape(-1)
    edges = np.array([c.lo for c in POWER_CLASSES[1:]])
    out = np.searchsorted(edges, np.where(np.isfinite(k), k, 0.0), side="right").astype(np.int64)
    out[~(np.isfinite(k) & (k > 0))] = -1
    return out


def class_of(index: int) -> PowerClass:
    """The :class:`PowerClass` of a :func:`power_class` index (:data:`UNRATED` for -1)."""
    return UNRATED if int(index) < 0 else POWER_CLASSES[int(index)]


def class_points(points: np.ndarray, classes: np.ndarray) -> list[tuple[PowerClass, np.ndarray]]:
    """``(class, (n, 3) float32 points)`` of every class that has sites, lowest power first (so the high-power
    dots draw on top), the unrated ones first of all."""
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    cls = np.asarray(classes).reshape(-1)
    if cls.shape[0] != pts.shape[0]:
        raise ValueError(f"{pts.shape[0]} sites but {cls.shape[0]} power classes")
    out = []
    for i in (-1, *range(len(POWER_CLASSES))):
        m = cls == i
        if m.any():
            out.append((class_of(i), np.ascontiguousarray(pts[m])))
    return out


def class_counts(classes: np.ndarray) -> list[tuple[PowerClass, int]]:
    """``(class, sites)`` of the classes with sites, lowest power first (the unrated ones last), for a legend."""
    cls = np.asarray(classes).reshape(-1)
    out = [(c, int((cls == i).sum())) for i, c in enumerate(POWER_CLASSES)]
    out.append((UNRATED, int((cls == -1).sum())))
    return [(c, n) for c, n in out if n]


#: camera distance (scene units) at and beyond which the dots keep their scene size (the regional zoom: a region
#: of ~300 km across the canvas); nearer, their scene size halves with every halving of the distance
REGIONAL_DISTANCE = 30.0


def size_scale(camera_distance_units: float) -> float:
    """Factor on the classes' dot sizes for a camera this far from what it looks at: 1 from
    :data:`REGIONAL_DISTANCE` out, else the power of two nearest to ``distance / REGIONAL_DISTANCE`` (a zoom
    redraws nothing until it crosses a level), at least 1/64."""
    d = float(camera_distance_units)
    if not np.isfinite(d) or d >= REGIONAL_DISTANCE:
        return 1.0
    return float(max(2.0 ** np.round(np.log2(max(d, 1e-9) / REGIONAL_DISTANCE)), 1.0 / 64.0))


class ChargerView:
    """One scene's charging sites: a point cloud per power class under ``/chargers`` (a handful of draw calls
    for thousands of sites), whose dot size follows the camera's distance (:func:`size_scale`; only the clouds'
    ``point_size`` changes, the points are sent once).

    Parameters
    ----------
    scene : viser ``SceneApi``
        Typically a tab's ``client.scene`` (sizes follow that tab's camera).
    points : (C, 3) float
        Site positions, scene units (``NetworkDrawing.chargers``).
    classes : (C,) int
        :func:`power_class` of each site.
    """

    def __init__(self, scene, points: np.ndarray, classes: np.ndarray) -> None:
        self.scene = scene
        self.scale: float | None = None
        self.handles: dict[str, tuple[PowerClass, object]] = {}
        self._groups = class_points(points, classes)

    def update(self, camera_distance_units: float) -> bool:
        """Draw the sites (first call) or resize their dots for this camera distance; True when anything changed."""
        s = size_scale(camera_distance_units)
        if s == self.scale and self.handles:
            return False
        self.scale = s
        if not self.handles:
            for cls, pts in self._groups:
                name = f"/chargers/{cls.key}"
                self.handles[name] = (cls, self.scene.add_point_cloud(name, pts, cls.rgb, point_size=cls.size * s,
                                                                      point_shape="circle", point_shading="flat"))
            return bool(self.handles)
        for cls, h in self.handles.values():
            try:
                h.point_size = cls.size * s
            except Exception:  # noqa: BLE001 - a node removed meanwhile (tab closing)
                pass
        return True

    def remove(self) -> None:
        for _, h in self.handles.values():
            h.remove()
        self.handles.clear()
        self.scale = None


__all__ = ["POWER_CLASSES", "REGIONAL_DISTANCE", "ChargerView", "size_scale", "UNRATED", "PowerClass", "class_counts", "class_of", "class_points", "power_class"]
