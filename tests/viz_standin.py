"""Test-only stand-ins for the explorer tests: a small synthetic graph, a projection and a toy planner.

Used *in addition to* the real data (the real ``fr`` graph and planners are used when they exist), so the
explorer's callbacks can be tested even where the graph or planner modules are not available.
"""

from __future__ import annotations

import numpy as np
from pyproj import Transformer

from vega_core.graph.road_graph import RoadGraph
from vega_core.planners.trip import Step, Trip, endpoint


class LaeaProjection:
    """Lambert azimuthal equal-area projection centred on a point (metres, north up)."""

    def __init__(self, lat0: float, lon0: float) -> None:
        crs = f"+proj=laea +lat_0={lat0} +lon_0={lon0} +datum=WGS84 +units=m"
        self._fwd = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        self._inv = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)

    def forward(self, lat_deg, lon_deg):
        return self._fwd.transform(lon_deg, lat_deg)

    def inverse(self, x_m, y_m):
        lon, lat = self._inv.transform(x_m, y_m)
        return lat, lon


def grid_graph(region: str = "fr", n: int = 12, lat=(43.3, 49.0), lon=(-1.0, 5.0)) -> RoadGraph:
    """An ``n x n`` grid of two-way roads over a lat/lon box, motorways on the middle row and column."""
    la, lo = np.meshgrid(np.linspace(*lat, n), np.linspace(*lon, n), indexing="ij")
    lat_deg, lon_deg = la.ravel(), lo.ravel()
    idx = np.arange(n * n).reshape(n, n)
    pairs = [(idx[i, j], idx[i, j + 1]) for i in range(n) for j in range(n - 1)]
    pairs += [(idx[i, j], idx[i + 1, j]) for i in range(n - 1) for j in range(n)]
    u = np.array([a for a, b in pairs] + [b for a, b in pairs])
    v = np.array([b for a, b in pairs] + [a for a, b in pairs])
    mid = n // 2
    cls = np.array([0 if (a // n == b // n == mid) or (a % n == b % n == mid) else 1 for a, b in zip(u, v, strict=True)])
    order = np.lexsort((v, u))
    u, v, cls = u[order], v[order], cls[order]
    from vega_core.geo import haversine_km

    length = haversine_km(lat_deg[u], lon_deg[u], lat_deg[v], lon_deg[v])
    indptr = np.concatenate([[0], np.cumsum(np.bincount(u, minlength=n * n))])
    ch = idx[1::3, 1::3].ravel().astype(np.int32)
    return RoadGraph(region=region, lat_deg=lat_deg, lon_deg=lon_deg, indptr=indptr.astype(np.int64),
                     indices=v.astype(np.int32), length_km=length, speed_kmh=np.where(cls == 0, 130.0, 80.0)
                     .astype(np.float32), road_class=cls.astype(np.int8), charger_node=ch,
                     charger_lat_deg=lat_deg[ch], charger_lon_deg=lon_deg[ch],
                     charger_stalls=np.full(ch.size, 8, np.int32), charger_kw=np.full(ch.size, 250, np.float32),
                     charger_name=[f"SC {i}" for i in range(ch.size)],
                     meta={"road_classes": ["motorway", "primary"]})


def toy_planner(name: str, weight: str = "length", kwh_per_km: float = 0.16):
    """A planner ``fn(graph, start, goal, vehicle, options) -> Trip``: shortest path, charging to the cap
    at a charger node whenever the next edge would drop SoC below 10 %."""
    from scipy.sparse.csgraph import dijkstra

    def plan(graph, start, goal, vehicle, options):
        w = graph.length_km if weight == "length" else graph.travel_time_h
        _, pred = dijkstra(graph.to_scipy(w), indices=start, return_predecessors=True)
        if pred[goal] < 0 and goal != start:
            return Trip(name, graph.region, vehicle.to_dict(), False, endpoint(graph, start),
                        endpoint(graph, goal), options.initial_soc_pct, reason="goal unreachable")
        path = [goal]
        while path[-1] != start:
            path.append(int(pred[path[-1]]))
        path = path[::-1]
        soc = options.initial_soc_pct
        steps = []
        for a, b in zip(path[:-1], path[1:], strict=False):
            e = graph.indptr[a] + int(np.nonzero(graph.indices[graph.indptr[a]:graph.indptr[a + 1]] == b)[0][0])
            d, sp = float(graph.length_km[e]), float(graph.speed_kmh[e])
            de = d * kwh_per_km
            while graph.is_charger[a] and soc - 100 * de / vehicle.battery_kwh < 40 and soc < options.charge_cap_pct:
                soc = min(options.charge_cap_pct, soc + 5.0)
                steps.append(Step("charge", a, float(graph.lat_deg[a]), float(graph.lon_deg[a]), 0, 0, 0,
                                  0.1, soc))
            soc -= 100 * de / vehicle.battery_kwh
            steps.append(Step("move", b, float(graph.lat_deg[b]), float(graph.lon_deg[b]), d, sp, de, d / sp, soc))
        names = {int(n): graph.charger_label(n) for n in graph.charger_node}
        return Trip(name, graph.region, vehicle.to_dict(), True, endpoint(graph, start), endpoint(graph, goal),
                    options.initial_soc_pct, steps, 0.0, charger_names=names)

    return plan


def ws_tab(port: int, path: str = "/"):
    """A minimal viser tab over a real websocket on 127.0.0.1: connects to ``path`` and sends a first camera pose
    (viser then counts it as a connected client and the explorer opens its session)."""
    import msgspec
    import viser
    from viser import _messages
    from websockets.sync.client import connect

    ws = connect(f"ws://127.0.0.1:{port}{path}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None,
                 open_timeout=10)
    cam = _messages.ViewerCameraMessage((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 10.0), 1.0, 0.01, 1000.0, 480, 640,
                                        (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    ws.send(msgspec.msgpack.encode({"type": "ViewerCameraMessage", **cam.as_serializable_dict()}))
    return ws
