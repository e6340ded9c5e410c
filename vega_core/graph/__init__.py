"""Road graphs: the :class:`RoadGraph` container (CSR arrays) and region building/caching."""

from vega_core.graph.road_graph import RoadGraph

__all__ = ["RoadGraph"]
