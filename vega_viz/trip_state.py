"""The value types of one tab's trip: a snapped end (:class:`Endpoint`) and where the vehicle is at one trip
time (:class:`TimelineState`, :func:`timeline_state`). Plain data, below every other explorer module that uses
them (the session, the panels)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from vega_viz.itinerary import stops_with_index

if TYPE_CHECKING:
    from vega_core.planners.trip import Trip
    from vega_viz.scene import RouteGeometry


@dataclass
class Endpoint:
    """A snapped trip end: graph node, its coordinates and a display label."""

    node: int
    lat: float
    lon: float
    label: str


@dataclass
class TimelineState:
    """Where the vehicle is at one trip time.

    Attributes
    ----------
    t_h : float            requested time, h (clipped to the trip)
    step_index : int       index into ``trip.steps`` of the step under way (len(steps) when arrived)
    steps_done : int       steps completed
    xy : (2,) float        scene position
    soc_pct : float        SoC, % (linear within the step)
    elapsed_h : float      elapsed time, h
    distance_km : float    distance driven, km
    charging : bool        the step under way is a charge action
    arrived : bool         at or past the end of the trip
    next_stop : dict|None  next (or current) charging stop: name, soc_in_pct, soc_out_pct, dwell_min, km
    """

    t_h: float
    step_index: int
    steps_done: int
    xy: np.ndarray
    soc_pct: float
    elapsed_h: float
    distance_km: float
    charging: bool
    arrived: bool
    next_stop: dict | None


def timeline_state(trip: Trip, geom: RouteGeometry, t_h: float, stops: list[dict] | None = None) -> TimelineState:
    """The vehicle's state at trip time ``t_h`` (hours), interpolated within the step under way (``stops``: the
    route's :func:`~vega_viz.itinerary.stops_with_index`, when the caller has them already)."""
    n = len(trip.steps)
    t = float(np.clip(t_h, 0.0, geom.total_h))
    if n == 0:
        return TimelineState(t, 0, 0, geom.xy[0], float(geom.soc_pct[0]), 0.0, 0.0, False, True, None)
    # point k is reached after step k-1; step i runs from point i to point i+1
    i = int(np.searchsorted(geom.t_h, t, side="right")) - 1
    i = min(max(i, 0), n - 1)
    span = geom.t_h[i + 1] - geom.t_h[i]
    f = float(np.clip((t - geom.t_h[i]) / span, 0.0, 1.0)) if span > 0 else 1.0
    arrived = t >= geom.total_h - 1e-12
    done = n if arrived else i + (1 if f >= 1.0 else 0)
    lerp = lambda a: float(a[i] + f * (a[i + 1] - a[i]))  # noqa: E731
    xy = geom.xy[i] + f * (geom.xy[i + 1] - geom.xy[i])
    charging = trip.steps[i].action == "charge" and not arrived and 0.0 < f < 1.0
    nxt = None
    if not arrived:
        for stop in stops if stops is not None else stops_with_index(trip, geom):
            if stop["last_step"] >= i:
                nxt = stop
                break
    return TimelineState(t, n if arrived else i, done, xy, lerp(geom.soc_pct), t, lerp(geom.dist_km),
                         charging, arrived, nxt)


__all__ = ["Endpoint", "TimelineState", "timeline_state"]
