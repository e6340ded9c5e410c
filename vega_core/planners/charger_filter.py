"""The charger filter of a plan (issue 26): the one place that decides which charging sites a trip may use.

:func:`charger_view` (called by :func:`vega_core.planners.simulate.conditions`, so by every registered planner)
gives a view of the graph whose chargers are only the sites that pass :class:`~vega_core.planners.options.
PlanOptions`' ``networks``, ``exclude_networks``, ``min_kw``, ``min_stalls`` and plug rule:

- **networks** match the graph's normalised names (:meth:`RoadGraph.networks`) case-insensitively, ignoring
  accents, spaces and punctuation; an unknown name is a ``ValueError`` naming the close matches and the graph's
  networks (a typo never silently filters nothing or everything);
- **min_kw** / **min_stalls**: a site of unknown power (0 kW) or stall count (0) fails a minimum above 0;
- **plugs**: the car's DC plugs (``options.connectors``, else the vehicle's own for the graph's region:
  :func:`~vega_core.vehicles.connectors.accepted_connectors` with the North American NACS adapter rule) against
  each site's sockets (:mod:`vega_core.data.irve` bits ``CCS2``, ``CHADEMO``, ``NACS``; CCS1 and the AC
  plugs match no socket bit: the sites are DC sites, a car charges there through a DC plug). A site of unknown
  sockets (bitmask 0) fits every car; a site that names only AC sockets (the IRVE file gives some >= 50 kW
  sites no DC socket: 738 of the 6,071 attached sites of ``fr --chargers all``, 2026-04-09) fits none. A
  vehicle of unknown plugs fits every site. Without ``options.connectors`` the car's own plugs are checked only
  in :data:`AUTO_PLUG_MARKETS` (France today: its lists state each site's sockets); elsewhere (the US and Japan,
  whose only network is the Tesla list, and ``osm:`` extracts) every site fits unless ``options.connectors``
  is given.

The view keeps every node and edge (node and edge ids, so trips, are the graph's own): a site that fails stays
a station node on its access legs but is no charger. When nothing is filtered out the graph itself is returned
(its caches and plans unchanged); views are memoised on the graph per filter, like the flat view, so repeated
plans share their caches.
"""

from __future__ import annotations

import difflib
import re
import unicodedata
from dataclasses import replace

import numpy as np

from vega_core.data import irve
from vega_core.energy.physics import VehicleParams
from vega_core.graph.road_graph import RoadGraph
from vega_core.planners.options import PlanOptions
from vega_core.vehicles import connectors as plugs

#: vehicle plug name -> the DC socket bit of the sites (CCS1 and the AC plugs: none in the lists)
PLUG_BITS: dict[str, int] = {plugs.CCS2: irve.CCS2, plugs.CHADEMO: irve.CHADEMO, plugs.NACS: irve.NACS}
#: socket bit -> the graph's per-site power of that plug (:attr:`RoadGraph.charger_kw_ccs`, ...; 0 there, and any
#: other plug such as NACS: the site's ``charger_kw``), read by :func:`vega_core.planners.simulate.node_site_kw`
PLUG_KW_FIELDS: dict[int, str] = {irve.CCS2: "charger_kw_ccs", irve.CHADEMO: "charger_kw_chademo"}
#: markets where a plan checks the car's own plugs without ``--connectors``: those whose charger lists state each
#: site's sockets (France: the IRVE file and the EU Supercharger list, CCS2). In North America and Japan VEGA's
#: only network is the Tesla list, whose sockets come from a rule, and the NACS adapter list is conservative
#: (Japan has no CHAdeMO network in VEGA yet): checking plugs there would leave most non-Tesla cars no charger
#: at all, so it waits until those regions carry every network (issue 26). ``--connectors`` checks anywhere.
AUTO_PLUG_MARKETS = frozenset({plugs.EUROPE})
#: filtered views kept per graph (each has its own planner caches)
MAX_VIEWS = 4
#: graph caches that do not depend on the chargers, shared by a view (see simulate / astar)
_SHARED_CACHES = ("rev", "chord", "access", "rad", "leaf_sites")
#: cached properties of a graph that do not depend on the chargers (``is_site_node`` is structural: a filtered
#: site stays a station node)
_SHARED_PROPS = ("edge_source", "is_site_node", "_road_nodes", "_kdtree")


