"""What the explorer draws: the map frame, the (simplified) road network, chargers, routes and SoC ribbons.

Scene conventions
-----------------
- The map lies in the plane ``z = 0`` of the viser scene, x east and y north (the region's pyproj
  projection, north up), in *scene units* of ``MapFrame.km_per_unit`` km so that every region spans
  about :data:`MAP_SPAN_UNITS` units (cameras and marker sizes then work for the US and for France).
- Height is SoC: a route's ribbon rises to ``soc_pct * MapFrame.units_per_pct`` above the map, with the
  80 % charge cap and the 0 % floor drawn alongside.
- Each browser tab draws the network in its own ``client.scene`` (:class:`NetworkView`: a lighter copy at a
  national or regional zoom, the full budget zoomed in); trips live there too, under ``/trip``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from vega_viz.lod import (
    LodConfig,
    NetworkLod,
    polyline_deviation,
    simplify_network,
    simplify_polyline,
    tolerance_level,
    view_tolerance,
    zoom_level,
)

if TYPE_CHECKING:
    from vega_core.graph.road_graph import RoadGraph
    from vega_core.planners.trip import Trip

MAP_SPAN_UNITS = 100.0  #: the region's larger extent, scene units
RIBBON_HEIGHT_UNITS = 10.0  #: ribbon height at 100 % SoC, scene units
ROUTE_SPACING_UNITS = 0.45  #: sideways spacing of the planners' parallel route lines, scene units
ROUTE_THICKNESS_PX = 4.0  #: route line width, pixels
#: route polyline tolerance at the overview of a whole region, scene units: about half a pixel when the camera
#: frames a trip across the US (~80 units away, 50 degree field of view, 860 px); zoomed-in views use finer
#: levels (:func:`route_tolerance`)
ROUTE_TOL_UNITS = 0.05

#: road classes from most to least important; unknown names rank after these, in their graph order
ROAD_CLASS_ORDER = ("motorway", "interstate", "expressway", "autoroute", "trunk", "us_route", "national",
                    "primary", "state", "secondary", "tertiary", "other")
#: subtle blue-grey shades on the dark map, most important first (RGB 0-255)
ROAD_SHADES = ((150, 172, 204), (118, 134, 160), (96, 106, 126), (80, 87, 102))
ROAD_THICKNESS_PX = (1.8, 1.4, 1.1, 1.0)
CHARGER_RGB = (232, 72, 85)
START_RGB = (255, 255, 255)  #: the trip's start marker
GOAL_RGB = (255, 214, 10)  #: the trip's goal marker

#: planner colours (RGB 0-255); planners without an entry take :data:`EXTRA_COLORS` in order
PLANNER_COLORS: dict[str, tuple[int, int, int]] = {
    "astar": (255, 159, 28),
    "optimal": (46, 196, 182),
    "dijkstra": (177, 102, 255),
    "vega": (120, 230, 60),
}
EXTRA_COLORS = ((255, 99, 196), (90, 170, 255), (190, 140, 90), (160, 240, 255), (170, 170, 60), (140, 120, 255))  # none equal to the start (white), goal (yellow) or charger (red) markers


def planner_color(name: str, index: int = 0) -> tuple[int, int, int]:
    """Display colour of a planner (stable per name)."""
    return PLANNER_COLORS.get(name, EXTRA_COLORS[index % len(EXTRA_COLORS)])


class Projection(Protocol):
    """A region's metric projection (``vega_core.geo.region_projection``)."""

    def forward(self, lat_deg, lon_deg): ...  # -> (x_m, y_m)

    def inverse(self, x_m, y_m): ...  # -> (lat_deg, lon_deg)


