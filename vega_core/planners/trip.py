"""The trip result every planner returns (paper Table III metrics), with JSON / GeoJSON / GPX export.

A :class:`Trip` is an ordered list of :class:`Step` (moves along edges and 5 % charge actions). Metrics
are *derived* from the steps, never stored separately, so they always add up.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from vega_core.energy.physics import VehicleParams
    from vega_core.graph.road_graph import RoadGraph


#: ambient temperatures :class:`PlanOptions` accepts, deg C (outside: a unit mistake, e.g. Fahrenheit or K)
AMBIENT_RANGE_C = (-40.0, 55.0)


@dataclass(frozen=True)
class PlanOptions:
    """Options every planner honours. The defaults are what a driver expects; :meth:`paper` is the paper's
    lab setting.

    Attributes
    ----------
    initial_soc_pct : float   SoC at the start, % (0-100)
    reserve_pct : float       minimum SoC anywhere along the trip, so also on arrival at every charger, %
                              (default 10; paper: 0)
    charge_cap_pct : float    stops never charge above this SoC, % (default and paper: 80)
    stop_overhead_min : float fixed minutes per charging stop: park, plug, pay (default 5; paper: 0)
    arrive_pct : float        minimum SoC on arrival at the destination, % (default 10; paper: 0); the
                              destination floor is ``max(arrive_pct, reserve_pct)``
    site_power : bool         charge at each site's own power, ``min(vehicle curve, site kW, DC max)``
                              (default True; paper: False, one curve for every site)
    chargers : str or None    charger network: ``"2022"``, ``"2026"`` or a source key (None: the most recent
                              list covering the region; paper: ``"2022"``). Selects the graph in
                              :func:`~vega_core.planners.api.plan_places`; :func:`~vega_core.planners.api.plan`
                              checks that the given graph was built with it.
    terrain : bool            grade-aware energy from the graph's elevation profile (default True; paper and
                              ``--flat``: False, flat roads)
    ambient_c : float or None ambient temperature, deg C: the auxiliary power then follows the fitted HVAC curve
                              (:mod:`vega_core.energy.climate`); None keeps the vehicle's constant ``P_aux``
    """

    initial_soc_pct: float = 80.0
    reserve_pct: float = 10.0
    charge_cap_pct: float = 80.0
    stop_overhead_min: float = 5.0
    arrive_pct: float = 10.0
    site_power: bool = True
    chargers: str | None = None
    terrain: bool = True
    ambient_c: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("site_power", "terrain"):
                if not isinstance(v, (bool, np.bool_)):
                    raise ValueError(f"PlanOptions.{f.name} must be true or false, got {v!r}")
                continue
            if f.name == "ambient_c" and v is None:
                continue
            if f.name == "chargers":
                if v is not None and not (isinstance(v, str) and v.strip()):
                    raise ValueError(f"PlanOptions.chargers must be None, 2022, 2026 or a source key, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ValueError(f"PlanOptions.{f.name} must be a number, got {v!r} ({type(v).__name__})")
            if not math.isfinite(v):
                raise ValueError(f"PlanOptions.{f.name} must be a finite number, got {v!r}: give a real value")
        if not 0.0 <= self.initial_soc_pct <= 100.0:
            raise ValueError(f"initial SoC {self.initial_soc_pct}% is outside 0-100 %")
        if not 0.0 <= self.reserve_pct < 100.0:
            raise ValueError(f"reserve {self.reserve_pct}% is outside 0-100 %")
        if not 0.0 < self.charge_cap_pct <= 100.0:
            raise ValueError(f"charge cap {self.charge_cap_pct}% is outside (0, 100] %")
        if self.reserve_pct >= self.charge_cap_pct:
            raise ValueError(f"reserve {self.reserve_pct}% must be below the charge cap {self.charge_cap_pct}%")
        if self.initial_soc_pct < self.reserve_pct:
            raise ValueError(f"initial SoC {self.initial_soc_pct}% is below the reserve {self.reserve_pct}%")
        if self.stop_overhead_min < 0:
            raise ValueError("stop overhead must be >= 0 minutes")
        if not 0.0 <= self.arrive_pct <= 100.0:
            raise ValueError(f"arrival minimum {self.arrive_pct}% is outside 0-100 %")
        if self.ambient_c is not None and not AMBIENT_RANGE_C[0] <= self.ambient_c <= AMBIENT_RANGE_C[1]:
            raise ValueError(f"ambient temperature {self.ambient_c} deg C is outside {AMBIENT_RANGE_C[0]:g} to "
                             f"{AMBIENT_RANGE_C[1]:g} deg C (give degrees Celsius)")

    @property
    def arrive_floor_pct(self) -> float:
        """The SoC floor at the destination, %: ``max(arrive_pct, reserve_pct)``."""
        return float(max(self.arrive_pct, self.reserve_pct))

    @classmethod
    def paper(cls, **changes) -> PlanOptions:
        """The paper's setting: reserve 0, arrival 0, no per-stop overhead, cap 80 %, start 80 %, the 2022
        charger list, one charging curve for every site, flat roads, constant auxiliary power. ``changes`` override fields (e.g. the start SoC)."""
        base = dict(initial_soc_pct=80.0, reserve_pct=0.0, charge_cap_pct=80.0, stop_overhead_min=0.0,
                    arrive_pct=0.0, site_power=False, chargers="2022", terrain=False, ambient_c=None)
        base.update(changes)
        return cls(**base)

    def is_paper(self) -> bool:
        """Whether these are exactly the paper's options (any start SoC)."""
        return self == PlanOptions.paper(initial_soc_pct=self.initial_soc_pct)


