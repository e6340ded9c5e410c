"""The explorer's control panel: trip, plan, timeline (SoC chart), compare table and export.

:func:`build_panels` creates the GUI elements in a viser ``GuiApi`` (one tab's ``client.gui``) and wires them
to an :class:`~vega_viz.app.ExplorerSession`; the session pushes results back through the
:class:`Panels` methods. Nothing here plans or draws the 3D scene.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from vega_core.planners.trip import Trip
    from vega_viz.app import ExplorerSession, TimelineState
    from vega_viz.scene import RouteGeometry

CUSTOM_TRIP = "Custom (click the map)"
EXPORT_FORMATS = ("GeoJSON", "GPX", "JSON")
CHART_POINTS = 400  #: samples of the SoC chart's time axis
SOC_RANGE = (5.0, 100.0)  #: the initial-SoC slider's range, % (client values outside it are refused)

#: compare-table rows: (metric key, label, format)
METRIC_ROWS = (
    ("distance_km", "Distance (km)", "{:,.0f}"),
    ("driving_h", "Driving (h)", "{:.2f}"),
    ("charging_h", "Charging (h)", "{:.2f}"),
    ("total_h", "Total (h)", "{:.2f}"),
    ("charging_stops", "Stops", "{:d}"),
    ("avg_dwell_min", "Avg dwell (min)", "{:.1f}"),
    ("energy_kwh", "Energy (kWh)", "{:.1f}"),
    ("intensity_wh_per_km", "Intensity (Wh/km)", "{:.1f}"),
    ("min_soc_pct", "Min SoC (%)", "{:.1f}"),
    ("planning_s", "Planning (s)", "{:.2f}"),
)


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def compare_markdown(trips: dict[str, Trip], errors: dict[str, str]) -> str:
    """Markdown table of the paper's metrics, one column per planner (failures listed below)."""
    names = [n for n, t in trips.items() if t.feasible]
    lines = []
    if names:
        metrics = {n: trips[n].metrics() for n in names}
        lines.append("| Metric | " + " | ".join(names) + " |")
        lines.append("|---|" + "---:|" * len(names))
        for key, label, fmt in METRIC_ROWS:
            cells = []
            for n in names:
                v = metrics[n][key]
                cells.append(fmt.format(int(v)) if fmt == "{:d}" else fmt.format(float(v)))
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for n, t in trips.items():
        if not t.feasible:
            lines.append(f"\n**{n}**: infeasible: {t.reason or 'no route'}")
    for n, msg in errors.items():
        lines.append(f"\n**{n}** failed: {msg}")
    return "\n".join(lines) if lines else "_Plan a trip to compare planners._"


def readout_markdown(planner: str, state: TimelineState | None) -> str:
    """Current SoC, elapsed time, distance and next stop of the selected route."""
    if state is None:
        return "_No route yet._"
    hh = int(state.elapsed_h)
    mm = int(round((state.elapsed_h - hh) * 60.0))
    if mm == 60:
        hh, mm = hh + 1, 0
    doing = "charging" if state.charging else ("arrived" if state.arrived else "driving")
    nxt = "none (arrival next)"
    if state.next_stop is not None:
        s = state.next_stop
        nxt = (f"{s['name'] or 'charger'} at {s['km']:,.0f} km "
               f"({s['soc_in_pct']:.0f}% → {s['soc_out_pct']:.0f}%, {s['dwell_min']:.0f} min)")
    return (f"**{planner}** · {doing}  \n"
            f"SoC **{state.soc_pct:.1f} %** · elapsed **{hh}h{mm:02d}** · **{state.distance_km:,.0f} km**  \n"
            f"Next stop: {nxt}")


def chart_data(geoms: dict[str, RouteGeometry], t_cursor_h: float, n: int = CHART_POINTS,
               quantity: str = "soc_pct", cursor_range: tuple[float, float] = (0.0, 100.0)):
    """uPlot data: a time grid (h), each planner's ``quantity`` on it (``"soc_pct"``, %, or ``"elev_m"``, m;
    NaN after arrival), and a cursor line.

    Returns
    -------
    tuple of (M,) float64 arrays: time, one series per planner, then the cursor (``cursor_range`` at the
    cursor time, NaN elsewhere).
    """
    t_max = max([g.total_h for g in geoms.values()] + [1e-6])
    grid = np.linspace(0.0, t_max, n)
    c = float(np.clip(t_cursor_h, 0.0, t_max))
    pos = int(np.searchsorted(grid, c))
    x = np.concatenate([grid[:pos], [c, c], grid[pos:]])
    series = []
    for g in geoms.values():
        v = getattr(g, quantity)
        y = np.interp(x, g.t_h, v) if v is not None and np.isfinite(v).all() else np.full(x.shape, np.nan)
        y[x > g.total_h + 1e-9] = np.nan
        series.append(y)
    cursor = np.full(x.shape, np.nan)
    cursor[pos], cursor[pos + 1] = cursor_range
    return (x, *series, cursor)


