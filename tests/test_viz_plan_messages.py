"""What a Plan sends to the tab: the charts once per plan (none when nothing changed), the route panel opened
while the planners run, and the framing that expects the narrower canvas until the tab reports it."""

from __future__ import annotations

import threading
from types import SimpleNamespace

import numpy as np
import pytest

from vega_core.planners.registry import PlannerInfo
from vega_viz.app import ExplorerApp, ExplorerSession
from vega_viz.panels import ROUTE_PANEL_WIDTH_PX, same_series

viser = pytest.importorskip("viser")
from viz_standin import LaeaProjection, grid_graph, toy_planner  # noqa: E402


def toy_app(**planners) -> ExplorerApp:
    planners = planners or {n: PlannerInfo(n, n, toy_planner(n, w)) for n, w in (("astar", "length"),
                                                                                 ("optimal", "time"))}
    return ExplorerApp(grid_graph(n=10), LaeaProjection(46.5, 2.5), planners=planners, plan_workers=2)


def chart_updates(s: ExplorerSession) -> list[tuple[str, str]]:
    """Record the (chart, prop) updates the session's two charts queue from now on."""
    sent: list[tuple[str, str]] = []
    for label, h in (("soc", s.panels.chart), ("elev", s.panels.elev_chart)):
        orig = h._queue_update

        def rec(name, value, orig=orig, label=label):
            sent.append((label, name))
            return orig(name, value)

        h._queue_update = rec
    return sent


def test_a_plan_sends_the_chart_data_once_and_an_unchanged_one_not_again(server):
    app = toy_app()
    s = ExplorerSession(app, server.scene, server.gui)
    s.set_trip(app.endpoint(0), app.endpoint(99))
    sent = chart_updates(s)
    assert s.request_plan(blocking=True) and s.geoms
    assert sent.count(("soc", "data")) == 1, sent  # (the route dropdown's callback no longer sends it again)
    assert len(s.panels.chart.data) == len(s.geoms) + 5
    # the same trip planned again: the same routes, the same chart: nothing of it is sent again
    sent.clear()
    assert s.request_plan(blocking=True)
    assert ("soc", "data") not in sent and ("elev", "data") not in sent, sent
    # the timeline moving sends the chart (its cursor moved)
    s.panels.time.value = round(0.5 * s.panels.time.max, 2)  # (its callback moves the timeline)
    assert sent.count(("soc", "data")) == 1


def test_same_series_compares_chart_data():
    a = (np.arange(3.0), np.array([1.0, np.nan, 2.0]))
    assert same_series(a, (np.arange(3.0), np.array([1.0, np.nan, 2.0])))
    assert not same_series(a, (np.arange(3.0), np.array([1.0, 0.0, 2.0])))
    assert not same_series(a, (np.arange(4.0), np.array([1.0, np.nan, 2.0, 3.0])))
    assert not same_series(a, a[:1])


def test_the_route_panel_opens_while_the_planners_run(server):
    started, release = threading.Event(), threading.Event()
    inner = toy_planner("slow", "length")

    def slow(*a, **k):
        started.set()
        release.wait(10)
        return inner(*a, **k)

    app = toy_app(slow=PlannerInfo("slow", "slow", slow))
    s = ExplorerSession(app, server.scene, server.gui)
    s.set_trip(app.endpoint(0), app.endpoint(99))
    assert not s.panels.route_panel.visible
    assert s.request_plan() and started.wait(5)
    assert s.panels.route_panel.visible  # (the tab resizes its map now, not after the routes arrived)
    release.set()
    assert s.wait(10) and s.geoms and s.panels.route_panel.visible


def test_framing_expects_the_narrow_canvas_until_the_tab_reports_it(server):
    app = toy_app()
    s = ExplorerSession(app, server.scene, server.gui)
    cam = SimpleNamespace(fov=1.0, aspect=1400 / 860, image_width=1400, image_height=860,
                          position=(0.0, -1.4, 70.0), look_at=(0.0, 0.0, 0.0))
    s.client = SimpleNamespace(camera=cam)
    s.panels.show_route_panel(True, s)  # opened: the tab has not reported its narrower canvas yet
    assert s.panels.wide_canvas_w == 1400
    assert s._camera_fov()[1] == pytest.approx((1400 - ROUTE_PANEL_WIDTH_PX) / 860)
    cam.image_width, cam.aspect = 1400 - ROUTE_PANEL_WIDTH_PX, (1400 - ROUTE_PANEL_WIDTH_PX) / 860  # reported
    assert s._camera_fov()[1] == pytest.approx((1400 - ROUTE_PANEL_WIDTH_PX) / 860)
    s.panels.show_route_panel(False, s)
    assert s.panels.wide_canvas_w is None and not s.panels.route_panel.visible