@dataclass
class MapFrame:
    """Maps WGS84 degrees to scene coordinates through a region projection.

    Attributes
    ----------
    projection : Projection
        Metric projection with vectorised ``forward``/``inverse`` (metres, north up).
    origin_m : (2,) float64
        Projected point (m) placed at the scene origin (the network's bounding-box centre).
    km_per_unit : float
        Kilometres per scene unit.
    """

    projection: Projection
    origin_m: np.ndarray
    km_per_unit: float

    @classmethod
    def fit(cls, projection: Projection, lat_deg: np.ndarray, lon_deg: np.ndarray) -> MapFrame:
        """Frame centred on the points' bounding box, larger extent = :data:`MAP_SPAN_UNITS` units."""
        x, y = projection.forward(np.asarray(lat_deg, float), np.asarray(lon_deg, float))
        x, y = np.asarray(x, float), np.asarray(y, float)
        lo = np.array([x.min(), y.min()])
        hi = np.array([x.max(), y.max()])
        span_km = max(float((hi - lo).max()) / 1000.0, 1e-3)
        return cls(projection, (lo + hi) / 2.0, span_km / MAP_SPAN_UNITS)

    @property
    def units_per_pct(self) -> float:
        """Ribbon height per SoC percent, scene units."""
        return RIBBON_HEIGHT_UNITS / 100.0

    def xy_km(self, lat_deg, lon_deg) -> np.ndarray:
        """(N, 2) projected km relative to the origin."""
        x, y = self.projection.forward(np.atleast_1d(np.asarray(lat_deg, float)),
                                       np.atleast_1d(np.asarray(lon_deg, float)))
        return np.stack([np.asarray(x, float) - self.origin_m[0], np.asarray(y, float) - self.origin_m[1]],
                        axis=-1) / 1000.0

    def to_scene(self, lat_deg, lon_deg, z=0.0) -> np.ndarray:
        """(N, 3) scene points for the given coordinates (``z`` in scene units, broadcast)."""
        xy = self.xy_km(lat_deg, lon_deg) / self.km_per_unit
        zz = np.broadcast_to(np.asarray(z, float), (xy.shape[0],))
        return np.column_stack([xy, zz])

    def to_latlon(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Scene (x, y) back to (lat_deg, lon_deg)."""
        xm = np.asarray(x, float) * self.km_per_unit * 1000.0 + self.origin_m[0]
        ym = np.asarray(y, float) * self.km_per_unit * 1000.0 + self.origin_m[1]
        lat, lon = self.projection.inverse(xm, ym)
        return np.asarray(lat, float), np.asarray(lon, float)


def ray_plane_hit(origin, direction, z: float = 0.0) -> np.ndarray | None:
    """Intersection (3,) of a ray with the plane ``z``; None when parallel or behind the origin."""
    o = np.asarray(origin, float)
    d = np.asarray(direction, float)
    if abs(d[2]) < 1e-12:
        return None
    t = (z - o[2]) / d[2]
    if t < 0:
        return None
    return o + t * d


# ---------------------------------------------------------------------------- network
def class_ranks(names: list[str], speed_kmh: dict[str, float] | None = None) -> np.ndarray:
    """Importance rank per road-class name (0 = most important).

    Classes rank by their speed (``graph.meta["class_speed_kmh"]``, faster = more important) when known,
    else by :data:`ROAD_CLASS_ORDER`, else by their order in the graph.
    """
    known = {n: i for i, n in enumerate(ROAD_CLASS_ORDER)}
    speed_kmh = speed_kmh or {}
    keys = []
    for i, n in enumerate(names):
        key = str(n).lower()
        pos = next((known[k] for k in known if key == k or key.startswith(k)), len(known) + i)
        keys.append((-float(speed_kmh.get(n, 0.0)), pos))
    order = sorted(range(len(names)), key=lambda i: keys[i])
    ranks = np.empty(len(names), dtype=np.int64)
    ranks[order] = np.arange(len(names))
    return ranks


@dataclass
class NetworkDrawing:
    """The network as drawn: per shade level, the (S, 2, 3) scene segments, plus charger points, their power
    classes (:func:`vega_viz.power_classes.power_class`: -1 unrated; None: every site one class) and rated kW (0
    where unknown; which site of a cell the thinned overview draws)."""

    levels: list[tuple[np.ndarray, tuple[int, int, int], float]]
    chargers: np.ndarray  # (C, 3)
    lod: NetworkLod
    charger_class: np.ndarray | None = None  # (C,) int
    charger_kw: np.ndarray | None = None  # (C,) float

    @property
    def n_segments(self) -> int:
        return sum(int(s.shape[0]) for s, _, _ in self.levels)


def build_network_drawing(graph: RoadGraph, frame: MapFrame, lod: LodConfig | None = None,
                          node_xy_km: np.ndarray | None = None) -> NetworkDrawing:
    """Simplify ``graph`` to the segment budget and group segments by display shade.

    Parameters
    ----------
    graph : RoadGraph
    frame : MapFrame
    lod : LodConfig, optional
    node_xy_km : (N, 2) float, optional
        Precomputed ``frame.xy_km`` of all nodes.
    """
    xy = frame.xy_km(graph.lat_deg, graph.lon_deg) if node_xy_km is None else node_xy_km
    names = list(graph.meta.get("road_classes") or [f"class{i}" for i in range(int(graph.road_class.max()) + 1)])
    ranks = class_ranks(names, graph.meta.get("class_speed_kmh"))
    rc = np.clip(graph.road_class.astype(np.int64), 0, len(names) - 1)
    net = simplify_network(xy, graph.edge_source, graph.indices, ranks[rc], lod)
    seg = net.segments_km / frame.km_per_unit
    seg3 = np.concatenate([seg, np.zeros(seg.shape[:2] + (1,))], axis=-1)
    n_shades = len(ROAD_SHADES)
    shade = np.minimum(net.rank, n_shades - 1)
    levels = []
    for lvl in range(n_shades - 1, -1, -1):  # least important first, so motorways draw on top
        m = shade == lvl
        if m.any():
            levels.append((seg3[m].astype(np.float32), ROAD_SHADES[lvl], ROAD_THICKNESS_PX[lvl]))
    from vega_viz.power_classes import power_class

    chargers = frame.to_scene(graph.charger_lat_deg, graph.charger_lon_deg, 0.02) if len(graph.charger_node) \
        else np.zeros((0, 3))
    kw = np.asarray(graph.charger_kw, np.float64) if graph.charger_kw.size == chargers.shape[0] \
        else np.zeros(chargers.shape[0])
    return NetworkDrawing(levels, chargers, net, power_class(kw), np.nan_to_num(kw, nan=0.0))


def draw_network(scene, drawing: NetworkDrawing, frame: MapFrame, chargers: bool = True) -> list[str]:
    """Add the network and (with ``chargers``) the charging sites to ``scene`` (a viser ``SceneApi``) under
    ``/network``: the roads by shade, the sites as one point cloud per power class (``/network/chargers/<class>``,
    dots sized and coloured by class: :mod:`vega_viz.power_classes`). Returns the charger nodes' names. (The
    explorer draws the sites per tab instead, sized by that tab's zoom: :class:`~vega_viz.power_classes.
    ChargerView`.)"""
    from vega_viz.power_classes import class_points

    for i, (seg, rgb, px) in enumerate(drawing.levels):
        scene.add_line_segments(f"/network/roads{i}", seg, rgb, thickness=px, thickness_units="screen")
    if not chargers or not drawing.chargers.shape[0]:
        return []
    classes = drawing.charger_class if drawing.charger_class is not None \
        else np.full(drawing.chargers.shape[0], 2)
    names = []
    for cls, pts in class_points(drawing.chargers, classes):
        name = f"/network/chargers/{cls.key}"
        scene.add_point_cloud(name, pts, cls.rgb, point_size=cls.size, point_shape="circle", point_shading="flat")
        names.append(name)
    return names


def build_network_levels(graph: RoadGraph, frame: MapFrame, lod: LodConfig | None = None,
                         node_xy_km: np.ndarray | None = None) -> list[NetworkDrawing]:
    """The network's drawings from the overview to full detail: ``[overview, full]`` (``lod.overview_budget`` and
    ``lod.max_segments`` segments), or ``[full]`` alone where the full drawing fits the overview's budget."""
    cfg = lod or LodConfig()
    xy = frame.xy_km(graph.lat_deg, graph.lon_deg) if node_xy_km is None else node_xy_km
    full = build_network_drawing(graph, frame, cfg, node_xy_km=xy)
    if full.n_segments <= cfg.overview_budget:
        return [full]
    from dataclasses import replace

    over = build_network_drawing(graph, frame, replace(cfg, max_segments=cfg.overview_budget), node_xy_km=xy)
    return [over, full]


class NetworkView:
    """One scene's road network (``/network``), swapped between the overview and the full drawing as its camera
    moves (level k + 1 below ``zoom_distances[k]``, with hysteresis: :func:`~vega_viz.lod.zoom_level`); a software
    renderer pays for every segment in every frame, and at a national zoom half the segments look the same.

    Parameters
    ----------
    scene : viser ``SceneApi``
        Typically a tab's ``client.scene``.
    frame : MapFrame
    drawings : list of NetworkDrawing
        Coarsest first (:func:`build_network_levels`).
    zoom_distances : tuple of float
        ``len(drawings) - 1`` camera distances, decreasing (``(LodConfig.overview_distance,)``).
    """

    def __init__(self, scene, frame: MapFrame, drawings: list[NetworkDrawing], zoom_distances=()) -> None:
        if not drawings:
            raise ValueError("NetworkView needs at least one drawing")
        self.scene, self.frame, self.drawings = scene, frame, list(drawings)
        self.zoom_distances = tuple(float(d) for d in zoom_distances)[: len(self.drawings) - 1]
        self.level: int | None = None

    @property
    def n_segments(self) -> int:
        """Segments drawn now (0 before the first :meth:`update`)."""
        return 0 if self.level is None else self.drawings[self.level].n_segments

    def update(self, camera_distance_units: float) -> bool:
        """Draw the level for this camera distance; True when it changed (False: nothing sent)."""
        lvl = min(zoom_level(camera_distance_units, self.zoom_distances, self.level), len(self.drawings) - 1)
        if lvl == self.level:
            return False
        if self.level is not None:
            self.scene.remove_by_name("/network")
        draw_network(self.scene, self.drawings[lvl], self.frame, chargers=False)
        self.level = lvl
        return True


# ---------------------------------------------------------------------------- routes
@dataclass
class RouteGeometry:
    """A trip laid out for drawing and for the timeline.

    Attributes
    ----------
    xy : (K, 2) float64   scene positions of the step end points (index 0 = start)
    t_h : (K,) float64    elapsed hours at each point
    dist_km : (K,) float64  distance driven at each point, km
    soc_pct : (K,) float64  SoC at each point, %
    step : (K,) int64     number of trip steps completed at each point
    elev_m : (K,) float64  elevation at each point, m (NaN where the graph has no terrain)
    index : (K,) int64 or None
        For a simplified copy (:func:`route_lod`): the index of each point in the full-detail geometry
        (None for the full detail itself).
    """

    xy: np.ndarray
    t_h: np.ndarray
    dist_km: np.ndarray
    soc_pct: np.ndarray
    step: np.ndarray
    elev_m: np.ndarray | None = None
    index: np.ndarray | None = None

    @classmethod
    def from_trip(cls, trip: Trip, frame: MapFrame) -> RouteGeometry:
        lat = [trip.start["lat"]] + [s.lat for s in trip.steps]
        lon = [trip.start["lon"]] + [s.lon for s in trip.steps]
        xy = frame.to_scene(lat, lon)[:, :2]
        dt = np.array([0.0] + [s.dt_h for s in trip.steps])
        dk = np.array([0.0] + [s.length_km for s in trip.steps])
        soc = np.array([trip.initial_soc_pct] + [s.soc_pct for s in trip.steps])
        z = [trip.start.get("elevation_m")] + [s.elevation_m for s in trip.steps]
        elev = np.array([np.nan if v is None else v for v in z], dtype=np.float64)
        return cls(xy, np.cumsum(dt), np.cumsum(dk), soc, np.arange(len(lat), dtype=np.int64), elev)

    @property
    def total_h(self) -> float:
        return float(self.t_h[-1])

    def moves(self) -> np.ndarray:
        """(M, 2, 2) ground segments of the move steps (charge steps have zero length)."""
        a, b = self.xy[:-1], self.xy[1:]
        keep = np.any(a != b, axis=1)
        return np.stack([a[keep], b[keep]], axis=1)


def offset_polyline(xy: np.ndarray, offset: float) -> np.ndarray:
    """(K, 2) polyline shifted sideways by ``offset`` scene units (positive = left of travel).

    Normals are the averaged unit normals of the adjacent segments (zero-length segments, i.e. charge
    steps, are skipped), so parallel routes of several planners run side by side like metro lines.
    """
    xy = np.asarray(xy, float)
    if offset == 0.0 or xy.shape[0] < 2:
        return xy.copy()
    d = np.diff(xy, axis=0)
    n = np.linalg.norm(d, axis=1)
    good = n > 1e-12
    t = np.zeros_like(d)
    t[good] = d[good] / n[good, None]
    # carry the last valid direction over zero-length segments
    idx = np.where(good, np.arange(len(d)), -1)
    idx = np.maximum.accumulate(idx)
    first = int(np.argmax(good)) if good.any() else 0
    idx[idx < 0] = first
    t = t[idx]
    tv = np.vstack([t[:1], t]) + np.vstack([t, t[-1:]])
    tn = np.linalg.norm(tv, axis=1)
    tv = np.where(tn[:, None] > 1e-9, tv / np.maximum(tn, 1e-9)[:, None], np.vstack([t[:1], t]))
    normal = np.column_stack([-tv[:, 1], tv[:, 0]])
    return xy + offset * normal


def route_segments(geom: RouteGeometry, z: float, offset: float = 0.0) -> np.ndarray:
    """(M, 2, 3) float32 segments of a route at height ``z``, shifted sideways by ``offset`` units."""
    xy = offset_polyline(geom.xy, offset)
    a, b = xy[:-1], xy[1:]
    keep = np.any(geom.xy[:-1] != geom.xy[1:], axis=1)
    seg = np.stack([a[keep], b[keep]], axis=1)
    return np.concatenate([seg, np.full(seg.shape[:2] + (1,), z)], axis=-1).astype(np.float32)


@dataclass
class RibbonMesh:
    """A triangle mesh (what :func:`soc_ribbon` returns; ``vertices`` and ``faces`` like a trimesh)."""

    vertices: np.ndarray  # (V, 3) float64
    faces: np.ndarray  # (F, 3) int64


def soc_ribbon(geom: RouteGeometry, units_per_pct: float, offset: float = 0.0) -> RibbonMesh:
    """A wall along the route, from the map (0 %) up to the SoC at each point.

    Parameters
    ----------
    geom : RouteGeometry
        Full detail, or a simplified copy (:func:`route_lod`) for a lighter mesh.
    units_per_pct : float
        Height per SoC percent, scene units.
    offset : float
        Sideways shift (scene units) so the wall stands on its planner's route line.

    Returns
    -------
    RibbonMesh with 2K vertices (bottom row then top row) and 2(K-1) faces; draw it double-sided. (Plain
    arrays: importing trimesh for this cost the first plan of a server 0.3-1.7 s.)
    """
    k = geom.xy.shape[0]
    if k < 2:
        raise ValueError("a ribbon needs at least two route points")
    xy = offset_polyline(geom.xy, offset)
    h = np.maximum(geom.soc_pct, 0.0) * units_per_pct
    verts = np.vstack([np.column_stack([xy, np.zeros(k)]), np.column_stack([xy, h])])
    i = np.arange(k - 1)
    faces = np.vstack([np.column_stack([i, i + 1, k + i + 1]), np.column_stack([i, k + i + 1, k + i])])
    return RibbonMesh(verts, faces.astype(np.int64))


def dash_segments(xy: np.ndarray, z: float, dash_units: float, gap_units: float | None = None) -> np.ndarray:
    """(M, 2, 3) float32 dashes of ``dash_units`` (gaps of ``gap_units``, default the same) along a polyline
    at height ``z``, measured along the line (so a simplified line gets even dashes; bends inside a dash are
    followed)."""
    p = np.asarray(xy, dtype=np.float64)
    gap = dash_units if gap_units is None else gap_units
    if p.shape[0] < 2 or not dash_units > 0:
        return np.zeros((0, 2, 3), np.float32)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    period = dash_units + gap
    n = int(np.ceil(s[-1] / period)) if s[-1] > 0 else 0
    starts = np.arange(n) * period
    cuts = np.unique(np.concatenate([s, starts, np.minimum(starts + dash_units, s[-1])]))
    cuts = cuts[cuts <= s[-1]]
    pts = np.column_stack([np.interp(cuts, s, p[:, 0]), np.interp(cuts, s, p[:, 1])])
    mid = 0.5 * (cuts[:-1] + cuts[1:])
    on = (np.mod(mid, period) < dash_units) & (cuts[1:] > cuts[:-1])
    seg = np.stack([pts[:-1][on], pts[1:][on]], axis=1)
    return np.concatenate([seg, np.full(seg.shape[:2] + (1,), z)], axis=-1).astype(np.float32)


def cap_lines(geom: RouteGeometry, pct: float, units_per_pct: float, offset: float = 0.0,
              dash: int = 2, dash_units: float | None = None) -> np.ndarray:
    """(M, 2, 3) float32 line segments along the route at the height of ``pct`` SoC.

    Every ``dash``-th route segment (``dash=1``: a solid line), or, with ``dash_units``, even dashes of that
    length along the line (use it on a simplified geometry, whose segments are of very unequal length).
    """
    z = pct * units_per_pct
    if dash_units is not None and dash > 1:
        keep = np.any(geom.xy[:-1] != geom.xy[1:], axis=1)
        xy = offset_polyline(geom.xy, offset)
        xy = xy[np.concatenate([[True], keep])]
        return dash_segments(xy, z, dash_units)
    seg = route_segments(geom, z, offset)
    return seg[:: max(dash, 1)] if seg.shape[0] > 4 else seg


# ---------------------------------------------------------------------------- route level of detail
def stop_points(geom: RouteGeometry) -> np.ndarray:
    """Indices of the points where a stay begins and ends (the first and the last point of every run of charge
    steps, i.e. of zero-length steps), increasing."""
    still = np.all(geom.xy[1:] == geom.xy[:-1], axis=1)
    if not still.any():
        return np.zeros(0, dtype=np.int64)
    edge = np.diff(np.concatenate([[False], still, [False]]).astype(np.int8))
    return np.unique(np.concatenate([np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)])).astype(np.int64)


def route_lod(geom: RouteGeometry, tol_units: float, units_per_pct: float | None = None) -> RouteGeometry:
    """A simplified copy of a route for drawing (Douglas-Peucker, :func:`~vega_viz.lod.simplify_polyline`).

    The start, the goal and every charging stop (both ends of each charge step) stay; every dropped point lies
    within ``tol_units`` of the simplified line, in the map plane and (with ``units_per_pct``) also in the
    ribbon's height (SoC times ``units_per_pct``), so the route line, the SoC ribbon and its cap lines can all
    be drawn from the copy. The copy's ``index`` gives each point's index in ``geom``; the timeline keeps using
    the full-detail ``geom``.

    Parameters
    ----------
    geom : RouteGeometry
        Full detail (or already simplified: indices then refer to the original).
    tol_units : float
        Tolerance, scene units (0: an unsimplified copy).
    units_per_pct : float, optional
        Ribbon height per SoC percent (``MapFrame.units_per_pct``); None simplifies in the map plane only.
    """
    xy = np.asarray(geom.xy, dtype=np.float64)
    pts = xy if units_per_pct is None else np.column_stack([xy, np.maximum(geom.soc_pct, 0.0) * units_per_pct])
    idx = simplify_polyline(pts, tol_units, keep=stop_points(geom))
    src = idx if geom.index is None else np.asarray(geom.index)[idx]
    elev = None if geom.elev_m is None else geom.elev_m[idx]
    return RouteGeometry(xy[idx], geom.t_h[idx], geom.dist_km[idx], geom.soc_pct[idx], geom.step[idx], elev, src)


def route_tolerance(distance_units: float, fov_deg: float = 50.0, viewport_px: int = 860, px: float = 0.5) -> float:
    """Route tolerance level (scene units) for a camera ``distance_units`` from what it looks at: about ``px``
    pixels on screen, rounded down to :data:`ROUTE_TOL_UNITS` times a power of two (so a zoom redraws the routes
    only when the level changes); 0 (full detail) below a sixteenth of it."""
    tol = tolerance_level(view_tolerance(distance_units, fov_deg, viewport_px, px), ROUTE_TOL_UNITS)
    return tol if tol >= ROUTE_TOL_UNITS / 16.0 else 0.0


class RouteLevels:
    """Simplified copies of one route per tolerance level, built on first use (a few ms each)."""

    def __init__(self, geom: RouteGeometry, units_per_pct: float | None = None) -> None:
        self.geom = geom
        self.units_per_pct = units_per_pct
        self._levels: dict[float, RouteGeometry] = {}

    def at(self, tol_units: float) -> RouteGeometry:
        """The copy for ``tol_units`` (the full-detail geometry for 0)."""
        tol = float(tol_units)
        if not tol > 0.0:
            return self.geom
        if tol not in self._levels:
            self._levels[tol] = route_lod(self.geom, tol, self.units_per_pct)
        return self._levels[tol]


__all__ = ["CHARGER_RGB", "MAP_SPAN_UNITS", "ROUTE_SPACING_UNITS", "ROUTE_THICKNESS_PX", "ROUTE_TOL_UNITS",
           "MapFrame", "NetworkDrawing", "NetworkView", "RibbonMesh", "RouteGeometry", "RouteLevels", "build_network_drawing",
           "build_network_levels", "cap_lines", "class_ranks", "dash_segments", "draw_network", "offset_polyline", "planner_color",
           "polyline_deviation", "ray_plane_hit", "route_lod", "route_segments", "route_tolerance",
           "simplify_polyline", "soc_ribbon", "stop_points", "view_tolerance"]
