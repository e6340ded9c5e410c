"""Explorer callbacks with crafted client values: NaN, infinity and unknown choices are reported in the tab and
reverted; finite out-of-range numbers are clamped visibly (the box shows the clamped value and the user is
told, issue 13 defect 7); the tab's trip and its next plan stay intact.

A crafted client is emulated the way viser's server handles a ``GuiUpdateMessage`` (``_handle_gui_updates``):
the value is cast to the handle's type, stored, and the update callbacks run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vega_core.planners.registry import PlannerInfo
from vega_viz.app import ExplorerApp, ExplorerSession, check_number, check_vector

viser = pytest.importorskip("viser")
from viser._gui_handles import GuiEvent  # noqa: E402
from viz_standin import LaeaProjection, grid_graph, toy_planner  # noqa: E402

BAD_NUMBERS = (float("nan"), float("inf"), float("-inf"), 1e300, -5.0)


@pytest.fixture(scope="module")
def app():
    planners = {n: PlannerInfo(n, n, toy_planner(n, w)) for n, w in (("astar", "length"), ("optimal", "time"))}
    return ExplorerApp(grid_graph(n=10), LaeaProjection(46.5, 2.5), planners=planners, plan_workers=2)


def crafted_update(handle, value) -> None:
    """What viser does with a client's ``GuiUpdateMessage(uuid, {"value": value})``: cast, store, call back."""
    impl = handle._impl
    value = type(impl.value)(value)
    impl.value = value
    for cb in list(impl.update_cb):
        cb(GuiEvent(client=None, client_id=0, target=handle))


def planned_session(app, server) -> ExplorerSession:
    s = ExplorerSession(app, server.scene, server.gui)
    s.set_trip(app.endpoint(0), app.endpoint(99))
    assert s.request_plan(blocking=True)
    assert set(s.geoms) == {"astar", "optimal"}
    return s


def test_check_number_and_vector():
    assert check_number("42.5", 0, 100, "x") == 42.5
    for bad in (*BAD_NUMBERS, "abc", None, [1]):
        with pytest.raises(ValueError, match="x:"):
            check_number(bad, 0, 100, "x")
    assert check_vector([1, 2, 3], "ray").tolist() == [1.0, 2.0, 3.0]
    for bad in ([1, 2], [1, float("nan"), 3], [float("inf"), 0, 0], [1e12, 0, 0], "abc", None):
        with pytest.raises(ValueError, match="ray:"):
            check_vector(bad, "ray")


@pytest.mark.parametrize("bad", BAD_NUMBERS)
def test_bad_soc_slider_is_reverted_or_clamped_visibly(app, server, bad):
    s = planned_session(app, server)
    crafted_update(s.panels.soc, 60.0)  # a good value is taken
    assert s.panels.soc.value == 60.0 and "re-plan" in s.panels.status.content
    n_msgs = len(s.messages)
    crafted_update(s.panels.soc, bad)
    assert len(s.messages) > n_msgs and s.messages[-1].startswith("Initial SoC")
    # non-finite: reverted to the last good value; finite out of range: clamped, and the box shows it
    want = 60.0 if not math.isfinite(bad) else float(np.clip(bad, 5.0, 100.0))
    assert s.panels.soc.value == want and s.panels.good["soc"] == want
    if math.isfinite(bad):
        assert "set to" in s.messages[-1]
    assert set(s.geoms) == {"astar", "optimal"}, "shown routes untouched"
    if want < 10.0:  # below the default 10 % reserve: the plan is refused, saying so
        assert not s.request_plan(blocking=True) and "reserve" in s.messages[-1]
        crafted_update(s.panels.soc, 60.0)
        want = 60.0
    assert s.request_plan(blocking=True)
    assert s.trips["astar"].initial_soc_pct == want and not s.errors
    assert all(math.isfinite(t.metrics()["total_h"]) for t in s.trips.values())


def test_plan_ignores_bad_soc_not_yet_reverted(app, server):
    """Even if a bad value is read before its callback reverted it, the plan uses the last good value."""
    s = planned_session(app, server)
    s.panels.soc._impl.value = float("nan")  # stored, callbacks not yet run
    assert s.request_plan(blocking=True)
    assert s.trips["astar"].initial_soc_pct == 80.0 and not s.errors