@dataclass
class Step:
    """One action. For moves, the edge just traversed; SoC is the value *after* the step."""

    action: str  # "move" | "charge"
    node: int  # node after the step
    lat: float
    lon: float
    length_km: float  # 0 for charge
    speed_kmh: float  # 0 for charge
    energy_kwh: float  # energy used (charge: 0)
    dt_h: float  # elapsed hours (charge: T_chg/60, plus the stop overhead on a stop's first action)
    soc_pct: float
    leg: bool = False  # a move along a station access leg (between a charging site and the road)
    elevation_m: float | None = None  # elevation of ``node``, m (None: the graph has no terrain)
    grade_pct: float | None = None  # net grade of the edge, % (rise / length; None: no terrain or a charge)
    climb_m: float = 0.0  # total climb along the edge, m
    descent_m: float = 0.0  # total descent along the edge, m (>= 0)


@dataclass
class Trip:
    """Result of one planner run."""

    planner: str
    region: str
    vehicle: dict
    feasible: bool
    start: dict  # {"lat","lon","node"}
    goal: dict
    initial_soc_pct: float
    steps: list[Step] = field(default_factory=list)
    planning_s: float = 0.0
    reason: str = ""  # why infeasible (empty when feasible)
    charger_names: dict[int, str] = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    charger_sites: dict[int, dict] = field(default_factory=dict)  # node -> simulate.site_info

    # ------------------------------------------------------------------ derived
    @property
    def nodes(self) -> list[int]:
        """Visited nodes in order, starting with the start node (charge steps do not repeat nodes)."""
        out = [int(self.start["node"])]
        out += [s.node for s in self.steps if s.action == "move"]
        return out

    def charges(self) -> list[dict]:
        """Charging stops: consecutive charge actions at one node; dwell = their summed time."""
        stops: list[dict] = []
        prev_soc = self.initial_soc_pct
        prev_action = None
        for s in self.steps:
            if s.action == "charge":
                if prev_action == "charge" and stops and stops[-1]["node"] == s.node:
                    stops[-1]["soc_out_pct"] = s.soc_pct
                    stops[-1]["dwell_min"] += s.dt_h * 60.0
                else:
                    site = self.charger_sites.get(s.node, {})
                    stops.append({"node": s.node, "lat": s.lat, "lon": s.lon,
                                  "name": self.charger_names.get(s.node, "") or site.get("name", ""),
                                  "site_kw": site.get("site_kw"), "stalls": site.get("stalls"),
                                  "power_cap_kw": site.get("power_cap_kw"),
                                  "soc_in_pct": prev_soc, "soc_out_pct": s.soc_pct,
                                  "dwell_min": s.dt_h * 60.0})
            prev_soc = s.soc_pct
            prev_action = s.action
        return stops

    def metrics(self) -> dict:
        mv = [s for s in self.steps if s.action == "move"]
        ch = [s for s in self.steps if s.action == "charge"]
        dist = float(sum(s.length_km for s in mv))
        drive_h = float(sum(s.dt_h for s in mv))
        chg_h = float(sum(s.dt_h for s in ch))
        energy = float(sum(s.energy_kwh for s in mv))
        stops = self.charges()
        socs = [self.initial_soc_pct] + [s.soc_pct for s in self.steps]
        return {
            "arrival_soc_pct": float(socs[-1]),
            "access_km": float(sum(s.length_km for s in mv if s.leg)),
            "distance_km": dist,
            "driving_h": drive_h,
            "charging_h": chg_h,
            "total_h": drive_h + chg_h,
            "charging_stops": len(stops),
            "avg_dwell_min": float(np.mean([c["dwell_min"] for c in stops])) if stops else 0.0,
            "energy_kwh": energy,
            "intensity_wh_per_km": 1000.0 * energy / dist if dist > 0 else 0.0,
            "min_soc_pct": float(min(socs)),
            "climb_m": float(sum(s.climb_m for s in mv)),
            "descent_m": float(sum(s.descent_m for s in mv)),
            "planning_s": float(self.planning_s),
        }

    # ------------------------------------------------------------------ export
    def to_dict(self) -> dict:
        d = {
            "planner": self.planner, "region": self.region, "vehicle": self.vehicle,
            "feasible": self.feasible, "start": self.start, "goal": self.goal,
            "initial_soc_pct": self.initial_soc_pct, "metrics": self.metrics(),
            "steps": [asdict(s) for s in self.steps], "charges": self.charges(),
        }
        if self.options:
            d["options"] = self.options
        if not self.feasible:
            d["reason"] = self.reason
        return _json_safe(d)

    def to_json(self, indent: int | None = 2) -> str:
        """Strict JSON (no NaN/Infinity tokens): non-finite numbers are ``null``, listed in ``non_finite``."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def to_geojson(self) -> dict:
        """FeatureCollection: the route LineString (per-vertex SoC in ``properties.soc_pct``; coordinates
        carry the elevation in m as z when the graph has terrain) and chargers."""
        z = self.start.get("elevation_m") is not None
        coords = [[self.start["lon"], self.start["lat"]] + ([self.start["elevation_m"]] if z else [])]
        socs = [self.initial_soc_pct]
        for s in self.steps:
            if s.action == "move":
                coords.append([s.lon, s.lat] + ([s.elevation_m] if z and s.elevation_m is not None else []))
                socs.append(s.soc_pct)
            else:
                socs[-1] = s.soc_pct  # SoC after charging at this vertex
        props = {"planner": self.planner, "feasible": bool(self.feasible)}
        if not self.feasible:
            props["reason"] = self.reason or "infeasible"
        props.update({"soc_pct": socs, **self.metrics()})
        feats = [{"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords},
                  "properties": props}]
        for c in self.charges():
            feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": [c["lon"], c["lat"]]},
                          "properties": {k: c[k] for k in ("name", "site_kw", "stalls", "soc_in_pct", "soc_out_pct",
                                                           "dwell_min")}})
        return _json_safe({"type": "FeatureCollection", "feasible": bool(self.feasible), "features": feats})

    def to_gpx(self) -> str:
        from xml.sax.saxutils import escape

        pts = [(self.start["lat"], self.start["lon"], self.start.get("elevation_m"))] + [
            (s.lat, s.lon, s.elevation_m) for s in self.steps if s.action == "move"]
        trk = "\n".join(f'      <trkpt lat="{la:.6f}" lon="{lo:.6f}">' + (f"<ele>{el:.1f}</ele>" if el is not None else "")
                        + "</trkpt>" for la, lo, el in pts)
        wpts = "\n".join(
            f'  <wpt lat="{c["lat"]:.6f}" lon="{c["lon"]:.6f}"><name>{escape(c["name"] or "charger")}</name>'
            f'<desc>{c["soc_in_pct"]:.1f}% to {c["soc_out_pct"]:.1f}%, {c["dwell_min"]:.1f} min</desc></wpt>'
            for c in self.charges())
        status = "feasible" if self.feasible else f"INFEASIBLE: {self.reason or 'no plan found'}"
        desc = escape(f"{self.planner} {self.start.get('label', '')} -> {self.goal.get('label', '')}: {status}")
        return (f'<?xml version="1.0" encoding="UTF-8"?>\n<gpx version="1.1" creator="vega" '
                f'xmlns="http://www.topografix.com/GPX/1/1">\n  <metadata><desc>{desc}</desc></metadata>\n'
                f'{wpts}\n  <trk><name>{escape(self.planner)}</name><desc>{desc}</desc>'
                f'<trkseg>\n{trk}\n  </trkseg></trk>\n</gpx>\n')


def _json_safe(d: dict) -> dict:
    """:func:`vega_core.io.sanitize_json` of ``d`` plus a ``non_finite`` field naming what became ``null``."""
    from vega_core.io import sanitize_json

    found: dict[str, str] = {}
    out = sanitize_json(d, found)
    if found:
        out["non_finite"] = {k: f"{v}: not a finite number, written as null"
                             + (" (the search found no route)" if k.endswith("search_cost") and v == "inf" else "")
                             for k, v in found.items()}
    return out


def endpoint(graph: RoadGraph, node: int) -> dict:
    """``{"lat","lon","node"}`` of a graph node, plus ``elevation_m`` when the graph has elevations."""
    out = {"lat": float(graph.lat_deg[node]), "lon": float(graph.lon_deg[node]), "node": int(node)}
    if graph.elev_m.size == graph.n_nodes and graph.n_nodes:
        out["elevation_m"] = float(graph.elev_m[node])
    return out


def vehicle_dict(vp: VehicleParams) -> dict:
    return vp.to_dict()