def _key(name: str) -> str:
    s = unicodedata.normalize("NFKD", str(name)).encode("ascii", "ignore").decode().casefold()
    return re.sub(r"[^0-9a-z]+", "", s)


def match_networks(graph: RoadGraph, names, what: str = "networks") -> frozenset[str]:
    """The graph's network names that ``names`` mean (case, accents, spaces and punctuation ignored).

    Raises
    ------
    ValueError
        for a name of no network on the graph: the message names the close matches and the graph's networks.
    """
    known = [n for n in graph.networks() if n]
    by_key: dict[str, list[str]] = {}
    for n in known:
        by_key.setdefault(_key(n), []).append(n)
    out: set[str] = set()
    for name in names:
        hit = by_key.get(_key(name))
        if hit:
            out.update(hit)
            continue
        if not known:
            raise ValueError(f"--{what.replace('_', '-')} {name!r}: the {graph.region} graph names no charging "
                             f"network (plan on a graph built with them, e.g. --chargers all in fr)")
        k = _key(name)
        close = difflib.get_close_matches(name, known, n=5, cutoff=0.5) or [
            n for n in known if k and (k in _key(n) or _key(n) in k)][:5]
        shown = ", ".join(known[:40]) + (f" and {len(known) - 40} more" if len(known) > 40 else "")
        hint = f"did you mean {', '.join(close)}? " if close else ""
        more = ("; --chargers all plans on every French DC network" if len(known) == 1 and graph.region == "fr"
                else "")
        raise ValueError(f"unknown charging network {name!r} (--{what.replace('_', '-')}) on the {graph.region} "
                         f"graph: {hint}its networks are {shown}{more}")
    return frozenset(out)


def plug_mask(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions) -> tuple[int | None, tuple[str, ...]]:
    """``(mask, plug names)``: the DC socket bits the car fits (None: any site) and the plugs they come from."""
    if options.connectors is not None:
        names = tuple(options.connectors)
    else:
        if not tuple(getattr(vehicle, "connectors", ()) or ()):
            return None, ()
        try:
            market = plugs.market_of(graph.region)
        except ValueError:  # a graph built by hand under a name of no market
            market = None
        if market not in AUTO_PLUG_MARKETS:
            return None, ()
        names = plugs.accepted_connectors(vehicle, graph.region, adapters=True)
    mask = 0
    for n in names:
        mask |= PLUG_BITS.get(n, 0)
    return mask, names


def usable_plugs(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions) -> int | None:
    """The DC socket bits the car can plug into on ``graph`` by the filter's own plug rule (:func:`plug_mask`),
    or None where its plugs are unknown or not checked (every site fits; its power is the site's)."""
    return plug_mask(graph, vehicle, options)[0]


def _in_networks(graph: RoadGraph, names: frozenset[str]) -> np.ndarray:
    """(C,) bool: the sites whose network is one of ``names``."""
    c = int(graph.charger_node.size)
    nets = graph.charger_network if len(graph.charger_network) == c else [""] * c
    return np.fromiter((n in names for n in nets), bool, count=c)


def _site_filters_set(options: PlanOptions) -> bool:
    """Whether any network / power / stall filter is asked for (the plug rule aside)."""
    return (options.networks is not None or bool(options.exclude_networks) or options.min_kw > 0
            or options.min_stalls > 0)


def site_mask(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions) -> tuple[np.ndarray, dict]:
    """``(keep, filters)``: (C,) bool, the sites that pass, and the active filters (for messages and the view's
    meta; ``{}`` when none is active)."""
    c = int(graph.charger_node.size)
    keep = np.ones(c, bool)
    filters: dict = {}
    if options.networks is not None:
        want = match_networks(graph, options.networks, "networks")
        keep &= _in_networks(graph, want)
        filters["networks"] = sorted(want)
    if options.exclude_networks:
        drop = match_networks(graph, options.exclude_networks, "exclude_networks")
        keep &= ~_in_networks(graph, drop)
        filters["exclude_networks"] = sorted(drop)
    if options.min_kw > 0:
        keep &= np.asarray(graph.charger_kw, np.float64) >= float(options.min_kw)
        filters["min_kw"] = float(options.min_kw)
    if options.min_stalls > 0:
        keep &= np.asarray(graph.charger_stalls, np.int64) >= int(options.min_stalls)
        filters["min_stalls"] = int(options.min_stalls)
    mask, names = plug_mask(graph, vehicle, options)
    if mask is not None:
        conn = np.asarray(graph.charger_connectors, np.int64) if graph.charger_connectors.size == c \
            else np.zeros(c, np.int64)
        keep &= (conn == 0) | ((conn & mask) != 0)
        filters["connectors"] = list(names)
    return keep, filters


