"""The explorer's process-wide plan queue, its memory bounds, the access token and the --host warning.

Uses the synthetic grid and toy planners (tests/viz_standin) with planners that block until released, so the
queue's state can be inspected while jobs wait.
"""

from __future__ import annotations

import threading
import time
from contextlib import nullcontext

import pytest

from vega_core.planners.registry import PlannerInfo
from vega_viz.app import ExplorerApp, ExplorerSession, TokenGate
from vega_viz.plan_queue import PlanQueue, QueueRefused, rss_mb

viser = pytest.importorskip("viser")
from viz_standin import LaeaProjection, grid_graph, toy_planner, ws_tab  # noqa: E402


def until(cond, timeout=10.0) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.01)
    return cond()


class Gauge:
    """Counts planner calls running at once (the peak is what bounds the search workspaces in memory)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.now = self.peak = self.calls = 0
        self.release = threading.Event()

    def planner(self, name: str):
        inner = toy_planner(name)

        def plan(graph, a, b, vehicle, options):
            with self.lock:
                self.now += 1
                self.calls += 1
                self.peak = max(self.peak, self.now)
            try:
                self.release.wait(10)
                return inner(graph, a, b, vehicle, options)
            finally:
                with self.lock:
                    self.now -= 1

        return plan


def gauge_app(gauge: Gauge, workers: int, max_queued: int | None = None, **kw) -> ExplorerApp:
    planners = {n: PlannerInfo(n, "blocks until released", gauge.planner(n)) for n in ("astar", "optimal", "dijkstra")}
    return ExplorerApp(grid_graph(n=8), LaeaProjection(46.5, 2.5), planners=planners, plan_workers=workers,
                       max_queued=max_queued, **kw)


def session(app, server, goal=63) -> ExplorerSession:
    s = ExplorerSession(app, server.scene, server.gui)
    s.set_trip(app.endpoint(0), app.endpoint(goal))
    return s


# ------------------------------------------------------------------ the queue itself
def test_plan_queue_bounds_replaces_and_reports_positions():
    release = threading.Event()
    ran: list[str] = []
    pos: dict[str, list] = {}
    q = PlanQueue(1, max_pending=2)
    assert q.workers == 1 and q.max_pending == 2 and PlanQueue(3).max_pending == 12

    def job(name):
        def run():
            release.wait(10)
            ran.append(name)
        return run

    def on_pos(name):
        return lambda k, n: pos.setdefault(name, []).append((k, n))

    q.submit("a", job("a"))
    assert until(lambda: q.is_running("a"))
    assert q.submit("b", job("b"), on_pos("b")) == (1, 1)
    assert q.submit("c", job("c"), on_pos("c")) == (2, 2)
    with pytest.raises(QueueRefused, match="busy: 2 plans are waiting"):
        q.submit("d", job("d"))
    cancelled = []
    assert q.submit("b", job("b2"), on_pos("b")) == (1, 2)  # replaces b in place, no new slot
    assert q.cancel("c") and not q.cancel("c") and q.position("c") is None
    assert pos["c"][-1] == (2, 2) and pos["b"][-1] == (1, 1)
    q.submit("e", job("e"), on_cancel=lambda: cancelled.append("e"))
    q.submit("e", job("e2"))
    assert cancelled == ["e"], "a replaced job is told"
    release.set()
    assert until(lambda: q.stats["done"] == 3)
    assert ran == ["a", "b2", "e2"]
    assert q.stats["refused_full"] == 1 and q.stats["replaced"] == 2 and q.stats["max_running"] == 1
    q.close()
    with pytest.raises(QueueRefused):
        q.submit("z", job("z"))
    with pytest.raises(ValueError, match=">= 1"):
        PlanQueue(0)


def test_plan_queue_memory_bound():
    assert rss_mb() > 10
    q = PlanQueue(1, max_rss_mb=1.0)
    with pytest.raises(QueueRefused, match="memory bound"):
        q.submit("a", lambda: None)
    assert q.stats["refused_memory"] == 1
    with pytest.raises(ValueError, match="max-rss-mb"):
        PlanQueue(1, max_rss_mb=float("nan"))


# ------------------------------------------------------------------ sessions sharing one queue
def test_tabs_share_one_bounded_queue_with_position_feedback(server):
    g = Gauge()
    app = gauge_app(g, workers=1, max_queued=2)
    s1, s2, s3, s4 = (session(app, server, goal) for goal in (63, 62, 61, 60))
    assert s1.request_plan()
    assert until(lambda: g.now == 1)
    assert s2.request_plan() and s3.request_plan()
    assert s2.queued and s3.queued and s2.planning
    assert "queued" in s2.panels.status.content.lower() and "position 1 of 2" in s2.panels.status.content
    assert "position 2 of 2" in s3.panels.status.content
    assert not s2.panels.plan.disabled, "Plan stays enabled while queued (pressing it again replaces the job)"
    # the queue is full: the fourth tab is refused with a visible message
    assert not s4.request_plan()
    assert "busy" in s4.messages[-1] and "Not queued" in s4.panels.status.content and not s4.planning
    # a second request from a queued tab replaces its job and keeps its place
    s2.panels.soc.value = 55.0
    assert s2.request_plan() and app.queue.position(s2) == (1, 2)
    # a tab changing its trip gives its place back: the next one moves up and is told
    s2.set_trip(app.endpoint(0), app.endpoint(9))
    assert not s2.planning and "Queued plan cancelled" not in s3.panels.status.content
    assert "position 1 of 1" in s3.panels.status.content
    assert s3.queue_positions[-1] == (1, 1) and (2, 2) in s3.queue_positions
    assert s2.request_plan()  # back in the queue, behind s3
    assert app.queue.position(s2) == (2, 2)
    g.release.set()
    for s in (s1, s2, s3):
        assert s.wait(10)
    assert s1.trips["astar"].goal["node"] == 63 and s3.trips["astar"].goal["node"] == 61
    assert s2.trips["astar"].goal["node"] == 9 and s2.trips["astar"].initial_soc_pct == 55.0
    assert g.peak == 1, "one worker: one search at a time, whatever the number of tabs"
    assert s3.timings["queued_s"] > 0 and s3.timings["request_to_routes_s"] >= s3.timings["queued_s"]
    assert app.queue.stats["refused_full"] == 1


def test_concurrent_searches_bounded_by_workers_not_tabs(server):
    """Twelve tabs with three planners each: never more than ``plan_workers`` searches at once (the search
    workspaces are per running search, so memory does not grow with the number of tabs)."""
    g = Gauge()
    app = gauge_app(g, workers=2, max_queued=12)
    tabs = [session(app, server, 63 - k) for k in range(12)]
    assert all(s.request_plan() for s in tabs)
    assert until(lambda: g.now == 2)
    time.sleep(0.2)
    assert g.now == 2 and app.queue.n_pending == 10 and app.queue.n_running == 2
    g.release.set()
    assert all(s.wait(20) for s in tabs)
    assert g.peak == 2 and g.calls == 36
    assert all(set(s.trips) == {"astar", "optimal", "dijkstra"} and not s.errors for s in tabs)
    # one tab alone still gets its planners in parallel (up to plan_workers)
    g2 = Gauge()
    app2 = gauge_app(g2, workers=3)
    s = session(app2, server)
    assert s.request_plan()
    assert until(lambda: g2.now == 3)
    g2.release.set()
    assert s.wait(10) and g2.peak == 3


def test_sessions_on_one_scene_share_its_lock(server):
    """Scene updates are serialized per scene, not per session: twelve sessions on one scene (the test above)
    removed the same node twice now and then (viser: 'Attempted to remove already removed node')."""
    g = Gauge()
    app = gauge_app(g, workers=1)
    s1, s2 = session(app, server), session(app, server, 62)
    assert s1._scene_lock is s2._scene_lock
    other = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        assert ExplorerSession(app, other.scene, other.gui)._scene_lock is not s1._scene_lock
    finally:
        other.stop()


def test_memory_bound_refuses_new_plans(server):
    g = Gauge()
    g.release.set()
    app = gauge_app(g, workers=1, max_rss_mb=1.0)
    s = session(app, server)
    assert not s.request_plan()
    assert "memory bound" in s.messages[-1] and "Not queued" in s.panels.status.content
    app.queue.configure(1, None, 1e9)
    assert s.request_plan(blocking=True) and set(s.trips) == {"astar", "optimal", "dijkstra"}


def test_closed_tab_leaves_the_queue(server):
    g = Gauge()
    app = gauge_app(g, workers=1)
    s1, s2 = session(app, server), session(app, server, 62)
    app.sessions.update({101: s1, 102: s2})
    assert s1.request_plan() and until(lambda: g.now == 1)
    assert s2.request_plan() and app.queue.n_pending == 1
    app.close_session(102)
    assert app.queue.n_pending == 0 and s2.closed and 102 not in app.sessions
    g.release.set()
    assert s1.wait(10) and s2.wait(1) and s2.trips == {}


# ------------------------------------------------------------------ access token
class FakeClient:
    """Enough of a viser ClientHandle for the connect path: its own gui/scene (here the server's)."""

    def __init__(self, server, client_id: int) -> None:
        self.client_id, self.gui, self.scene = client_id, server.gui, server.scene
        self.notes: list[str] = []

    def add_notification(self, title, body, **_kw):
        self.notes.append(f"{title}: {body}")

    def atomic(self):
        return nullcontext()


def test_token_gate(server, monkeypatch):
    monkeypatch.setattr(TokenGate, "WRONG_DELAY_S", 0.0)
    toy = {"astar": PlannerInfo("astar", "toy", toy_planner("astar"))}
    app = ExplorerApp(grid_graph(n=8), LaeaProjection(46.5, 2.5), planners=toy, token="s3cret-token")
    with pytest.raises(ValueError, match="token is empty"):
        ExplorerApp(grid_graph(n=4), LaeaProjection(46.5, 2.5), planners=toy, token="  ")
    client = FakeClient(server, 7)
    gate = TokenGate(app, client.gui, client, on_unlock=lambda: app.open_session(client))
    app.gates[7] = gate
    assert 7 not in app.sessions, "no session (no panels, no planning) before the token"
    assert not gate.try_token("wrong") and not gate.try_token(None)
    assert "wrong token (3 tries left)" in client.notes[-1] and 7 not in app.sessions
    assert gate.try_token(" s3cret-token ")
    assert gate.unlocked and 7 in app.sessions and 7 not in app.gates
    s = app.sessions[7]
    s.set_trip(app.endpoint(0), app.endpoint(63))
    assert s.request_plan(blocking=True) and s.trips["astar"].feasible
    # too many wrong tries close the gate for that tab
    other = FakeClient(server, 8)
    gate2 = TokenGate(app, other.gui, other, on_unlock=lambda: app.open_session(other))
    for _ in range(TokenGate.MAX_TRIES):
        assert not gate2.try_token("guess")
    assert not gate2.try_token("s3cret-token") and "too many" in other.notes[-1] and 8 not in app.sessions


# ------------------------------------------------------------------ CLI: --host warning, --token, queue options
def test_host_warning_and_loopback():
    from vega_viz.cli import host_warning, is_loopback

    for h in ("127.0.0.1", "localhost", "::1", "127.0.1.1"):
        assert is_loopback(h) and host_warning(h, None) is None
    for h in ("0.0.0.0", "::", "192.168.1.5", "myhost.example"):
        assert not is_loopback(h)
        assert "warning" in host_warning(h, None) and "--token" in host_warning(h, None)
    assert "access token is required" in host_warning("0.0.0.0", "tok")


@pytest.mark.parametrize("host, token_env, warned", [("0.0.0.0", None, True), ("127.0.0.1", None, False),
                                                     ("0.0.0.0", "envtok", True)])
def test_serve_prints_host_warning_and_passes_options(monkeypatch, capsys, host, token_env, warned):
    import vega_viz.cli as cli
    from vega_core.cli import build_parser

    seen = {}

    class FakeServer:
        def get_port(self):
            return 1234

        def stop(self):
            seen["stopped"] = True

    def fake_build_app(region, vehicles, max_segments, **kw):
        seen.update(kw)
        app = ExplorerApp(grid_graph(n=4), LaeaProjection(46.5, 2.5),
                          planners={"astar": PlannerInfo("astar", "toy", toy_planner("astar"))},
                          plan_workers=kw["plan_workers"], max_queued=kw["max_queued"],
                          max_rss_mb=kw["max_rss_mb"], token=kw["token"])
        app.serve = lambda h, p, verbose=True: seen.setdefault("host", h) and FakeServer()
        return app

    def interrupt(_s):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "build_app", fake_build_app)
    monkeypatch.setattr(cli.time, "sleep", interrupt)
    if token_env:
        monkeypatch.setenv("VEGA_TOKEN", token_env)
    else:
        monkeypatch.delenv("VEGA_TOKEN", raising=False)
    args = build_parser().parse_args(["serve", "--host", host, "--port", "0", "--plan-workers", "3",
                                      "--max-queued", "5", "--max-rss-mb", "1500"])
    assert args.func(args) == 0
    out, err = capsys.readouterr()
    assert ("warning: vega serve binds every interface" in err) == warned
    assert seen["stopped"] and seen["plan_workers"] == 3 and seen["max_queued"] == 5
    assert seen["max_rss_mb"] == 1500.0 and seen["token"] == token_env
    assert "Plan queue: 3 worker(s), up to 5 waiting, refusing new plans above 1,500 MB RSS" in out
    assert ("access token required" in out) == bool(token_env)
    with pytest.raises(SystemExit):
        build_parser().parse_args(["serve", "--plan-workers", "0"])
    with pytest.raises(SystemExit):
        build_parser().parse_args(["serve", "--max-rss-mb", "nan"])


def test_token_over_a_real_websocket():
    """Through viser on 127.0.0.1: the token in the websocket URL opens the panels at once; without it (or
    with a wrong one) the tab gets only the token gate."""
    toy = {"astar": PlannerInfo("astar", "toy", toy_planner("astar"))}
    app = ExplorerApp(grid_graph(n=6), LaeaProjection(46.5, 2.5), planners=toy, token="tok-123")
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        app.attach(srv)
        port = srv.get_port()
        tabs = []
        try:
            tabs.append(ws_tab(port, "/?token=tok-123"))
            assert until(lambda: len(app.sessions) == 1), "the right token opens a session"
            tabs.append(ws_tab(port, "/?token=nope"))
            tabs.append(ws_tab(port, "/"))
            assert until(lambda: len(app.gates) == 2)
            assert len(app.sessions) == 1
            gated = next(iter(app.gates.values()))
            gated.WRONG_DELAY_S = 0.0
            assert gated.try_token("tok-123") and until(lambda: len(app.sessions) == 2)
        finally:
            for ws in tabs:
                ws.close()
        assert until(lambda: not app.sessions and not app.gates), "closed tabs are forgotten"
    finally:
        srv.stop()
