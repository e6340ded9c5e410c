"""The speeds a trip drives: the graph's edge speeds scaled by a driver's factor and capped at the most they drive.

``PlanOptions.speed_factor`` (ABRP's "speed factor": 1.0 drives the graph's speeds, 0.9 ten per cent slower
everywhere, 1.1 faster) and ``PlanOptions.max_speed_kmh`` (a driver who never drives faster, e.g. 110 on a 130
km/h autoroute) give each edge ``min(speed x factor, max)``. Time and energy both follow: every planner, the edge
model (:func:`vega_core.planners.simulate.edge_model`), the policy's features and the trip's steps read the edge
speeds of the graph they are given, and :func:`vega_core.planners.simulate.conditions` gives them this view.
"""

from __future__ import annotations

import numpy as np

from vega_core.planners.options import MAX_SPEED_RANGE_KMH, SPEED_FACTOR_RANGE  # noqa: F401  (the ranges' home)

#: views kept per graph (each holds one speed array)
_KEEP = 4


def speed_view(graph, factor: float = 1.0, max_kmh: float | None = None):
    """``graph`` with edge speeds ``min(speed_kmh x factor, max_kmh)`` (km/h); the graph itself for 1.0 and no cap
    (or a cap above every speed). Cached on the graph (the same object for the same speeds, so its planner caches
    persist); ``meta["speed_view"]`` records the factor and the cap."""
    factor = float(factor)
    cap = None if max_kmh is None else float(max_kmh)
    speeds = np.asarray(graph.speed_kmh, np.float64)
    if factor == 1.0 and (cap is None or cap >= float(speeds.max(initial=0.0))):
        return graph
    c = graph.__dict__.setdefault("_vega_planner_cache", {})
    key = ("speed_view", factor, cap)
    if key not in c:
        from dataclasses import replace

        for k in [k for k in c if isinstance(k, tuple) and k[0] == "speed_view"][: -(_KEEP - 1)]:
            c.pop(k)
        new = speeds * factor
        if cap is not None:
            new = np.minimum(new, cap)
        c[key] = replace(graph, speed_kmh=new.astype(graph.speed_kmh.dtype),
                         meta={**graph.meta, "speed_view": {"speed_factor": factor, "max_speed_kmh": cap}})
    return c[key]
