"""Explorer callbacks without a browser: click snapping, presets, planning, concurrency, timeline, export.

Runs on the real ``fr`` graph and the registered planners; a synthetic grid and toy planners (tests/viz_standin)
are used in addition where a test needs control (slow or failing planners).
"""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from vega_core.planners.registry import PlannerInfo
from vega_viz.app import ExplorerApp, ExplorerSession, timeline_state
from vega_viz.lod import LodConfig, simplify_network, undirected_edges
from vega_viz.panels import CUSTOM_TRIP, chart_data, compare_markdown
from vega_viz.scene import ROAD_SHADES, MapFrame, RouteGeometry, class_ranks, ray_plane_hit, soc_ribbon

viser = pytest.importorskip("viser")
from viz_standin import LaeaProjection, grid_graph, toy_planner  # noqa: E402


@pytest.fixture(scope="module")
def fr_app(mirror, server):
    from vega_core.graph import load_region, region_projection

    app = ExplorerApp(load_region("fr"), region_projection("fr"))
    app.attach(server)
    return app


@pytest.fixture(scope="module")
def toy_app():
    planners = {n: PlannerInfo(n, n, toy_planner(n, w)) for n, w in (("astar", "length"), ("optimal", "time"))}
    return ExplorerApp(grid_graph(n=10), LaeaProjection(46.5, 2.5), planners=planners)


def new_session(app, server) -> ExplorerSession:
    return ExplorerSession(app, server.scene, server.gui)


# ------------------------------------------------------------------ level of detail
def test_lod_meets_budget_on_real_network(fr_app):
    g = fr_app.graph
    xy = fr_app.frame.xy_km(g.lat_deg, g.lon_deg)
    ranks = np.zeros(g.n_edges, dtype=np.int64)
    full = simplify_network(xy, g.edge_source, g.indices, ranks, LodConfig(max_segments=10**9))
    assert full.cell_km == 0.0 and full.n_segments == full.n_input <= g.n_edges // 2 + 1
    lod = simplify_network(xy, g.edge_source, g.indices, ranks, LodConfig(max_segments=2000))
    assert 1000 < lod.n_segments <= 2000 and lod.cell_km > 0
    # the simplified network still spans the country (within one cell of the full extent)
    ext = np.ptp(lod.segments_km.reshape(-1, 2), axis=0)
    assert np.all(ext > np.ptp(xy, axis=0) - 2 * lod.cell_km)


def test_undirected_edges_keep_best_rank():
    a, b, r = undirected_edges(np.array([0, 1, 2, 2]), np.array([1, 0, 2, 0]), np.array([3, 1, 0, 2]))
    assert a.tolist() == [0, 0] and b.tolist() == [1, 2] and r.tolist() == [1, 2]
    with pytest.raises(ValueError, match="max_segments"):
        LodConfig(max_segments=0)


def test_class_ranks_follow_speed():
    r = class_ranks(["autoroute", "voie_rapide", "nationale"], {"autoroute": 130, "voie_rapide": 110,
                                                                "nationale": 80})
    assert r.tolist() == [0, 1, 2]
    assert class_ranks(["secondary", "motorway"]).tolist() == [1, 0]


def test_network_drawing_on_real_fr(fr_app):
    d = fr_app.drawing
    assert d.n_segments == d.lod.n_segments > 1000
    assert d.chargers.shape == (fr_app.graph.charger_node.size, 3) and d.chargers.shape[0] > 50
    pts = np.concatenate([s.reshape(-1, 3) for s, _, _ in d.levels])
    assert np.abs(pts[:, :2]).max() <= 51.0  # the region spans ~100 scene units, centred


