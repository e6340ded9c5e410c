"""The metric projection of a region (a region key or its graph). An ``osm:PATH`` key has no fixed CRS: its graph
is loaded for the bbox, so this lives in the graph layer, above :mod:`vega_core.geo` (which holds the
projections themselves and imports nothing of ``vega_core``)."""

from __future__ import annotations

from vega_core.geo import REGION_CRS, Projection, local_projection


def region_projection(region_or_graph) -> Projection:
    """The metric projection of a region key (``"us"``, ``"fr"``, ``"jp"``, ``"osm:PATH"``) or a RoadGraph.

    Raises
    ------
    ValueError
        for an unknown region key.
    """
    if isinstance(region_or_graph, str):
        region = region_or_graph.strip().lower()
        if region in REGION_CRS:
            return Projection(REGION_CRS[region], region)
        if region.startswith("osm:"):
            from vega_core.graph.build import load_region

            return region_projection(load_region(region_or_graph.strip()))
        raise ValueError(f"no projection for region {region_or_graph!r}; use one of "
                         f"{', '.join(REGION_CRS)} or osm:PATH")
    g = region_or_graph
    region = str(getattr(g, "region", ""))
    if region in REGION_CRS:
        return Projection(REGION_CRS[region], region)
    bb = g.bbox
    return local_projection(0.5 * (bb[0] + bb[2]), 0.5 * (bb[1] + bb[3]), region or "local")