@pytest.mark.parametrize("bad", (float("nan"), float("inf"), float("-inf"), 1e300, -1.0))
def test_bad_time_slider_is_reverted_or_clamped(app, server, bad):
    s = planned_session(app, server)
    crafted_update(s.panels.time, 0.5)
    good = s.state()
    assert good is not None and good.t_h == pytest.approx(0.5)
    crafted_update(s.panels.time, bad)
    assert s.messages[-1].startswith("Trip time")
    t_max = round(max(g.total_h for g in s.geoms.values()), 2)
    want = 0.5 if not math.isfinite(bad) else float(np.clip(bad, 0.0, t_max))
    assert s.panels.time.value == pytest.approx(want)
    st = s.state()
    assert st is not None and np.isfinite(st.soc_pct) and st.t_h == pytest.approx(min(want, s.geoms[s.selected].total_h))
    assert "nan" not in s.panels.readout.content.lower()
    assert s.request_plan(blocking=True) and set(s.geoms) == {"astar", "optimal"}
    assert s.panels.time.value == 0.0 and s.state().t_h == 0.0


def test_unknown_vehicle_and_preset_are_refused(app, server):
    s = planned_session(app, server)
    good = s.panels.vehicle.value
    crafted_update(s.panels.vehicle, "evil vehicle")
    assert "unknown vehicle" in s.messages[-1] and s.panels.vehicle.value == good
    crafted_update(s.panels.preset, "Nowhere → Atlantis")
    assert "unknown preset" in s.messages[-1]
    assert s.start.node == 0 and s.goal.node == 99
    assert s.request_plan(blocking=True)
    assert s.trips["astar"].vehicle["name"] == app.vehicles[good].name


@pytest.mark.parametrize("origin, direction", [
    ((float("nan"), 0.0, 10.0), (0.0, 0.0, -1.0)),
    ((0.0, 0.0, 10.0), (0.0, float("inf"), -1.0)),
    ((0.0, 0.0, 10.0), (0.0, 0.0, 0.0)),
    ((1e200, 0.0, 10.0), (0.0, 0.0, -1.0)),
    ((0.0, 0.0), (0.0, 0.0, -1.0)),
])
def test_bad_click_ray_is_ignored(app, server, origin, direction):
    s = planned_session(app, server)
    assert s.click_ray(origin, direction) is None
    assert s.messages[-1].startswith("Click ignored")
    assert s.start.node == 0 and s.goal.node == 99 and set(s.geoms) == {"astar", "optimal"}
    # a good click still works afterwards (with routes shown a click away from them only says what to do)
    x, y = app.node_xy[5]
    s.new_trip()
    assert s.click_ray((x, y, 30.0), (0.0, 0.0, -1.0)) == 5


def test_real_app_nan_soc_then_plan(mirror, server):
    """On the real fr graph and planners: a NaN slider value does not reach PlanOptions."""
    from vega_core.graph import load_region, region_projection

    fr = ExplorerApp(load_region("fr"), region_projection("fr"),
                     planners={k: v for k, v in __import__("vega_core.planners.registry", fromlist=["x"])
                               .available_planners().items() if k == "astar"})
    s = ExplorerSession(fr, server.scene, server.gui)
    s.apply_preset("Paris → Toulouse")
    crafted_update(s.panels.soc, float("nan"))
    assert s.panels.soc.value == 80.0
    assert s.request_plan(blocking=True)
    t = s.trips["astar"]
    assert t.feasible and t.initial_soc_pct == 80.0 and math.isfinite(t.metrics()["total_h"])


def test_unknown_route_and_export_format_are_harmless(app, server):
    s = planned_session(app, server)
    crafted_update(s.panels.route, "no such route")
    assert s.selected == next(iter(s.geoms)) and set(s.geoms) == {"astar", "optimal"}
    crafted_update(s.panels.export_format, "exe")
    crafted_update(s.panels.export, True)  # the button: click with the crafted format
    assert "unknown export format" in s.messages[-1] and s.last_download is None
    crafted_update(s.panels.soc, "nan")  # a string the cast turns into NaN
    assert s.panels.soc.value == 80.0
    assert s.request_plan(blocking=True) and s.trips["astar"].initial_soc_pct == 80.0


def test_scene_click_with_bad_ray_from_server_callback(app, server):
    """The scene click callback (``attach``) passes the client's ray through the same checks."""
    s = planned_session(app, server)
    assert s.click_ray(None, None) is None and s.messages[-1].startswith("Click ignored")
    assert s.click_ray(("a", "b", "c"), (0, 0, -1)) is None
    assert s.start.node == 0 and s.goal.node == 99


def test_crafted_slider_max_does_not_widen_the_time_range(app, server):
    """viser stores any property a client sends (``max`` too); the time range comes from the routes."""
    s = planned_session(app, server)
    s.panels.time._impl.max = 1e300
    crafted_update(s.panels.time, 1e200)
    t_max = round(max(g.total_h for g in s.geoms.values()), 2)
    assert s.messages[-1].startswith("Trip time") and s.panels.time.value == pytest.approx(t_max)