def test_network_is_lighter_zoomed_out(fr_app, server):
    """A national or regional zoom draws the overview budget (motorways kept), zoomed in the full network."""
    over, full = fr_app.network_levels
    assert full is fr_app.drawing and full.n_segments <= LodConfig().max_segments < full.lod.n_input
    assert over.n_segments <= LodConfig().overview_segments < full.n_segments and over.lod.cell_km > full.lod.cell_km
    motorway = [s.shape[0] for s, rgb, _ in over.levels if rgb == ROAD_SHADES[0]]
    assert motorway and motorway[0] > 0.4 * over.n_segments  # the motorways stay, on top (drawn last)
    assert over.levels[-1][1] == ROAD_SHADES[0]
    with pytest.raises(ValueError, match="overview_segments"):
        LodConfig(overview_segments=0)
    assert LodConfig(max_segments=3000).overview_budget == 3000
    s = new_session(fr_app, server)
    v = s.network_view
    assert v.level == 0 and v.n_segments == over.n_segments  # the overview (no client: 80 units away)
    d = LodConfig().overview_distance
    s.on_camera(d * 0.95)  # within the hysteresis: unchanged
    assert v.level == 0
    s.on_camera(d * 0.5)
    assert v.level == 1 and v.n_segments == full.n_segments
    s.on_camera(d * 1.05)
    assert v.level == 1
    s.on_camera(d * 1.3)  # e.g. the framed view of a 700 km trip (~54 units)
    assert v.level == 0


def test_small_network_has_one_level(toy_app, server):
    assert len(toy_app.network_levels) == 1
    s = new_session(toy_app, server)
    s.on_camera(5.0)
    assert s.network_view.level == 0 and not s.network_view.update(200.0)


# ------------------------------------------------------------------ picking
def test_ray_hits_map_plane():
    hit = ray_plane_hit((1.0, 2.0, 10.0), (0.5, 0.0, -1.0))
    assert np.allclose(hit, (6.0, 2.0, 0.0))
    assert ray_plane_hit((0, 0, 10), (1, 0, 0)) is None  # parallel
    assert ray_plane_hit((0, 0, 10), (0, 0, 1)) is None  # pointing away


def test_click_ray_snaps_to_nearest_node(fr_app, server):
    s = new_session(fr_app, server)
    k = 1234
    x, y = fr_app.node_xy[k]
    cam = np.array([x + 20.0, y - 30.0, 40.0])
    direction = np.array([x, y, 0.0]) - cam
    assert s.click_ray(cam, direction / np.linalg.norm(direction)) == k
    assert s.start.node == k and s.goal is None
    # a second click (slightly off a node) sets the goal at the nearest node
    k2 = 4321
    x2, y2 = fr_app.node_xy[k2]
    assert s.click_ray((x2 + 1e-3, y2, 50.0), (0.0, 0.0, -1.0)) == k2
    assert s.goal.node == k2
    assert "node" not in s.panels.start_text.value and s.panels.start_text.value == s.start.label  # a place name
    # the map frame round-trips coordinates
    lat, lon = fr_app.frame.to_latlon(x, y)
    assert np.allclose([lat, lon], [fr_app.graph.lat_deg[k], fr_app.graph.lon_deg[k]], atol=1e-6)
    # a third click starts a new trip
    s.click_ray((x2, y2, 50.0), (0.0, 0.0, -1.0))
    assert s.start.node == k2 and s.goal is None


# ------------------------------------------------------------------ planning
def test_preset_plan_fills_compare_table(fr_app, server):
    s = new_session(fr_app, server)
    assert fr_app.preset_names == ("Paris → Toulouse",)
    s.apply_preset("Paris → Toulouse")
    assert s.start.label == "Paris" and s.goal.label == "Toulouse"
    assert s.panels.preset.value == "Paris → Toulouse"
    assert s.request_plan(blocking=True)
    base = [n for n in ("astar", "optimal", "dijkstra") if n in fr_app.planners]
    assert base, "the exact planners must be registered"
    for n in base:
        assert s.trips[n].feasible, s.trips[n].reason
        assert n in s.geoms
    table = s.panels.compare.content
    assert "| Metric |" in table and "Distance (km)" in table and "Planning (s)" in table
    for n in base:
        assert n in table.splitlines()[0]
    km = s.trips["astar"].metrics()["distance_km"]
    assert f"{km:,.0f}" in table
    # the timeline covers the longest trip; the chart has one series per route plus time and cursor
    assert s.panels.time.max == pytest.approx(max(g.total_h for g in s.geoms.values()), abs=0.01)
    # (+ time, the selected route's stops, the reserve and cap lines, and the cursor)
    assert len(s.panels.chart.data) == len(s.geoms) + 5
    # planner failures (e.g. a learned policy without checkpoint) are reported, not fatal
    for n, msg in s.errors.items():
        assert msg in table and n in " ".join(s.messages)


def test_wrong_region_preset_is_reported(fr_app, server):
    s = new_session(fr_app, server)
    s.apply_preset("SF → NY")
    assert s.start is None and "region 'us'" in s.messages[-1]
    with pytest.raises(ValueError, match="unknown preset"):
        s.apply_preset("Nowhere")


