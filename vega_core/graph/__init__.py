"""Road graphs: the :class:`RoadGraph` container (CSR arrays), region building/caching and a region's projection.

A place on a graph (``snap_place``, ``resolve_place``) is :mod:`vega_core.places` (above this package)."""

from vega_core.graph.build import REGIONS, build_region, load_region
from vega_core.graph.projection import region_projection
from vega_core.graph.road_graph import GraphCacheError, RoadGraph

__all__ = ["REGIONS", "GraphCacheError", "RoadGraph", "build_region", "load_region", "region_projection"]
