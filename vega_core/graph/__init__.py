"""Road graphs: the :class:`RoadGraph` container (CSR arrays) and region building/caching."""

from vega_core.graph.build import REGIONS, build_region, load_region, resolve_place, snap_place
from vega_core.graph.road_graph import GraphCacheError, RoadGraph

__all__ = ["REGIONS", "GraphCacheError", "RoadGraph", "build_region", "load_region", "resolve_place",
           "snap_place"]