def test_plan_without_trip_is_rejected(toy_app, server):
    s = new_session(toy_app, server)
    assert not s.request_plan()
    assert "start and a goal" in s.messages[-1]


def _blocking_app(release: threading.Event, started: threading.Event, fail: bool = False) -> ExplorerApp:
    inner = toy_planner("slow")

    def slow(graph, a, b, vehicle, options):
        started.set()
        release.wait(10)
        if fail:
            raise RuntimeError("no charger reachable")
        return inner(graph, a, b, vehicle, options)

    planners = {"slow": PlannerInfo("slow", "blocks until released", slow),
                "astar": PlannerInfo("astar", "toy", toy_planner("astar"))}
    return ExplorerApp(grid_graph(n=8), LaeaProjection(46.5, 2.5), planners=planners)


def test_second_plan_while_running_is_rejected(server):
    release, started = threading.Event(), threading.Event()
    app = _blocking_app(release, started)
    s = new_session(app, server)
    s.set_trip(app.endpoint(0), app.endpoint(63))
    assert s.request_plan()
    assert started.wait(5) and s.planning
    assert s.panels.plan.disabled and s.panels.progress.visible
    assert not s.request_plan()
    assert "already running" in s.messages[-1]
    release.set()
    assert s.wait(10)
    assert not s.planning and set(s.trips) == {"slow", "astar"}
    assert not s.panels.plan.disabled and not s.panels.progress.visible
    # a second tab plans independently of the first
    other = new_session(app, server)
    other.set_trip(app.endpoint(5), app.endpoint(40))
    assert other.request_plan(blocking=True)
    assert other.trips["astar"].goal["node"] == 40 and s.trips["astar"].goal["node"] == 63


def test_trip_changed_while_planning_discards_results(server):
    release, started = threading.Event(), threading.Event()
    app = _blocking_app(release, started)
    s = new_session(app, server)
    s.set_trip(app.endpoint(0), app.endpoint(63))
    assert s.request_plan()
    assert started.wait(5)
    s.set_trip(app.endpoint(1), app.endpoint(62))
    release.set()
    assert s.wait(10)
    assert s.trips == {} and "discarded" in s.panels.status.content
    assert s.request_plan(blocking=True)
    assert s.trips["astar"].start["node"] == 1


def test_planner_failure_shows_message(server):
    release, started = threading.Event(), threading.Event()
    release.set()
    app = _blocking_app(release, started, fail=True)
    s = new_session(app, server)
    s.set_trip(app.endpoint(0), app.endpoint(63))
    assert s.request_plan(blocking=True)
    assert "slow" in s.errors and "no charger reachable" in s.errors["slow"]
    assert "no charger reachable" in s.panels.compare.content
    assert "Failed: slow" in s.panels.status.content
    assert "astar" in s.geoms  # the other planner still shows its route


def test_planners_run_concurrently_in_registry_order(server):
    """One Plan runs its planners in parallel threads (two planners wait for each other at a barrier: a serial
    loop would time out) and the results keep the registry order; ``plan_workers = 1`` is serial."""
    barrier = threading.Barrier(2, timeout=3)
    inner = toy_planner("astar")

    def meet(graph, a, b, vehicle, options):
        barrier.wait()
        return inner(graph, a, b, vehicle, options)

    planners = {n: PlannerInfo(n, "meets the other at a barrier", meet) for n in ("astar", "optimal")}
    app = ExplorerApp(grid_graph(n=8), LaeaProjection(46.5, 2.5), planners=planners)
    assert app.plan_workers >= 1
    app.plan_workers = 2
    s = new_session(app, server)
    s.set_trip(app.endpoint(0), app.endpoint(63))
    assert s.request_plan(blocking=True)
    assert list(s.trips) == ["optimal", "astar"] and not s.errors  # PLANNER_ORDER
    assert set(s.timings["planners_s"]) == {"astar", "optimal"}
    app.plan_workers = 1  # serial: the first planner waits at the barrier alone and fails with a message
    barrier.reset()
    s.set_trip(app.endpoint(0), app.endpoint(62))
    assert s.request_plan(blocking=True)
    assert "BrokenBarrierError" in s.errors.get("astar", "")


