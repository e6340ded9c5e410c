"""The selected route as a driver reads it: stops with clock times, SoC in → out, dwell and site power.

Pure functions of a :class:`~vega_core.planners.trip.Trip` and its
:class:`~vega_viz.scene.RouteGeometry` (no GUI): the explorer's itinerary panel, its chart ticks and the
timeline's "next stop" all come from here.

Times are hours at the edges (``t_h`` = hours since departure; ``depart_h`` = departure clock time in hours
after midnight, local to the trip).
"""

from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from vega_core.planners.trip import Trip
    from vega_viz.scene import RouteGeometry

DEFAULT_DEPART = "08:00"  #: departure clock time of a new trip (hh:mm)
#: a stop's operator and site name longer than this are shortened in its itinerary row (the tooltip has it all)
ROW_NAME_CHARS = 16


def parse_clock(text) -> float:
    """``"hh:mm"`` (00:00–23:59) → hours after midnight. ValueError saying what is wrong otherwise."""
    m = re.fullmatch(r"\s*(\d{1,2})(?::(\d{2}))?\s*", str(text))
    if not m:
        raise ValueError(f"departure {text!r}: give a clock time as hh:mm, e.g. 08:30")
    h, mm = int(m.group(1)), int(m.group(2) or 0)
    if h > 23 or mm > 59:
        raise ValueError(f"departure {text!r}: hours 0-23 and minutes 0-59, e.g. 08:30")
    return h + mm / 60.0


def clock(t_h: float, depart_h: float = 0.0) -> str:
    """Clock time ``t_h`` hours after a departure at ``depart_h`` (hours after midnight): ``"14:32"``, with
    ``" +1d"`` (``+2d`` …) once the trip runs past midnight."""
    total_min = int(round((float(depart_h) + float(t_h)) * 60.0))
    day, rem = divmod(total_min, 24 * 60)
    s = f"{rem // 60:02d}:{rem % 60:02d}"
    return s + (f" +{day}d" if day else "")


def duration(h: float) -> str:
    """A duration in hours as a driver reads it: ``"24 min"`` below an hour, else ``"3h05"``."""
    total_min = int(round(float(h) * 60.0))
    if total_min < 60:
        return f"{total_min} min"
    return f"{total_min // 60}h{total_min % 60:02d}"


def stops_with_index(trip: Trip, geom: RouteGeometry) -> list[dict]:
    """Charging stops (``trip.charges()``) with the step range they cover and the distance where they
    happen: ``first_step``, ``last_step`` (indices into ``trip.steps``) and ``km``."""
    stops = trip.charges()
    out = []
    k = 0
    for i, s in enumerate(trip.steps):
        if s.action != "charge" or (i > 0 and trip.steps[i - 1].action == "charge"
                                    and trip.steps[i - 1].node == s.node):
            continue
        j = i
        while j + 1 < len(trip.steps) and trip.steps[j + 1].action == "charge" and trip.steps[j + 1].node == s.node:
            j += 1
        if k < len(stops):
            out.append({**stops[k], "first_step": i, "last_step": j, "km": float(geom.dist_km[i])})
        k += 1
    return out


def itinerary_rows(trip: Trip, geom: RouteGeometry, depart_h: float = 8.0, start_label: str = "Start",
                   goal_label: str = "Destination") -> list[dict]:
    """The itinerary: departure, every charging stop, arrival.

    Each row: ``kind`` ("start", "stop", "arrive"), ``n`` (stop number, 0 for start/arrival), ``name``,
    ``km`` (distance driven, km), ``t_h`` (hours since departure when the car gets there: the timeline
    seeks here), ``arrive`` / ``depart`` (clock strings, "" where not applicable), ``soc_in_pct`` /
    ``soc_out_pct`` (%), ``dwell_min`` (min, overhead included), ``site_kw`` / ``stalls`` (None where
    unknown), ``network`` (the operator, "" where unknown), ``car_peak_kw`` / ``car_avg_kw`` (the power the car
    reaches there, its highest and its average: None where unknown), ``xy`` ((2,) scene position), ``lat`` /
    ``lon`` (degrees).
    """
    none = {"site_kw": None, "stalls": None, "network": "", "car_peak_kw": None, "car_avg_kw": None}
    rows = [{"kind": "start", "n": 0, "name": start_label, "km": 0.0, "t_h": 0.0, "arrive": "",
             "depart": clock(0.0, depart_h), "soc_in_pct": None, "soc_out_pct": float(geom.soc_pct[0]),
             "dwell_min": 0.0, **none, "xy": geom.xy[0],
             "lat": float(trip.start["lat"]), "lon": float(trip.start["lon"])}]
    for k, st in enumerate(stops_with_index(trip, geom), start=1):
        t_in = float(geom.t_h[st["first_step"]])
        t_out = float(geom.t_h[st["last_step"] + 1])
        kw = st.get("site_kw")
        rows.append({"kind": "stop", "n": k, "name": st["name"] or "charging site", "km": st["km"], "t_h": t_in,
                     "arrive": clock(t_in, depart_h), "depart": clock(t_out, depart_h),
                     "soc_in_pct": float(st["soc_in_pct"]), "soc_out_pct": float(st["soc_out_pct"]),
                     "dwell_min": float(st["dwell_min"]),
                     "site_kw": _kw(kw), "stalls": int(st["stalls"]) if st.get("stalls") else None,
                     "network": str(st.get("network") or ""), "car_peak_kw": _kw(st.get("car_peak_kw")),
                     "car_avg_kw": _kw(st.get("car_avg_kw")),
                     "xy": geom.xy[st["first_step"]], "lat": float(st["lat"]), "lon": float(st["lon"])})
    t_end = float(geom.total_h)
    rows.append({"kind": "arrive", "n": 0, "name": goal_label, "km": float(geom.dist_km[-1]), "t_h": t_end,
                 "arrive": clock(t_end, depart_h), "depart": "", "soc_in_pct": float(geom.soc_pct[-1]),
                 "soc_out_pct": None, "dwell_min": 0.0, **none, "xy": geom.xy[-1],
                 "lat": float(trip.goal["lat"]), "lon": float(trip.goal["lon"])})
    return rows


