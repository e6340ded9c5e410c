"""VEGA core: data, road graphs, physics energy model, PINO estimator, planners and the RL agent.

Package map
-----------
- :mod:`vega_core.data`      sources (public origins, ``VEGA_MIRROR``), Travel Mapping / OSM / charger readers
- :mod:`vega_core.graph`     :class:`~vega_core.graph.road_graph.RoadGraph` (CSR arrays), building and caching
- :mod:`vega_core.geo`       haversine, benchmark endpoints, per-region projections
- :mod:`vega_core.places`    place gazetteer (GeoNames) and resolver: names -> points, points -> names
- :mod:`vega_core.energy`    vehicle parameters, battery-power and segment-energy equations, charging curves
- :mod:`vega_core.planners`  energy-aware A*, time-optimal search, Dijkstra + greedy charging, :class:`Trip`
- :mod:`vega_core.pino`      physics-informed neural operator for vehicle parameters
- :mod:`vega_core.rl`        charge-aware routing MDP, behaviour cloning and PPO
- :mod:`vega_core.cli`       the ``vega`` command
"""

__version__ = "0.1.0"
#: the region names every ``--region`` help lists (``vega_core.graph.build.REGIONS`` plus OSM files)
REGION_NAMES = "us, us-core, fr, jp, jp-mlit or osm:PATH"