def test_planner_checkbox_limits_planners(toy_app, server):
    s = new_session(toy_app, server)
    s.set_trip(toy_app.endpoint(0), toy_app.endpoint(99))
    s.panels.enabled["optimal"].value = False
    assert s.request_plan(blocking=True)
    assert set(s.trips) == {"astar"}
    s.settings_changed()
    assert "re-plan" in s.panels.status.content


def test_main_planners_ticked_variants_not(fr_app, server):
    s = new_session(fr_app, server)
    assert {"astar", "optimal", "dijkstra"} <= set(fr_app.planners)
    for n in fr_app.planners:
        assert s.panels.enabled[n].value == (n in ("astar", "optimal", "dijkstra", "vega")), n


# ------------------------------------------------------------------ timeline
def test_slider_maps_to_trip_step(toy_app, server):
    s = new_session(toy_app, server)
    s.set_trip(toy_app.endpoint(int(toy_app.graph.charger_node[0])), toy_app.endpoint(99))
    s.panels.soc.value = 30.0  # start low on a charger: the toy planner charges first
    assert s.request_plan(blocking=True)
    s.select_route("astar")
    trip, geom = s.trips["astar"], s.geoms["astar"]
    assert any(st.action == "charge" for st in trip.steps), "the toy trip should charge once"
    t_end = np.cumsum([st.dt_h for st in trip.steps])
    for i in (0, 3, len(trip.steps) - 1):
        t_mid = t_end[i] - 0.5 * trip.steps[i].dt_h
        st = s.set_time(t_mid)
        assert st.step_index == i and st.steps_done == i
        prev = trip.initial_soc_pct if i == 0 else trip.steps[i - 1].soc_pct
        assert st.soc_pct == pytest.approx(0.5 * (prev + trip.steps[i].soc_pct))
        assert st.charging == (trip.steps[i].action == "charge")
    st = timeline_state(trip, geom, 0.0)
    assert st.step_index == 0 and st.soc_pct == trip.initial_soc_pct and st.distance_km == 0
    st = timeline_state(trip, geom, 1e9)
    assert st.arrived and st.steps_done == len(trip.steps) and st.soc_pct == pytest.approx(trip.steps[-1].soc_pct)
    assert st.distance_km == pytest.approx(trip.metrics()["distance_km"])
    # next stop: the first charging stop until it is over
    first = trip.charges()[0]
    st = s.set_time(0.0)
    assert st.next_stop["node"] == first["node"]
    assert "Next stop" in s.panels.readout.content and "SoC" in s.panels.readout.content
    before = s.panels.readout.content
    s.set_time(geom.total_h / 2)
    assert s.panels.readout.content != before


def test_chart_cursor_and_ribbon(toy_app, server):
    s = new_session(toy_app, server)
    s.set_trip(toy_app.endpoint(0), toy_app.endpoint(99))
    assert s.request_plan(blocking=True)
    data = chart_data(s.geoms, 1.0)
    x, cursor = data[0], data[-1]
    assert np.all(np.diff(x) >= 0)
    hit = np.flatnonzero(~np.isnan(cursor))
    assert x[hit].tolist() == [1.0, 1.0] and cursor[hit].tolist() == [0.0, 100.0]
    geom = s.geoms["astar"]
    mesh = soc_ribbon(geom, toy_app.frame.units_per_pct)
    k = geom.xy.shape[0]
    assert mesh.vertices.shape == (2 * k, 3) and mesh.faces.shape == (2 * (k - 1), 3)
    assert mesh.vertices[:k, 2].max() == 0.0
    assert np.allclose(mesh.vertices[k:, 2], np.maximum(geom.soc_pct, 0) * toy_app.frame.units_per_pct)


# ------------------------------------------------------------------ export
def test_export_formats(toy_app, server):
    s = new_session(toy_app, server)
    with pytest.raises(ValueError, match="plan a trip first"):
        s.export("GPX")
    s.set_trip(toy_app.endpoint(0), toy_app.endpoint(99))
    assert s.request_plan(blocking=True)
    name, data = s.export("GeoJSON")
    assert name.endswith(".geojson") and json.loads(data)["type"] == "FeatureCollection"
    name, data = s.export("GPX")
    assert name.endswith(".gpx") and b"<trkpt" in data
    s.select_route("optimal")
    name, data = s.export("JSON")
    assert "optimal" in name and json.loads(data)["planner"] == "optimal"
    s.download("GPX")
    assert s.last_download[0].endswith("optimal.gpx")
    with pytest.raises(ValueError, match="unknown export format"):
        s.export("kml")