def _kw(v) -> float | None:
    """A power as a float, None where unknown (None, NaN, <= 0)."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) and f > 0 else None


def power_text(row: dict) -> str:
    """The power at a stop as the row shows it: ``"209/350 kW"`` (the car's highest power there / the site's
    rating), ``"350 kW"`` (the site's rating alone), ``"car 209 kW"`` (the car's alone) or ""."""
    car, site = row.get("car_peak_kw"), row.get("site_kw")
    if car and site:
        return f"{car:.0f}/{site:.0f} kW"
    if car:
        return f"car {car:.0f} kW"
    return f"{site:.0f} kW" if site else ""


def _fold(text: str) -> str:
    import unicodedata

    return re.sub(r"[^0-9a-z]+", "", unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode().casefold())


def stop_who(row: dict) -> str:
    """Who runs a stop and where, as its row names it: the site's name when it names the operator already
    (``"IONITY Val Neuvy"``), else ``"Power Dot: Action - Monéteau"``; the name alone where the network is
    unknown."""
    name, net = str(row.get("name") or ""), str(row.get("network") or "")
    if not net or _fold(net) in _fold(name):
        return name
    return f"{net}: {name}"


def site_text(row: dict) -> str:
    """``"Ionity · 350 kW · 12 stalls · car up to 209 kW, avg 170 kW"`` (what is known of the site and of the car's
    power there), or ""."""
    parts = []
    if row.get("network"):
        parts.append(str(row["network"]))
    if row.get("site_kw"):
        parts.append(f"{row['site_kw']:.0f} kW")
    if row.get("stalls"):
        parts.append(f"{row['stalls']} stalls")
    if row.get("car_peak_kw"):
        avg = f", avg {row['car_avg_kw']:.0f} kW" if row.get("car_avg_kw") else ""
        parts.append(f"car up to {row['car_peak_kw']:.0f} kW{avg}")
    return " · ".join(parts)


def row_label(row: dict) -> str:
    """One itinerary row as the text of its button, short enough for one line of the route panel: arrival clock,
    stop number, operator and site (:func:`stop_who`), SoC in→out, dwell, the car's power / the site's rating
    (:func:`power_text`); the km, the departure clock, the stalls and the average power are in the row's
    tooltip (:func:`row_hint`)."""
    if row["kind"] == "start":
        return f"{row['depart']} · depart {row['name']} · {row['soc_out_pct']:.0f} %"
    if row["kind"] == "arrive":
        return f"{row['arrive']} · arrive {row['name']} · {row['km']:,.0f} km · {row['soc_in_pct']:.0f} % left"
    power = power_text(row)
    kw = f" · {power}" if power else ""
    who = stop_who(row)
    who = who if len(who) <= ROW_NAME_CHARS else who[:ROW_NAME_CHARS - 1] + "…"
    return (f"{row['arrive']} {row['n']}. {who} · "
            f"{row['soc_in_pct']:.0f}→{row['soc_out_pct']:.0f}% · {row['dwell_min']:.0f} min{kw}")


def row_hint(row: dict) -> str:
    """The row's full text (tooltip): clock times, SoC, dwell, site power and stalls."""
    if row["kind"] != "stop":
        return row_label(row)
    site = site_text(row)
    return (f"Stop {row['n']}: {stop_who(row)}, {row['km']:,.0f} km. Arrive {row['arrive']} with "
            f"{row['soc_in_pct']:.0f} %, leave {row['depart']} with {row['soc_out_pct']:.0f} % after "
            f"{row['dwell_min']:.0f} min" + (f" ({site})" if site else "") + ". Click: go there.")


def summary_markdown(trip: Trip, rows: list[dict]) -> str:
    """Two lines over the itinerary: total time, driving, charging, stops, distance, arrival SoC."""
    m = trip.metrics()
    stops = [r for r in rows if r["kind"] == "stop"]
    return (f"**{duration(m['total_h'])}** total · {m['distance_km']:,.0f} km · **{len(stops)}** stop"
            f"{'s' if len(stops) != 1 else ''}  \n"
            f"driving {duration(m['driving_h'])} · charging {duration(m['charging_h'])} · "
            f"arrive {rows[-1]['arrive']} with **{m['arrival_soc_pct']:.0f} %**")


def hour_ticks(t_max_h: float, max_ticks: int = 7) -> tuple[tuple[float, ...], tuple[str, ...]]:
    """Static x-axis ticks for a chart over trip time in hours: (positions h, ``"h:mm"`` labels), at a
    round step (15 min … 24 h) giving at most ``max_ticks`` ticks."""
    t_max = max(float(t_max_h), 1e-6)
    for step in (0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 24.0, 48.0):
        if t_max / step <= max_ticks - 1:
            break
    pos = tuple(float(x) for x in np.arange(0.0, t_max + 1e-9, step))
    labels = tuple(f"{int(p)}:{int(round((p - int(p)) * 60)):02d}" for p in pos)
    return pos, labels


__all__ = ["DEFAULT_DEPART", "clock", "duration", "hour_ticks", "itinerary_rows", "parse_clock", "power_text",
           "row_hint", "row_label", "site_text", "stop_who", "stops_with_index", "summary_markdown"]