def test_vehicle_library_is_a_searchable_choice(mirror, server):
    """The explorer offers the shipped presets and the vehicle library; the search box narrows the list."""
    from vega_viz.app import default_vehicles

    vehicles = default_vehicles()
    assert len(vehicles) > 100 and next(iter(vehicles)).startswith("Tesla Model 3 LR")
    planners = {"astar": PlannerInfo("astar", "astar", toy_planner("astar", "length"))}
    app = ExplorerApp(grid_graph(n=8), LaeaProjection(46.5, 2.5), vehicles=vehicles, planners=planners,
                      plan_workers=1)
    s = ExplorerSession(app, server.scene, server.gui)
    labels = s.on_vehicle_search("ioniq 5")
    assert labels and all("ioniq 5" in k.lower() for k in labels)
    assert s.panels.vehicle.value in labels and s.panels.good["vehicle"] in labels
    assert s.on_vehicle_search("warp drive 9000") == labels  # no match: the list is kept, and the user told
    assert len(s.on_vehicle_search("")) == len(vehicles)


def test_vega_serve_offers_the_vehicle_library(mirror, graph_fr):
    """``vega serve`` (``build_app``) offers the library, not only the two shipped presets (a user found the
    search empty under ``vega serve`` while the app class alone had the library)."""
    from vega_viz.cli import build_app

    app = build_app("fr")
    assert len(app.vehicles) > 100
    assert sum("ioniq 5" in k.lower() for k in app.vehicles) >= 1


def test_timeline_starts_over_when_routes_are_cleared(app, server):
    """A new trip clears the routes: the timeline has no stale maximum or position (issue 13, defect 8)."""
    s = planned_session(app, server)
    crafted_update(s.panels.time, 0.5)
    assert s.panels.time.max > 0.5
    s.set_trip(app.endpoint(5), None)  # a new start: the old routes are gone
    assert not s.geoms and s.panels.time.value == 0.0 and s.panels.time.max == 1.0 and s.panels.time.disabled
    assert s.panels.good["time"] == 0.0
    assert "No route" in s.panels.readout.content


def test_click_far_from_roads_and_goal_on_start_are_refused(app, server):
    """A click in empty space is not snapped to a far road, and the goal cannot be the start (issue 13,
    defects 2 and 3): both are said, and the trip being picked is kept."""
    from vega_viz.app import MAX_CLICK_KM

    s = ExplorerSession(app, server.scene, server.gui)
    x, y = app.node_xy[5]
    assert s.click_ray((x, y, 30.0), (0.0, 0.0, -1.0)) == 5 and s.start.node == 5 and s.goal is None
    assert s.click_ray((x + 0.001, y, 30.0), (0.0, 0.0, -1.0)) is None  # the start again: refused
    assert "start" in s.messages[-1] and s.start.node == 5 and s.goal is None
    far = (MAX_CLICK_KM * 4.0) / app.frame.km_per_unit  # scene units, well outside the grid
    xs, ys = app.node_xy[:, 0], app.node_xy[:, 1]
    assert s.click_ray((float(xs.max()) + far, float(ys.max()) + far, 30.0), (0.0, 0.0, -1.0)) is None
    assert s.messages[-1].startswith("Click ignored") and "km" in s.messages[-1]
    assert s.start.node == 5 and s.goal is None
    x9, y9 = app.node_xy[9]
    assert s.click_ray((x9, y9, 30.0), (0.0, 0.0, -1.0)) == 9 and s.goal.node == 9


def test_settings_carry_payload_battery_health_and_speed_factor():
    """Issue 27: the explorer's Settings give the payload, the battery health and the speed factor to the plan
    (the same PlanOptions fields as the CLI), clamped to the ranges the options accept."""
    from vega_viz.settings import KNOBS, clamp, plan_options

    by = {k.key: k for k in KNOBS}
    assert {"payload_kg", "battery_health_pct", "speed_factor"} <= set(by)
    o = plan_options({"payload_kg": 250.0, "battery_health_pct": 90.0, "speed_factor": 0.9})
    assert (o.payload_kg, o.battery_health_pct, o.speed_factor) == (250.0, 90.0, 0.9)
    assert clamp(by["payload_kg"], 5000)[0] == by["payload_kg"].hi == 2000.0
    assert clamp(by["battery_health_pct"], 20)[0] == 50.0 and clamp(by["speed_factor"], 3)[0] == 1.5
    assert plan_options({}).payload_kg == 0.0 and plan_options({}, paper=True).speed_factor == 1.0