def elevation_range_m(geoms: dict[str, RouteGeometry]) -> tuple[float, float] | None:
    """(low, high) elevation over the routes, m, padded for the chart; None when no route has terrain."""
    z = [g.elev_m for g in geoms.values() if g.elev_m is not None and np.isfinite(g.elev_m).all()]
    if not z:
        return None
    lo, hi = float(min(a.min() for a in z)), float(max(a.max() for a in z))
    pad = max(50.0, 0.05 * (hi - lo))
    return max(0.0, lo - pad) if lo >= 0 else lo - pad, hi + pad


@dataclass
class Panels:
    """Handles of one tab's GUI elements."""

    gui: Any
    preset: Any
    start_text: Any
    goal_text: Any
    soc: Any
    vehicle: Any
    plan: Any
    progress: Any
    status: Any
    enabled: dict[str, Any]
    route: Any
    time: Any
    readout: Any
    chart: Any
    chart_names: tuple[str, ...]
    compare: Any
    export_format: Any
    export: Any
    #: last accepted client values (a bad value from a client is reverted to these)
    good: dict[str, Any] = field(default_factory=dict)
    elev_chart: Any = None  # the elevation profile under the SoC chart (always set by build_panels)
    #: "Paper setting" checkbox (None in stand-ins without it)
    paper: Any = None

    def planner_enabled(self, name: str) -> bool:
        box = self.enabled.get(name)
        return bool(box.value) if box is not None else False

    def time_h(self) -> float:
        """The timeline slider's value, h (the last accepted one when the client sent a bad value)."""
        try:
            v = float(self.time.value)
        except (TypeError, ValueError):
            v = float("nan")
        return v if np.isfinite(v) else float(self.good.get("time", 0.0))

    def set_status(self, text: str) -> None:
        self.status.content = text

    def set_planning(self, running: bool, frac: float = 0.0, text: str = "") -> None:
        self.plan.disabled = running
        self.progress.visible = running
        self.progress.value = float(np.clip(100.0 * frac, 0.0, 100.0))
        if text:
            self.set_status(text)

    def set_queued(self, text: str) -> None:
        """Waiting in the plan queue: Plan stays enabled (pressing it again replaces the queued request)."""
        self.plan.disabled = False
        self.progress.visible = True
        self.progress.value = 0.0
        self.set_status(text)

    def show_results(self, session: ExplorerSession) -> None:
        """Refresh route choice, timeline range, chart and compare table after a plan."""
        names = list(session.geoms)
        self.compare.content = compare_markdown(session.trips, session.errors)
        if names:
            self.route.options = tuple(names)
            if self.route.value not in names:
                self.route.value = names[0]
            t_max = max(g.total_h for g in session.geoms.values())
            self.time.max = max(round(t_max, 2), 0.01)
            self.time.disabled = False
            self.export.disabled = False
        else:  # no route: the timeline starts over (no stale maximum or position from the last routes)
            self.route.options = ("(no route)",)
            self.route.value = "(no route)"
            self.good["time"] = 0.0
            self.time.value = 0.0
            self.time.max = 1.0
            self.time.disabled = True
            self.export.disabled = True
        self.set_chart(session)

    def set_chart(self, session: ExplorerSession) -> None:
        from vega_viz.scene import planner_color

        names = tuple(session.geoms)
        if not names:
            self.chart.visible = False
            self.elev_chart.visible = False
            return
        data = chart_data(session.geoms, float(self.time.value))
        rng = elevation_range_m(session.geoms)
        if names != self.chart_names:
            series = [{"label": "time (h)"}]
            for i, n in enumerate(names):
                series.append({"label": n, "stroke": _hex(planner_color(n, i)), "width": 2})
            series.append({"label": "now", "stroke": "#dddddd", "width": 1, "dash": [4, 4]})
            self.chart.series = self.elev_chart.series = tuple(series)
            self.chart_names = names
        self.chart.data = data
        self.chart.visible = True
        if rng is None:
            self.elev_chart.visible = False
        else:
            self.elev_chart.scales = {"x": {"time": False}, "y": {"auto": False, "range": rng}}
            self.elev_chart.data = chart_data(session.geoms, float(self.time.value), quantity="elev_m",
                                              cursor_range=rng)
            self.elev_chart.visible = True

    def show_readout(self, planner: str, state: TimelineState | None) -> None:
        self.readout.content = readout_markdown(planner, state)


def legend_html(app) -> str:
    """Header with the region and a colour legend (planners, chargers, road classes)."""
    from vega_viz.scene import CHARGER_RGB, ROAD_SHADES, planner_color

    def sw(rgb, text, round_=False):
        r = "50%" if round_ else "2px"
        return (f'<span style="display:inline-block;width:10px;height:10px;border-radius:{r};'
                f'background:{_hex(rgb)};margin:0 4px 0 10px;vertical-align:middle"></span>{text}')

    g = app.graph
    items = "".join(sw(planner_color(n, i), n) for i, n in enumerate(app.planners))
    items += sw(CHARGER_RGB, "Supercharger", True) + sw(ROAD_SHADES[0], "roads")
    return (f'<div style="font-size:0.8em;line-height:1.7em;padding:2px 4px">'
            f'<b>VEGA route explorer</b> · region <b>{app.region}</b> · {g.n_nodes:,} nodes · '
            f'{len(g.charger_node):,} chargers<br/>{items}<br/>'
            f'<span style="opacity:0.7">ribbon height = SoC (dashed: charge cap, base: 0 %)</span></div>')


