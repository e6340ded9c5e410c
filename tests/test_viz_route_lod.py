"""Route level of detail: polyline simplification, simplified route copies, ribbon and dashes (fast, no browser)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from vega_viz.lod import polyline_deviation, simplify_polyline, tolerance_level, view_tolerance
from vega_viz.scene import (
    ROUTE_TOL_UNITS,
    RibbonMesh,
    RouteGeometry,
    RouteLevels,
    cap_lines,
    dash_segments,
    route_lod,
    route_segments,
    route_tolerance,
    soc_ribbon,
    stop_points,
)


def _walk(k: int, seed: int = 0, dims: int = 2) -> np.ndarray:
    """A wiggly road-like polyline: a random walk with a drift, ~0.3 units per step."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(0.0, 0.15, (k, dims))
    steps[:, 0] += 0.25
    return np.cumsum(steps, axis=0)


def _geom(k: int = 400, seed: int = 1, stops=(100, 250)) -> RouteGeometry:
    """A route with stationary charge runs (3 charge steps each) at the given point indices."""
    xy = _walk(k, seed)
    soc = np.linspace(80.0, 10.0, k)
    pts, socs = [], []
    for i in range(k):
        pts.append(xy[i])
        socs.append(soc[i])
        if i in stops:  # charge: the position stays, SoC rises in three steps
            for s in (30.0, 50.0, 70.0):
                pts.append(xy[i])
                socs.append(soc[i] + s)
    xy = np.array(pts)
    n = xy.shape[0]
    t = np.cumsum(np.r_[0.0, np.full(n - 1, 0.1)])
    d = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]
    return RouteGeometry(xy, t, d, np.array(socs), np.arange(n, dtype=np.int64), np.full(n, 100.0))


# ------------------------------------------------------------------ simplify_polyline
@pytest.mark.parametrize("tol", [0.01, 0.05, 0.2, 1.0])
@pytest.mark.parametrize("dims", [2, 3])
def test_simplify_polyline_within_tolerance(tol, dims):
    xy = _walk(2000, seed=dims, dims=dims)
    idx = simplify_polyline(xy, tol)
    assert idx[0] == 0 and idx[-1] == len(xy) - 1
    assert np.all(np.diff(idx) > 0)
    assert polyline_deviation(xy, idx) <= tol + 1e-12
    assert len(idx) < len(xy)


def test_simplify_polyline_fewer_points_for_larger_tolerance():
    xy = _walk(3000, seed=4)
    counts = [len(simplify_polyline(xy, t)) for t in (0.01, 0.05, 0.2, 1.0)]
    assert counts == sorted(counts, reverse=True) and counts[-1] < counts[0] / 5


def test_simplify_polyline_keeps_required_points():
    xy = _walk(500, seed=2)
    keep = np.array([17, 123, 124, 400])
    idx = simplify_polyline(xy, 5.0, keep=keep)
    assert set(keep) <= set(idx.tolist()) and {0, 499} <= set(idx.tolist())
    assert polyline_deviation(xy, idx) <= 5.0
    # indices out of range are ignored, duplicates are harmless
    assert simplify_polyline(xy, 5.0, keep=np.array([-3, 17, 17, 10**6])).tolist() == \
        simplify_polyline(xy, 5.0, keep=np.array([17])).tolist()


def test_simplify_polyline_edge_cases():
    line = np.column_stack([np.linspace(0, 10, 50), np.zeros(50)])
    assert simplify_polyline(line, 1e-9).tolist() == [0, 49]  # collinear points go
    assert simplify_polyline(line, 0.0).tolist() == list(range(50))  # 0: everything stays
    assert simplify_polyline(line[:2], 1.0).tolist() == [0, 1]
    assert simplify_polyline(line[:1], 1.0).tolist() == [0]
    assert simplify_polyline(np.zeros((0, 2)), 1.0).tolist() == []
    # repeated points (charge steps) and a closed loop (first point == last point)
    loop = np.array([[0, 0], [1, 0], [1, 0], [1, 1], [0, 1], [0, 0]], float)
    idx = simplify_polyline(loop, 0.1)
    assert polyline_deviation(loop, idx) <= 0.1 and idx[0] == 0 and idx[-1] == 5


def test_deviation_is_to_the_segment_not_the_line():
    # a spike that goes back beyond the segment's end: the distance to the infinite line is 0
    xy = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.0]])
    assert polyline_deviation(xy, np.array([0, 2])) == pytest.approx(1.0)
    assert simplify_polyline(xy, 0.5).tolist() == [0, 1, 2]


