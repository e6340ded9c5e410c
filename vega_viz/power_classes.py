"""Charging sites by power class: the classes, their colours and dot sizes, and the per-class point sets the map
draws (one point cloud per class, so the ~6,000 sites of France's every-network list cost a handful of draw calls,
never one scene object per site).

Dot sizes are in scene units, like the rest of the map, so they follow the zoom as the basemap's levels do
(:class:`ChargerView`, one per tab, swapped by the camera's distance): at the overview of a whole region (~100
units across the canvas) a dot is 1-4 px and the classes read as density along the corridors; zoomed in to a
region (:data:`REGIONAL_DISTANCE` units away) the bigger, brighter dots of the high-power sites stand out at 3-7 px,
and closer still the dots shrink in scene units by powers of two so they stay that size on screen (never blobs
over a city). A site of unknown power (0 kW in its list) is its own class, drawn only where there is one.

Level of detail: from :data:`REGIONAL_DISTANCE` out (a region or the whole country on the canvas) the view draws
a thinned set, the most powerful site of every grid cell of about ten screen pixels (:func:`thin_cell`, on the
network drawing's grid: :func:`~vega_viz.lod.thin_points`), so every class keeps its colour and size, the dense
corridors still read as such and the fast sites stand out; the sites of the planned routes' stops and those along
the routes are always drawn. Nearer, every site is drawn. The legend counts every site of each class.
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


#: charging-site thinning at a regional or national zoom (camera :data:`REGIONAL_DISTANCE` or farther): one site per
#: grid cell of about this many screen pixels (rounded down to a level :data:`THIN_BASE_UNITS` times a power of two,
#: so 5-10 px, and a zoom redraws only when the level changes)
THIN_CELL_PX = 10.0
THIN_BASE_UNITS = 0.1  #: the cell levels' base, scene units


def thin_cell(camera_distance_units: float, fov_deg: float = 75.0, viewport_px: int = 860) -> float:
    """Grid cell (scene units) of the charging sites drawn for a camera this far from what it looks at: 0 (every
    site) nearer than :data:`REGIONAL_DISTANCE`, where dots shrink to keep their size on screen; from there out,
    :data:`THIN_CELL_PX` pixels (:func:`~vega_viz.lod.view_tolerance`) rounded down to a level
    (:func:`~vega_viz.lod.tolerance_level`, the route drawing's zoom levels)."""
    from vega_viz.lod import tolerance_level, view_tolerance

    d = float(camera_distance_units)
    if not np.isfinite(d) or d < REGIONAL_DISTANCE:
        return 0.0
    return tolerance_level(view_tolerance(d, fov_deg, viewport_px, THIN_CELL_PX), THIN_BASE_UNITS)


class ChargerView:
    """One scene's charging sites: a point cloud per power class under ``/chargers`` (a handful of draw calls
    for thousands of sites), whose dot size follows the camera's distance (:func:`size_scale`; only the clouds'
    ``point_size`` changes) and whose sites are thinned at a regional or national zoom (:func:`thin_cell`): the
    most powerful site of every cell of ~10 px (:func:`~vega_viz.lod.thin_points`, so the power classes' colours
    and the corridors' density still read), plus the sites in :meth:`set_keep` (the planned routes' stops and the
    sites along them), always. Nearer than :data:`REGIONAL_DISTANCE` every site is drawn. A software renderer
    pays for every dot in every frame: France's 6,071 sites cost ~150 ms a frame; thinned, ~1,300 of them.

    Parameters
    ----------
    scene : viser ``SceneApi``
        Typically a tab's ``client.scene`` (sizes follow that tab's camera).
    points : (C, 3) float
        Site positions, scene units (``NetworkDrawing.chargers``).
    classes : (C,) int
        :func:`power_class` of each site.
    priority : (C,) float, optional
        Which site of a cell is drawn when thinned (highest first; default the power class, then the lower index):
        the rated kW (``NetworkDrawing.charger_kw``).
    """

    def __init__(self, scene, points: np.ndarray, classes: np.ndarray, priority: np.ndarray | None = None) -> None:
        self.scene = scene
        self.scale: float | None = None
        self.cell: float | None = None  #: grid cell of the sites drawn (0: every site); None before the first draw
        self.handles: dict[str, tuple[PowerClass, object]] = {}
        self.points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        self.classes = np.asarray(classes).reshape(-1)
        if self.classes.shape[0] != self.points.shape[0]:
            raise ValueError(f"{self.points.shape[0]} sites but {self.classes.shape[0]} power classes")
        pr = self.classes.astype(np.float64) if priority is None else np.asarray(priority, np.float64).reshape(-1)
        self.priority = pr
        self.keep = np.zeros(0, dtype=np.int64)  #: sites always drawn (the routes' stops and the sites along them)
        self.drawn = np.arange(self.points.shape[0], dtype=np.int64)  #: indices of the sites drawn now
        self._thinned: dict[float, np.ndarray] = {}  #: cell -> its thinned sites (without ``keep``)
        self._dirty = False  #: ``keep`` changed since the last draw
        self._groups = class_points(self.points, self.classes)

    def selection(self, cell: float) -> np.ndarray:
        """The sites drawn with grid ``cell`` (0: all): the thinned set plus :attr:`keep`, increasing."""
        n = self.points.shape[0]
        if not cell > 0.0:
            return np.arange(n, dtype=np.int64)
        if cell not in self._thinned:
            from vega_viz.lod import thin_points

            self._thinned[cell] = thin_points(self.points[:, :2], cell, self.priority)
        sel = self._thinned[cell]
        return np.union1d(sel, self.keep).astype(np.int64) if self.keep.size else sel

    def set_keep(self, indices) -> bool:
        """Sites always drawn, whatever the zoom (e.g. the planned routes' stops and the sites along them); they
        show with the next :meth:`update`. True when the set changed."""
        kk = np.unique(np.asarray(indices, dtype=np.int64).reshape(-1))
        kk = kk[(kk >= 0) & (kk < self.points.shape[0])]
        if np.array_equal(kk, self.keep):
            return False
        self.keep = kk
        self._dirty = True
        return True

    def update(self, camera_distance_units: float, fov_deg: float = 75.0) -> bool:
        """Draw the sites for this camera distance (first call, a new thinning level or a new :attr:`keep`) or
        resize their dots; True when anything changed (False: nothing sent)."""
        s = size_scale(camera_distance_units)
        cell = thin_cell(camera_distance_units, fov_deg)
        redraw = not self.handles or cell != self.cell or (self._dirty and cell > 0.0)
        if not redraw and s == self.scale:
            return False
        if redraw:
            sel = self.selection(cell)
            if self.handles and np.array_equal(sel, self.drawn):  # the same sites: at most a resize
                self.cell, self._dirty = cell, False
                redraw = False
                if s == self.scale:
                    return False
        self.scale = s
        if redraw:
            self._draw(cell, sel)
            return True
        for cls, h in self.handles.values():
            try:
                h.point_size = cls.size * s
            except Exception:  # noqa: BLE001 - a node removed meanwhile (tab closing)
                pass
        return True

    def _draw(self, cell: float, sel: np.ndarray) -> None:
        self.cell, self.drawn, self._dirty = cell, sel, False
        mask = np.zeros(self.points.shape[0], dtype=bool)
        mask[sel] = True
        for i in (-1, *range(len(POWER_CLASSES))):
            cls = class_of(i)
            name = f"/chargers/{cls.key}"
            m = mask & (self.classes == i)
            if not m.any():
                old = self.handles.pop(name, None)
                if old is not None:
                    old[1].remove()
                continue
            self.handles[name] = (cls, self.scene.add_point_cloud(
                name, np.ascontiguousarray(self.points[m]), cls.rgb, point_size=cls.size * self.scale,
                point_shape="circle", point_shading="flat"))

    def remove(self) -> None:
        for _, h in self.handles.values():
            h.remove()
        self.handles.clear()
        self.scale = self.cell = None


__all__ = ["POWER_CLASSES", "REGIONAL_DISTANCE", "THIN_BASE_UNITS", "THIN_CELL_PX", "ChargerView", "size_scale", "thin_cell", "UNRATED", "PowerClass", "class_counts", "class_of", "class_points", "power_class"]