def is_variant(planner: str) -> bool:
    """Variants of the learned policy (``vega-raw``, ``vega-paper``, ...): listed, but unticked by default."""
    return planner.startswith("vega-")


def _paper_hint() -> str:
    from vega_core.planners.trip import PlanOptions

    d = PlanOptions()
    return (f"Off (default): {d.reserve_pct:g} % reserve at every charger, {d.arrive_pct:g} % on arrival, "
            f"{d.stop_overhead_min:g} min per stop, each site's own power. On: the paper's lab setting (reserve 0, "
            "arrival 0, no overhead, one charging curve for every site) on this server's charger network "
            "(start 'vega serve --paper' for the paper's 2022 list)")


PAPER_HINT = _paper_hint()


def build_panels(gui, session: ExplorerSession) -> Panels:
    """Create one tab's control panel in ``gui`` and wire it to ``session``."""
    app = session.app
    gui.add_html(legend_html(app))
    with gui.add_folder("Trip"):
        preset = gui.add_dropdown("Preset", (CUSTOM_TRIP, *app.preset_names), initial_value=CUSTOM_TRIP,
                                  hint="A benchmark trip of this region, or click the map: start, then goal")
        start_text = gui.add_text("Start", "click the map", disabled=True)
        goal_text = gui.add_text("Goal", "click the map", disabled=True)
        soc = gui.add_slider("Initial SoC (%)", *SOC_RANGE, 1.0, 80.0)
        vehicle_search = gui.add_text("Find vehicle", "", hint="Type a make or model (e.g. ioniq 5, f-150, bolt) "
                                      "to narrow the vehicle list")
        vehicle = gui.add_dropdown("Vehicle", tuple(app.vehicles), initial_value=next(iter(app.vehicles)))
        paper = gui.add_checkbox("Paper setting", False, hint=PAPER_HINT)
        plan = gui.add_button("Plan", color="orange", hint="Run every registered planner on this trip")
        progress = gui.add_progress_bar(0.0, animated=True, visible=False)
        status = gui.add_markdown("_Pick a preset or click the map, then press **Plan**._")
    with gui.add_folder("Planners", expand_by_default=False):
        enabled = {n: gui.add_checkbox(n, not is_variant(n), hint=info.description)
                   for n, info in app.planners.items()}
    with gui.add_folder("Timeline"):
        route = gui.add_dropdown("Route", ("(no route)",))
        time = gui.add_slider("Trip time (h)", 0.0, 1.0, 0.01, 0.0, disabled=True)
        readout = gui.add_markdown("_No route yet._")
        chart = gui.add_uplot((np.zeros(2), np.zeros(2)), ({"label": "time (h)"}, {"label": "SoC"}),
                              title="SoC (%) over trip time (h)", height=210, visible=False, padding=(14, 18, 0, 0),
                              scales={"x": {"time": False}, "y": {"auto": False, "range": (0.0, 100.0)}},
                              legend={"show": True})
        elev_chart = gui.add_uplot((np.zeros(2), np.zeros(2)), ({"label": "time (h)"}, {"label": "elevation"}),
                                   title="Elevation (m) over trip time (h)", height=150, visible=False,
                                   padding=(14, 18, 0, 0), scales={"x": {"time": False}, "y": {"auto": True}},
                                   legend={"show": False})
    with gui.add_folder("Compare"):
        compare = gui.add_markdown("_Plan a trip to compare planners._")
    with gui.add_folder("Export", expand_by_default=False):
        export_format = gui.add_dropdown("Format", EXPORT_FORMATS, initial_value=EXPORT_FORMATS[0])
        export = gui.add_button("Download shown route", disabled=True)

    panels = Panels(gui, preset, start_text, goal_text, soc, vehicle, plan, progress, status, enabled, route,
                    time, readout, chart, ("SoC",), compare, export_format, export,
                    good={"soc": float(soc.value), "time": 0.0, "vehicle": vehicle.value}, paper=paper,
                    elev_chart=elev_chart)

    # every value a client sends is checked by the session (finite, in range, a known choice) before use
    @preset.on_update
    def _(_event) -> None:
        session.on_preset(preset.value)

    @plan.on_click
    def _(_event) -> None:
        session.request_plan()

    @soc.on_update
    def _(_event) -> None:
        session.on_soc(soc.value)

    @vehicle.on_update
    def _(_event) -> None:
        session.on_vehicle(vehicle.value)

    @vehicle_search.on_update
    def _(_event) -> None:
        session.on_vehicle_search(vehicle_search.value)

    @time.on_update
    def _(_event) -> None:
        session.on_time(time.value)

    @route.on_update
    def _(_event) -> None:
        session.select_route(route.value)

    @export.on_click
    def _(_event) -> None:
        session.download(export_format.value)

    return panels
