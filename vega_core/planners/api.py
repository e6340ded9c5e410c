"""The planning entry points used by the CLI, the benchmark, the explorer app and the RL code.

>>> from vega_core.planners.api import plan, plan_places
>>> trip = plan_places("fr", "Paris", "Toulouse", planner="astar")       # doctest: +SKIP
>>> trip = plan(graph, start_node, goal_node, planner="optimal")         # doctest: +SKIP
"""

from __future__ import annotations

from os import PathLike

from vega_core.energy.physics import VehicleParams
from vega_core.graph.road_graph import RoadGraph
from vega_core.planners.registry import get_planner
from vega_core.planners.simulate import check_endpoints
from vega_core.planners.trip import PlanOptions, Trip
from vega_core.vehicles.load import load_vehicle

#: a place farther than this from the nearest graph node is rejected, km
MAX_SNAP_KM = 50.0


def _vehicle(vehicle: VehicleParams | dict | str | None) -> VehicleParams:
    if isinstance(vehicle, VehicleParams):
        return vehicle
    if isinstance(vehicle, dict):
        return VehicleParams.from_dict(vehicle)
    if vehicle is not None and not isinstance(vehicle, (str, PathLike)):
        raise ValueError(f"vehicle must be a VehicleParams, a parameter dict, a preset name or a JSON file path, "
                         f"got {type(vehicle).__name__}")
    return load_vehicle(vehicle)


def _options(options) -> PlanOptions:
    if isinstance(options, PlanOptions):
        return options
    if isinstance(options, dict):
        try:
            return PlanOptions(**options)
        except TypeError as exc:
            raise ValueError(f"bad plan options {sorted(options)}: {exc}") from None
    raise ValueError(f"options must be a PlanOptions (or a dict of its fields), got {type(options).__name__}")


def plan(graph: RoadGraph, start_node: int, goal_node: int, planner: str = "astar",
         vehicle: VehicleParams | str | None = None, options: PlanOptions = PlanOptions()) -> Trip:
    """Plan one trip between two graph nodes with a registered planner.

    Parameters
    ----------
    graph : RoadGraph
    start_node, goal_node : int
        Graph node ids (must differ).
    planner : str
        ``"astar"``, ``"optimal"``, ``"dijkstra"`` or any registered planner (see ``registry``).
    vehicle : VehicleParams, preset name or JSON path, optional
        Default: the paper's PINO estimate (``model3-pino``).
    options : PlanOptions
        Initial SoC, reserve, arrival minimum, charge cap, per-stop overhead, site power, charger network
        (default: the realistic defaults; ``PlanOptions.paper()`` for the paper's setting).
    """
    info = get_planner(planner)
    check_endpoints(graph, int(start_node), int(goal_node))
    options = _options(options)
    check_charger_network(graph, options)
    return info.fn(graph, int(start_node), int(goal_node), _vehicle(vehicle), options)


def check_charger_network(graph: RoadGraph, options: PlanOptions) -> None:
    """Raise ``ValueError`` when ``options.chargers`` names another network than the one ``graph`` was built
    with (graphs without a recorded ``charger_source``, e.g. synthetic ones, are not checked)."""
    if options.chargers is None or "charger_source" not in graph.meta:
        return
    from vega_core.data.chargers import resolve_chargers

    want = resolve_chargers(graph.region if not graph.region.startswith("osm:") else "osm", options.chargers)
    have = graph.meta.get("charger_source")
    if want != have:
        raise ValueError(f"options ask for the {options.chargers} chargers ({want}) but the graph was built with "
                         f"{have}: load it with load_region({graph.region!r}, chargers={options.chargers!r})")


def resolve(graph: RoadGraph, text: str) -> tuple[int, str]:
    """A place name or ``"lat,lon"`` -> (nearest graph node, label). Raises ``ValueError``."""
    node, place = resolve_endpoint(graph, text)
    return node, place.label


def resolve_endpoint(graph: RoadGraph, text: str):
    """A place name or ``"lat,lon"`` -> (nearest graph node, :class:`vega_core.places.Place`), the place from
    the gazetteer of the graph's region (``place.note``: other places of that name). Raises ``ValueError``."""
    from vega_core.places import snap_place

    node, place = snap_place(graph, text, max_km=MAX_SNAP_KM)
    return int(node), place


def plan_places(region: str | RoadGraph, from_text: str, to_text: str, planner: str = "astar",
                vehicle: VehicleParams | str | None = None, options: PlanOptions = PlanOptions()) -> Trip:
    """Plan between two places (names or ``"lat,lon"``) of a region (``"us"``, ``"fr"``, ``"jp"``) or graph."""
    options = _options(options)
    if isinstance(region, RoadGraph):
        graph = region
    else:
        from vega_core.graph import load_region

        graph = load_region(region, chargers=options.chargers)
    a, pa = resolve_endpoint(graph, from_text)
    b, pb = resolve_endpoint(graph, to_text)
    if a == b:
        raise ValueError(f"{from_text!r} and {to_text!r} snap to the same graph node {a}: pick places farther apart")
    trip = plan(graph, a, b, planner, vehicle, options)
    label_endpoints(trip, pa, pb)
    return trip


def label_endpoints(trip: Trip, start_place, goal_place) -> None:
    """Set ``trip.start/goal["label"]`` (and ``["note"]`` where the gazetteer had one) from resolved places."""
    for end, p in ((trip.start, start_place), (trip.goal, goal_place)):
        end["label"] = p.label
        if p.note:
            end["note"] = p.note
