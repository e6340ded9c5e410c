"""Planners: exact (node, SoC-bin) A* and its time-optimal setting, Dijkstra + greedy charging, and the
shared :class:`~vega_core.planners.trip.Trip` result.

==========================  ===================================================================
module                      what
==========================  ===================================================================
``api``                     ``plan(graph, start, goal, planner=..., vehicle=..., options=...)``, ``plan_places``
``astar``                   ``astar`` / ``optimal`` planners, ``search``, ``SearchConfig``, ``teacher_actions``
``dijkstra_greedy``         ``dijkstra`` planner (shortest time + reactive charging), ``GreedyConfig``
``kernels``                 numba loops over the CSR arrays (A*, bounded Dijkstra)
``simulate``                edge model (time / energy / SoC per edge), continuous-SoC re-simulation -> Trip
``trip``                    ``Trip``, ``Step``, ``PlanOptions``; JSON / GeoJSON / GPX
``registry``                planner registry (``register_planner``, ``available_planners``)
``bench``, ``cli``          ``vega bench`` and ``vega plan``
``synthetic``               random graphs and real-graph cut-outs for tests
==========================  ===================================================================

Import submodules directly (``from vega_core.planners.api import plan``): this package imports nothing
heavy on purpose.
"""