def describe(filters: dict) -> str:
    """The active filters in words (``networks Ionity; at least 150 kW; plugs CHAdeMO``)."""
    parts = []
    if "networks" in filters:
        parts.append("networks " + ", ".join(filters["networks"]))
    if "exclude_networks" in filters:
        parts.append("not " + ", ".join(filters["exclude_networks"]))
    if "min_kw" in filters:
        parts.append(f"at least {filters['min_kw']:g} kW")
    if "min_stalls" in filters:
        parts.append(f"at least {filters['min_stalls']} stalls")
    if "connectors" in filters:
        parts.append("plugs " + (", ".join(filters["connectors"]) or "none"))
    return "; ".join(parts)


def charger_view(graph: RoadGraph, vehicle: VehicleParams, options: PlanOptions) -> RoadGraph:
    """``graph`` with only the charging sites that pass ``options``' filters (module docstring): ``graph``
    itself when every site passes, else a view memoised on ``graph`` per filter (the same object every time)."""
    if graph.charger_node.size == 0:
        return graph
    if not _site_filters_set(options) and plug_mask(graph, vehicle, options)[0] is None:
        return graph  # the common case, on every plan: nothing to filter, no per-site work
    keep, filters = site_mask(graph, vehicle, options)
    if keep.all():
        return graph
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    views = c.setdefault("charger_views", {})
    key = (np.packbits(keep).tobytes(), describe(filters))
    if key not in views:
        while len(views) >= MAX_VIEWS:  # the oldest view drops its caches but stays alive: process caches
            old = views.pop(next(iter(views)))  # keyed on id(graph) (the policy's tables) never see its id reused
            old.__dict__["_vega_planner_cache"] = {}
            c.setdefault("charger_views_retired", []).append(old)
        views[key] = _view(graph, keep, filters)
    return views[key]


def _view(graph: RoadGraph, keep: np.ndarray, filters: dict) -> RoadGraph:
    rows = np.flatnonzero(keep)
    c = int(graph.charger_node.size)
    per_site = {}
    for name in ("charger_node", "charger_lat_deg", "charger_lon_deg", "charger_stalls", "charger_kw",
                 "charger_attach_km", "charger_connectors", "charger_kw_ccs", "charger_kw_chademo"):
        a = getattr(graph, name)
        if a.shape[0] == c:
            per_site[name] = a[rows]
    for name in ("charger_name", "charger_network", "charger_station_id"):
        v = getattr(graph, name)
        if len(v) == c:
            per_site[name] = [v[i] for i in rows]
    meta = {**graph.meta, "chargers": int(rows.size),
            "charger_filter": {**filters, "sites": int(rows.size), "of": c}}
    view = replace(graph, **per_site, meta=meta)
    graph.is_site_node  # noqa: B018  (computed on the graph, shared: a filtered site stays a station node)
    for name in _SHARED_PROPS:
        if name in graph.__dict__:
            view.__dict__[name] = graph.__dict__[name]
    src = graph.__dict__.get("_vega_planner_cache", {})
    shared = {k: v for k, v in src.items()
              if k in _SHARED_CACHES or (isinstance(k, tuple) and k and k[0] == "edges")}
    view.__dict__["_vega_planner_cache"] = shared
    return view


def infeasible_note(graph: RoadGraph, reason: str) -> str:
    """``reason`` of an infeasible trip on a filtered view, with what the filters left (unchanged otherwise)."""
    f = graph.meta.get("charger_filter")
    if not f:
        return reason
    words = describe(f)
    if f["sites"] == 0:
        only_plugs = set(f) - {"sites", "of"} == {"connectors"}
        head = (f"no charging site the car can plug into ({words}) is reachable: none of the {f['of']} sites of "
                f"the {graph.region} graph fits" if only_plugs else
                f"no charging site passing the charger filters ({words}) is reachable: none of the {f['of']} sites "
                f"of the {graph.region} graph passes")
        return f"{head}; {reason}" if reason else head
    note = f"only {f['sites']} of the {f['of']} charging sites pass the charger filters ({words})"
    return f"{reason}; {note}" if reason else note