def test_compare_markdown_lists_failures():
    md = compare_markdown({}, {"vega": "no checkpoint"})
    assert "**vega** failed: no checkpoint" in md
    assert CUSTOM_TRIP.startswith("Custom")


def test_map_frame_spans_region():
    proj = LaeaProjection(46.5, 2.5)
    g = grid_graph(n=5)
    f = MapFrame.fit(proj, g.lat_deg, g.lon_deg)
    p = f.to_scene(g.lat_deg, g.lon_deg)
    assert np.ptp(p[:, :2], axis=0).max() == pytest.approx(100.0)
    assert np.allclose(p[:, :2].min(axis=0), -np.ptp(p[:, :2], axis=0) / 2)
    geom = RouteGeometry.from_trip(toy_planner("x")(g, 0, 24, __import__(
        "vega_core.vehicles.load", fromlist=["load_vehicle"]).load_vehicle(), __import__(
        "vega_core.planners.trip", fromlist=["PlanOptions"]).PlanOptions.paper()), f)
    assert geom.t_h[0] == 0 and np.all(np.diff(geom.t_h) >= 0)


def test_serve_cli_registered():
    from vega_core.cli import build_parser

    args = build_parser().parse_args(["serve", "--region", "fr", "--port", "0"])
    assert args.region == "fr" and args.host == "127.0.0.1" and args.port == 0 and callable(args.func)


def test_vega_serve_starts_and_serves_http(mirror):
    """`vega serve --region fr --port 0` prints its URL and answers HTTP (then stops on SIGTERM/SIGINT)."""
    import os
    import re
    import signal
    import subprocess
    import sys
    import urllib.request
    from pathlib import Path

    repo = Path(__file__).resolve().parent.parent
    # started with SIGINT ignored, as a background job of a non-interactive shell is (CI): the server must
    # still stop on Ctrl+C (it used to sleep forever)
    proc = subprocess.Popen([sys.executable, "-m", "vega_core.cli", "serve", "--region", "fr", "--port", "0"],
                            cwd=repo, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("Open http"):
                break
        url = re.search(r"http://\S+", lines[-1]).group(0)
        assert "localhost" in url, "bound to localhost by default"
        assert any("network drawn with" in ln for ln in lines)
        with urllib.request.urlopen(url, timeout=20) as r:
            assert r.status == 200 and b"<html" in r.read(2000).lower()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(60)  # a cold start may still be warming up planners (numba compile, torch import)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    assert proc.returncode in (0, 130)


def test_screenshot_pixel_helpers():
    from vega_viz.browser import color_pixels, drawn_pixels, hue_pixels

    img = np.full((10, 10, 3), 20, np.uint8)
    img[:2] = (255, 159, 28)  # astar orange
    img[2:3] = (190, 150, 110)  # tone-mapped, desaturated: not counted as orange
    img[3:5] = (46, 196, 182)  # teal
    assert hue_pixels(img, (255, 159, 28)) == 20
    assert hue_pixels(img, (46, 196, 182)) == 20
    assert hue_pixels(img, (230, 170, 60)) == 20  # same hue, other shade
    assert color_pixels(img, (255, 159, 28), tol=5) == 20
    assert drawn_pixels(img) == 50


def test_paper_setting_box_switches_the_options(server):
    """The explorer plans with the realistic defaults; its 'Paper setting' box gives the paper's options."""
    from vega_core.planners.trip import PlanOptions

    seen = []
    base = toy_planner("astar", "length")

    def recording(graph, a, b, vp, options):
        seen.append(options)
        return base(graph, a, b, vp, options)

    app = ExplorerApp(grid_graph(n=10), LaeaProjection(46.5, 2.5),
                      planners={"astar": PlannerInfo("astar", "astar", recording)})
    s = new_session(app, server)
    s.set_trip(app.endpoint(0), app.endpoint(99))
    assert s.request_plan(blocking=True)
    # (a graph without elevations plans flat)
    assert seen[-1] == PlanOptions(initial_soc_pct=seen[-1].initial_soc_pct, terrain=False)
    s.panels.paper.value = True
    assert s.request_plan(blocking=True)
    assert seen[-1] == PlanOptions.paper(initial_soc_pct=seen[-1].initial_soc_pct, chargers=None)
