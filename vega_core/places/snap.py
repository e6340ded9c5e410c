"""A place on a road graph: a name or ``"lat,lon"`` resolved in the graph's region and snapped to its nearest road
node (:func:`snap_place`, :func:`resolve_place`), and :func:`parse_place` (a name or ``"lat,lon"`` to a point).

These need a whole region (its gazetteer, its graph), so they live here, above :mod:`vega_core.graph`: the graph
layer does not import places. The graph is used through its own methods (``nearest_node``, ``bbox``), not
imported."""

from __future__ import annotations

from typing import TYPE_CHECKING

from vega_core.places.gazetteer import FIXED_REGIONS, REGION_ALIASES
from vega_core.places.resolver import PlaceNotFoundError, resolve

if TYPE_CHECKING:
    from vega_core.graph.road_graph import RoadGraph


def parse_place(text: str, region: str | None = None, bbox=None) -> tuple[float, float, str]:
    """Resolve ``text`` (a place name or ``"lat,lon"``) to ``(lat_deg, lon_deg, label)``.

    Names come from the gazetteer (:func:`vega_core.places.resolve`): every populated place of ``region``
    (``"us"``, ``"fr"``, ``"jp"``, ``"osm:PATH"`` with its graph's ``bbox``), or of us, fr and jp together when
    ``region`` is None (the ambiguity rule then applies across the three). ``"Salina, KS"`` picks one of
    several; ``"SF"``, ``"NYC"``, ``"NY"`` are the benchmark aliases.

    Raises
    ------
    ValueError
        for an unknown or ambiguous name (the message lists candidates), or malformed / out-of-range
        coordinates.
    """
    p = resolve(text, region, bbox=bbox)
    return p.lat, p.lon, p.label


def snap_place(graph: RoadGraph, text: str, max_km: float = 50.0):
    """Resolve a place name or ``"lat,lon"`` in the graph's region and snap it to the nearest road node.

    The name is looked up in the gazetteer of ``graph.region`` (:func:`vega_core.places.resolve`; ``osm:`` and
    other regions by the graph's bbox). A name of another region (``"Tokyo"`` on the fr graph) is still found
    when it lies within ``max_km`` of a road of the graph, else refused.

    Returns
    -------
    (node, place) : (int, vega_core.places.Place)
        ``place.label`` is the display label, ``place.note`` says which other places share the name.

    Raises
    ------
    ValueError
        for an unknown or ambiguous place, malformed coordinates, or a point farther than ``max_km`` from
        every node.
    """
    region = str(getattr(graph, "region", "") or "")
    r = region.strip().lower()
    fixed = REGION_ALIASES.get(r, r) in FIXED_REGIONS
    try:
        place = resolve(text, region, bbox=None) if fixed else resolve(text, None, bbox=graph.bbox)
    except PlaceNotFoundError as exc:
        try:
            place = resolve(text, None)
        except ValueError:
            raise exc from None
        node, km = graph.nearest_node(place.lat, place.lon)
        if km > max_km:
            raise ValueError(f"unknown place {text!r} in region {region!r}: {place.label} ({place.country}, "
                             f"{place.lat:.4f},{place.lon:.4f}) is {km:,.0f} km from the nearest road of the "
                             f"region (limit {max_km:g} km): is it inside the region?") from None
        return int(node), place
    node, _ = graph.nearest_node(place.lat, place.lon, max_km=max_km)
    return int(node), place


def resolve_place(graph: RoadGraph, text: str, max_km: float = 50.0) -> tuple[int, str]:
    """Graph node nearest a named place or ``"lat,lon"``, and the place's label (see :func:`snap_place`).

    Raises
    ------
    ValueError
        for an unknown or ambiguous place, malformed coordinates, or a point farther than ``max_km`` from
        every node.
    """
    node, place = snap_place(graph, text, max_km)
    return node, place.label