def test_tolerances():
    assert view_tolerance(80.0, 50.0, 860, 0.5) == pytest.approx(80.0 * np.tan(np.radians(25)) / 860)
    assert tolerance_level(0.05) == pytest.approx(0.05)
    assert tolerance_level(0.09) == pytest.approx(0.05) and tolerance_level(0.11) == pytest.approx(0.1)
    assert tolerance_level(0.03) == pytest.approx(0.025) and tolerance_level(0.0) == 0.0
    levels = [route_tolerance(d) for d in (1.0, 10.0, 40.0, 80.0, 160.0, 400.0)]
    assert levels == sorted(levels) and levels[0] == 0.0  # close up: full detail
    assert all(v == 0.0 or np.isclose(np.log2(v / ROUTE_TOL_UNITS), round(np.log2(v / ROUTE_TOL_UNITS)))
               for v in levels)


# ------------------------------------------------------------------ route_lod
def test_stop_points_are_the_ends_of_each_stay():
    g = _geom(stops=(100, 250))
    # point 100 then 3 charge points at the same place: the stay runs from point 100 to point 103
    assert stop_points(g).tolist() == [100, 103, 253, 256]
    assert stop_points(_geom(stops=())).tolist() == []


@pytest.mark.parametrize("tol", [0.02, 0.1, 0.5])
def test_route_lod_keeps_ends_and_stops_within_tolerance(tol):
    g = _geom()
    s = route_lod(g, tol, units_per_pct=0.1)
    assert s.xy.shape[0] < g.xy.shape[0]
    idx = s.index
    assert idx[0] == 0 and idx[-1] == g.xy.shape[0] - 1 and np.all(np.diff(idx) > 0)
    assert set(stop_points(g).tolist()) <= set(idx.tolist())
    # every field is the full-detail value at the kept points (the timeline stays exact there)
    for f in ("xy", "t_h", "dist_km", "soc_pct", "step", "elev_m"):
        assert np.array_equal(getattr(s, f), getattr(g, f)[idx])
    assert s.total_h == g.total_h
    # within the tolerance on the map, and in the ribbon's height
    assert polyline_deviation(g.xy, idx) <= tol + 1e-12
    assert polyline_deviation(np.column_stack([g.xy, g.soc_pct * 0.1]), idx) <= tol + 1e-12
    # the charge at a stop is kept whole: SoC before and after the stay
    for a in stop_points(g):
        k = int(np.searchsorted(idx, a))
        assert s.soc_pct[k] == g.soc_pct[a]


def test_route_lod_map_plane_only_and_nesting():
    g = _geom()
    flat = route_lod(g, 0.2)
    assert polyline_deviation(g.xy, flat.index) <= 0.2
    assert flat.xy.shape[0] <= route_lod(g, 0.2, units_per_pct=0.1).xy.shape[0]
    again = route_lod(flat, 0.5)  # a copy of a copy refers to the original
    assert set(again.index.tolist()) <= set(flat.index.tolist())
    assert np.array_equal(again.xy, g.xy[again.index])
    full = route_lod(g, 0.0)
    assert np.array_equal(full.xy, g.xy) and np.array_equal(full.index, np.arange(g.xy.shape[0]))


def test_route_levels_cache():
    g = _geom()
    lv = RouteLevels(g, 0.1)
    assert lv.at(0.0) is g
    a = lv.at(0.1)
    assert lv.at(0.1) is a and a.xy.shape[0] < g.xy.shape[0]
    assert lv.at(0.4).xy.shape[0] <= a.xy.shape[0]


def test_drawing_from_simplified_route():
    g = _geom()
    s = route_lod(g, 0.1, units_per_pct=0.1)
    seg = route_segments(s, 0.08, 0.45)
    assert seg.dtype == np.float32 and seg.shape[1:] == (2, 3) and np.all(seg[..., 2] == np.float32(0.08))
    assert seg.shape[0] < route_segments(g, 0.08, 0.45).shape[0] / 2
    mesh = soc_ribbon(s, 0.1, 0.3)
    k = s.xy.shape[0]
    assert isinstance(mesh, RibbonMesh)
    assert mesh.vertices.shape == (2 * k, 3) and mesh.faces.shape == (2 * (k - 1), 3)
    assert mesh.faces.max() == 2 * k - 1 and mesh.faces.min() == 0
    assert np.allclose(mesh.vertices[k:, 2], np.maximum(s.soc_pct, 0) * 0.1)
    floor = cap_lines(s, 0.0, 0.1, 0.3, dash=1)
    assert floor.shape[0] == seg.shape[0] and np.all(floor[..., 2] == 0.0)


def test_dashes_are_even_and_on_the_line():
    xy = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0]])  # 15 units, one bend
    d = dash_segments(xy, 8.0, 1.0)
    assert np.all(d[..., 2] == 8.0)
    lengths = np.linalg.norm(d[:, 1, :2] - d[:, 0, :2], axis=1)
    assert lengths.sum() == pytest.approx(8.0)  # dashes [0,1], [2,3], ... [14,15]: 8 units of 15
    on_line = (np.isclose(d[..., 1], 0.0) & (d[..., 0] <= 10.0 + 1e-9)) | np.isclose(d[..., 0], 10.0)
    assert on_line.all()
    assert dash_segments(xy[:1], 0.0, 1.0).shape == (0, 2, 3)
    g = _geom()
    cap = cap_lines(route_lod(g, 0.1, 0.1), 80.0, 0.1, 0.0, dash_units=0.6)
    assert np.allclose(cap[..., 2], 8.0) and cap.shape[0] > 10


def test_ribbon_does_not_import_trimesh():
    code = ("import sys, numpy as np; from vega_viz.scene import RouteGeometry, soc_ribbon; "
            "g = RouteGeometry(np.zeros((3, 2)) + np.arange(3)[:, None], np.arange(3.0), np.arange(3.0), "
            "np.full(3, 50.0), np.arange(3)); soc_ribbon(g, 0.1); assert 'trimesh' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_route_lod_on_a_planned_trip():
    """A toy planner's trip on the synthetic grid: its charge stops survive simplification."""
    from viz_standin import LaeaProjection, grid_graph, toy_planner

    from vega_core.energy.physics import list_presets
    from vega_core.planners.trip import PlanOptions
    from vega_core.vehicles.load import load_vehicle
    from vega_viz.scene import MapFrame

    graph = grid_graph(n=12)
    frame = MapFrame.fit(LaeaProjection(46.5, 2.5), graph.lat_deg, graph.lon_deg)
    # along the second row of the grid: it passes the chargers at columns 1, 4, 7 and 10
    trip = toy_planner("astar")(graph, 12, 23, load_vehicle(list_presets()[0]), PlanOptions(initial_soc_pct=45.0))
    assert trip.feasible and any(s.action == "charge" for s in trip.steps)
    g = RouteGeometry.from_trip(trip, frame)
    s = route_lod(g, 0.05, frame.units_per_pct)
    assert s.xy.shape[0] < g.xy.shape[0]
    for i, step in enumerate(trip.steps):  # step i runs from point i to point i + 1
        if step.action == "charge" and (i == 0 or trip.steps[i - 1].action != "charge"):
            assert i in s.index  # where the stay begins
    assert polyline_deviation(np.column_stack([g.xy, g.soc_pct * frame.units_per_pct]), s.index) <= 0.05


class _RecordingScene:
    """A viser scene that remembers the line segments it was given (name -> (M, 2, 3) array)."""

    def __init__(self, scene) -> None:
        self._scene = scene
        self.lines: dict[str, np.ndarray] = {}

    def add_line_segments(self, name, points, *a, **k):
        self.lines[name] = np.asarray(points)
        return self._scene.add_line_segments(name, points, *a, **k)

    def __getattr__(self, name):
        return getattr(self._scene, name)


def test_explorer_draws_simplified_routes(server):
    """With the drawing patch in the explorer: the routes sent are simplified, the timeline keeps full detail."""
    from viz_standin import LaeaProjection, grid_graph, toy_planner

    from vega_core.planners.registry import PlannerInfo
    from vega_viz.app import ExplorerApp, ExplorerSession

    if not hasattr(ExplorerSession, "_drawn_geom"):
        pytest.skip("the explorer draws full-detail routes (drawing patch not applied to vega_viz/route_drawing.py)")
    planners = {n: PlannerInfo(n, n, toy_planner(n, w)) for n, w in (("astar", "length"), ("optimal", "time"))}
    from vega_core.energy.physics import list_presets
    from vega_core.vehicles.load import load_vehicle

    app = ExplorerApp(grid_graph(n=10), LaeaProjection(46.5, 2.5), planners=planners,
                      vehicles={"car": load_vehicle(list_presets()[0])})
    scene = _RecordingScene(server.scene)
    s = ExplorerSession(app, scene, server.gui)
    s.set_trip(app.endpoint(0), app.endpoint(99))
    assert s.request_plan(blocking=True)
    for name, geom in s.geoms.items():
        assert geom.index is None and geom.xy.shape[0] == len(s.trips[name].steps) + 1  # full detail
        sent = scene.lines[f"/trip/routes/{name}"]
        assert 0 < sent.shape[0] <= route_segments(geom, 0.0).shape[0]
    s._draw_routes(distance=400.0)  # far away: a coarser level, fewer segments
    far = {n: scene.lines[f"/trip/routes/{n}"].shape[0] for n in s.geoms}
    s._draw_routes(distance=1.0)  # close up: full detail
    near = {n: scene.lines[f"/trip/routes/{n}"].shape[0] for n in s.geoms}
    assert all(far[n] <= near[n] == route_segments(s.geoms[n], 0.0).shape[0] for n in s.geoms)
