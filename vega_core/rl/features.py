"""Per-graph lookup tables and the 26-value observation of the VEGA MDP (paper Table II).

:class:`GraphTables` precomputes, once per (graph, vehicle), everything a rollout step needs, so that a
step is a handful of small numpy operations:

- padded out-neighbour and out-edge tables (``nbr``, ``nbr_edge``), degree per node;
- the scalar coordinate embedding ``phi(v) = (lat_norm + lon_norm) / 2`` with bounds from the graph;
- haversine distance from every node to its nearest charger node (KD-tree on the unit sphere);
- per-edge energy (kWh, :func:`vega_core.energy.physics.segment_energy_kwh`) and time (h);
- the largest strongly connected component (for sampling start/goal pairs).

:func:`raw_observation` returns the observation with the paper's definitions (km, %, flags);
:func:`normalise` maps it to the network input (fixed transform, no statistics).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numba import njit

from vega_core.energy.physics import CHARGE_CAP_PCT, CHARGE_STEP_PCT, VehicleParams
from vega_core.geo import EARTH_RADIUS_KM, haversine_km, unit_xyz

K_NEIGHBOURS = 8  #: candidate moves per node (paper K)
N_ACTIONS = K_NEIGHBOURS + 1  #: 8 moves + charge
CHARGE_ACTION = K_NEIGHBOURS  #: index of the charge action (paper a_chg = 8)
OBS_DIM = 26  #: observation size (paper Table II)
NEAR_GOAL_KM = 5.0  #: D_thresh, success radius and near-goal flag, km
NEAR_CHARGER_KM = 3.0  #: d_chg,thresh, km
CRITICAL_SOC_PCT = 15.0  #: critical-battery flag threshold, %
LOW_SOC_PCT = 25.0  #: low-battery flag upper threshold, %

#: names of the 26 observation entries, in order
OBS_NAMES: tuple[str, ...] = (
    "phi_current", "phi_goal", "dist_goal_km", "soc_pct", "charger_here", "progress", "e_avg_kwh_per_km",
    "critical_flag", "low_flag", "near_goal_flag", "near_charger_flag",
    "dist_charger_km", "charge_steps_remaining",
    *(f"nbr{k}_dist_goal_km" for k in range(K_NEIGHBOURS)),
    "curriculum_stage", "neighbour_count", "episode_progress", "session_start_soc_pct", "soc_margin_pct",
)
assert len(OBS_NAMES) == OBS_DIM
IDX = {n: i for i, n in enumerate(OBS_NAMES)}
NBR_SLICE = slice(IDX["nbr0_dist_goal_km"], IDX["nbr0_dist_goal_km"] + K_NEIGHBOURS)

#: the named extension of the ``"vehicle"`` observation (issue 15), slots 26..31 after the 26 of Table II:
#: what a policy needs to act for any car, site and reserve (:func:`vehicle_features`, ``EVRoutingEnv._extension``)
VEHICLE_OBS_NAMES: tuple[str, ...] = (
    "veh_kwh_per_100km",  # the car's flat-road consumption at V_REF_OBS_KMH, kWh/100 km
    "veh_range_km",  # usable battery / that consumption, km
    "veh_battery_kwh",  # usable battery B, kWh
    "veh_charge_min_10_80",  # minutes from 10 to 80 % on the car's own curve (no site limit)
    "site_min_next_step",  # minutes the next 5 % charge action takes here (site power and curve), 0 off a charger
    "reserve_pct",  # the floor the episode keeps (%): the reserve, + the longest folded access leg when deployed
)
#: observation sets: ``"table2"`` (the paper's 26 values) and ``"vehicle"`` (26 + :data:`VEHICLE_OBS_NAMES`)
OBS_SETS: dict[str, tuple[str, ...]] = {"table2": OBS_NAMES, "vehicle": OBS_NAMES + VEHICLE_OBS_NAMES}
V_REF_OBS_KMH = 100.0  #: reference speed of ``veh_kwh_per_100km``, km/h


def obs_dim(observation: str = "table2") -> int:
    """Width of an observation set (26 or 32)."""
    if observation not in OBS_SETS:
        raise ValueError(f"unknown observation set {observation!r}: use one of {', '.join(OBS_SETS)}")
    return len(OBS_SETS[observation])


def vehicle_features(vehicle: VehicleParams) -> np.ndarray:
    """(4,) float64 the per-car slots 26-29 of the ``"vehicle"`` observation: consumption at 100 km/h on a
    flat road (kWh/100 km, :func:`vega_core.energy.physics.segment_energy_kwh`), range at that speed (km),
    usable battery (kWh) and minutes from 10 to 80 % on the car's own curve (its DC maximum applies, no site
    limit; the paper's polynomial when the car has none)."""
    from vega_core.energy.charging import (
        DEFAULT_CHARGING_CURVE,
        capped_grid,
        soc_grid,
        tabulate,
        vehicle_curve,
    )
    from vega_core.energy.physics import segment_energy_kwh

    kwh_km = float(segment_energy_kwh(vehicle, 1.0, V_REF_OBS_KMH))
    curve = vehicle_curve(vehicle) or DEFAULT_CHARGING_CURVE
    grid = tabulate(curve)
    if vehicle.dc_max_kw:
        grid = capped_grid(grid, vehicle.battery_kwh, float(vehicle.dc_max_kw))
    s = soc_grid()
    minutes = float(np.interp(80.0, s, grid) - np.interp(10.0, s, grid))
    return np.array([100.0 * kwh_km, vehicle.battery_kwh / max(kwh_km, 1e-6), vehicle.battery_kwh, minutes])


@dataclass
class GraphTables:
    """Precomputed per-(graph, vehicle) arrays used by the environment and the policy planner.

    Attributes
    ----------
    lat_deg, lon_deg : (N,) float64   node coordinates, degrees
    phi : (N,) float64                scalar coordinate embedding in [0, 1]
    nbr : (N, Dmax) int32             out-neighbours, padded with -1
    nbr_edge : (N, Dmax) int64        edge ids of ``nbr``, padded with -1
    degree : (N,) int32               out-degree
    is_charger : (N,) bool            node hosts a charger
    dist_charger_km : (N,) float64    haversine distance to the nearest charger node, km (inf without chargers)
    edge_energy_kwh : (E,) float64    energy per edge at its speed limit, kWh (the planners' edge model,
                                      :func:`vega_core.planners.simulate.edge_model`: grade-aware on a graph
                                      with terrain; < 0 on a recovering descent)
    edge_peak_kwh : (E,) float64      the most energy an edge draws before any point inside it, kWh (None:
                                      equal to ``max(edge_energy_kwh, 0)``)
    edge_time_h : (E,) float64        travel time per edge, h
    edge_length_km : (E,) float64     edge length, km
    edge_speed_kmh : (E,) float64     edge speed, km/h
    median_edge_km : float            median edge length, km (scales N_max)
    giant : (M,) int64                road nodes of the largest strongly connected component (station nodes
                                      excluded: the pairs of training and benchmarks start and end on roads)
    battery_kwh : float               usable capacity B, kWh
    """

    lat_deg: np.ndarray
    lon_deg: np.ndarray
    phi: np.ndarray
    nbr: np.ndarray
    nbr_edge: np.ndarray
    degree: np.ndarray
    is_charger: np.ndarray
    dist_charger_km: np.ndarray
    edge_energy_kwh: np.ndarray
    edge_time_h: np.ndarray
    edge_length_km: np.ndarray
    edge_speed_kmh: np.ndarray
    median_edge_km: float
    giant: np.ndarray
    battery_kwh: float
    region: str = "?"
    indptr: np.ndarray | None = field(default=None, repr=False)
    indices: np.ndarray | None = field(default=None, repr=False)
    edge_peak_kwh: np.ndarray | None = field(default=None, repr=False)
    _giant_mask: np.ndarray | None = field(default=None, repr=False)
    _time_csr: object = field(default=None, repr=False)

    @cached_property
    def charger_nodes(self) -> np.ndarray:
        """(C',) int64 distinct charger nodes."""
        return np.flatnonzero(self.is_charger)

    @cached_property
    def edge_src(self) -> np.ndarray:
        """(E,) int64 tail node of each edge."""
        return np.repeat(np.arange(self.n_nodes, dtype=np.int64), self.degree)

    def time_to_goal(self, goal: int, stop_node: int = -1, stop_factor: float = np.inf) -> np.ndarray:
        """(N,) driving hours from every node to ``goal`` on the fastest path (inf beyond the bound).

        With ``stop_node`` the backward search stops once it is ``stop_factor`` times farther than that node.
        The search runs on the graph with its degree-2 chains contracted (:attr:`chains`, exact up to float
        round-off; ~3x faster on the US graph than the full-graph Dijkstra it replaced in issue 15).
        """
        return self.chains.time_to(int(goal), int(stop_node), float(stop_factor))

    @cached_property
    def chains(self):
        """The degree-2 chain contraction of the graph for :meth:`time_to_goal`
        (:class:`vega_core.graph.chains.Chains`; car-independent, shared by :meth:`for_vehicle`)."""
        from vega_core.graph.chains import Chains

        return Chains.build(self.indptr, self.indices, self.edge_time_h)

    def reachable_tree(self, node: int, avail_kwh: float) -> tuple[np.ndarray, np.ndarray]:
        """Fastest-path tree from ``node`` over nodes reachable with ``avail_kwh`` of energy.

        Returns ``(time_h, pedge)``: (N,) hours (inf unreachable) and the tree edge entering each node.
        """
        from vega_core.planners.kernels import dijkstra_kernel

        dist, _, pedge, _ = dijkstra_kernel(self.indptr, self.indices, self.edge_time_h, self.edge_energy_kwh,
                                            int(node), float(avail_kwh), self._no_targets, -1)
        return dist, pedge

    @cached_property
    def _no_targets(self) -> np.ndarray:
        return np.zeros(self.n_nodes, dtype=np.bool_)

    def time_csr(self):
        """scipy CSR matrix of edge travel times (h), built once."""
        if self._time_csr is None:
            from scipy.sparse import csr_matrix

            self._time_csr = csr_matrix((self.edge_time_h, self.indices, self.indptr),
                                        shape=(self.n_nodes, self.n_nodes))
        return self._time_csr

    @property
    def n_nodes(self) -> int:
        return int(self.lat_deg.shape[0])

    @property
    def giant_mask(self) -> np.ndarray:
        """(N,) bool membership of the largest strongly connected component."""
        if self._giant_mask is None:
            m = np.zeros(self.n_nodes, dtype=bool)
            m[self.giant] = True
            self._giant_mask = m
        return self._giant_mask

    @classmethod
    def build(cls, graph, vehicle: VehicleParams) -> GraphTables:
        """Build the tables for ``graph`` (a :class:`~vega_core.graph.road_graph.RoadGraph`) and ``vehicle``."""
        from scipy.sparse.csgraph import connected_components
        from scipy.spatial import cKDTree

        n = graph.n_nodes
        if n < 2 or graph.n_edges < 1:
            raise ValueError(f"graph {graph.region!r} has {n} nodes / {graph.n_edges} edges: too small for the MDP")
        lat = np.asarray(graph.lat_deg, dtype=np.float64)
        lon = np.asarray(graph.lon_deg, dtype=np.float64)
        lat_span = max(float(lat.max() - lat.min()), 1e-9)
        lon_span = max(float(lon.max() - lon.min()), 1e-9)
        phi = 0.5 * ((lat - lat.min()) / lat_span + (lon - lon.min()) / lon_span)

        indptr = np.asarray(graph.indptr, dtype=np.int64)
        deg = np.diff(indptr).astype(np.int32)
        dmax = max(int(deg.max()), 1)
        src = np.repeat(np.arange(n), deg)
        slot = np.arange(graph.n_edges) - indptr[src]
        nbr = np.full((n, dmax), -1, dtype=np.int32)
        nbr_edge = np.full((n, dmax), -1, dtype=np.int64)
        nbr[src, slot] = graph.indices
        nbr_edge[src, slot] = np.arange(graph.n_edges)

        is_chg = np.zeros(n, dtype=bool)
        is_chg[np.asarray(graph.charger_node, dtype=np.int64)] = True
        if is_chg.any():
            xyz = unit_xyz(lat, lon)
            chord, _ = cKDTree(xyz[is_chg]).query(xyz)
            d_chg = 2.0 * EARTH_RADIUS_KM * np.arcsin(np.clip(chord / 2.0, 0.0, 1.0))
            d_chg[is_chg] = 0.0
        else:
            d_chg = np.full(n, np.inf)

        from vega_core.planners.simulate import edge_model

        em = edge_model(graph, vehicle)
        length = np.asarray(graph.length_km, dtype=np.float64)
        speed = np.asarray(graph.speed_kmh, dtype=np.float64)
        _, labels = connected_components(graph.to_scipy(), directed=True, connection="strong")
        biggest = np.bincount(labels).argmax()
        giant = np.flatnonzero((labels == biggest) & ~graph.is_site_node)  # trips start and end on roads
        return cls(lat_deg=lat, lon_deg=lon, phi=phi, nbr=nbr, nbr_edge=nbr_edge, degree=deg, is_charger=is_chg,
                   dist_charger_km=d_chg, edge_energy_kwh=em.energy_kwh,
                   edge_peak_kwh=em.peak_pct * vehicle.battery_kwh / 100.0,
                   edge_time_h=length / speed, edge_length_km=length, edge_speed_kmh=speed,
                   median_edge_km=float(np.median(length)), giant=giant, battery_kwh=float(vehicle.battery_kwh),
                   region=graph.region, indptr=indptr, indices=np.asarray(graph.indices, dtype=np.int64))

    def for_vehicle(self, graph, vehicle: VehicleParams) -> GraphTables:
        """The tables of another car on the same ``graph``: new edge energies, peaks and battery; every
        topology array (and the cached reverse graph) shared with ``self``."""
        from dataclasses import replace

        from vega_core.planners.simulate import edge_model

        if graph.n_nodes != self.n_nodes or graph.n_edges != self.edge_time_h.shape[0]:
            raise ValueError("for_vehicle needs the graph these tables were built on")
        em = edge_model(graph, vehicle)
        out = replace(self, edge_energy_kwh=em.energy_kwh, edge_peak_kwh=em.peak_pct * vehicle.battery_kwh / 100.0,
                      battery_kwh=float(vehicle.battery_kwh))
        for k in ("charger_nodes", "edge_src", "_no_targets", "chains"):  # car-independent cached
            if k in self.__dict__:
                out.__dict__[k] = self.__dict__[k]
        return out

    # ------------------------------------------------------------------ per-step helpers
    def dist_km(self, node, goal: int):
        """Haversine distance from ``node`` (int or array) to ``goal``, km."""
        return haversine_km(self.lat_deg[node], self.lon_deg[node], self.lat_deg[goal], self.lon_deg[goal])

    def candidates(self, node: int, goal: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """The K = 8 candidate moves at ``node``, ranked by the neighbour's haversine distance to ``goal``.

        Returns
        -------
        nodes : (8,) int64    neighbour nodes, -1 in padded slots
        edges : (8,) int64    edge ids, -1 in padded slots
        dists : (8,) float64  neighbour distance to goal, km (padded slots: ``D_t`` of ``node``)
        count : int           number of real candidates, ``min(8, degree)``
        """
        d = int(self.degree[node])
        nodes = np.full(K_NEIGHBOURS, -1, dtype=np.int64)
        edges = np.full(K_NEIGHBOURS, -1, dtype=np.int64)
        dists = np.full(K_NEIGHBOURS, float(self.dist_km(node, goal)))
        if d:
            nb = self.nbr[node, :d]
            dd = self.dist_km(nb, goal)
            order = np.argsort(dd, kind="stable")[:K_NEIGHBOURS]
            c = order.shape[0]
            nodes[:c] = nb[order]
            edges[:c] = self.nbr_edge[node, :d][order]
            dists[:c] = dd[order]
            return nodes, edges, dists, c
        return nodes, edges, dists, 0

    def n_max(self, d0_km: float, factor: float = 3.0, min_steps: int = 64) -> int:
        """Step limit N_max for a route of straight-line length ``d0_km``.

        ``factor * D_0 / median_edge_km`` moves plus room for charging (16 charge actions per ~250 km of range),
        at least ``min_steps``.
        """
        moves = factor * d0_km / max(self.median_edge_km, 1e-3)
        charges = 16.0 * math.ceil(d0_km / 250.0)
        return int(max(min_steps, math.ceil(moves + charges)))


def curriculum_stage_for(d0_km: float, stages_km: tuple[float, ...] = (10, 25, 50, 100, 200, 300)) -> int:
    """Curriculum stage (1-based) whose distance is nearest ``d0_km``; beyond the last stage: ``len+1``."""
    if d0_km > stages_km[-1] * 1.25:
        return len(stages_km) + 1
    return int(np.argmin(np.abs(np.asarray(stages_km) - d0_km))) + 1


def raw_observation(tables: GraphTables, node: int, goal: int, soc_pct: float, d0_km: float,
                    energy_kwh: float, dist_km: float, stage: int, t: int, n_max: int,
                    session_start_soc_pct: float, cand_dists: np.ndarray, cand_count: int,
                    cap_pct: float = CHARGE_CAP_PCT, need_next_pct: float | None = None,
                    need_path_pct: float | None = None, extension: np.ndarray | None = None) -> np.ndarray:
    """The 26 observation values with the paper's definitions (Table II, eq. obs_defs).

    Parameters
    ----------
    node, goal : int            current node v_t and goal g
    soc_pct : float             b_t, %
    d0_km : float               D_0, initial haversine start-goal distance, km
    energy_kwh, dist_km : float energy used and distance driven so far (for E_avg), kWh and km
    stage : int                 curriculum stage s
    t, n_max : int              step index and step limit
    session_start_soc_pct : float  b_start: SoC when the current / last charge session began
    cand_dists : (8,) float     candidate neighbour distances to goal (padded with D_t), km
    cand_count : int            number of real candidates
    cap_pct : float             b_max, %
    need_next_pct, need_path_pct : float, optional
        Charge-stop features of the ``"extended-need"`` action set (``EVRoutingEnv.need_ahead``): when given,
        slot 12 holds ``need_next_pct / 5`` (charge steps needed to reach the nearest charger ahead, instead of
        the steps left to the cap, which is redundant with ``b_t``) and slot 25 ``need_path_pct`` (SoC needed
        to reach the next charger on the fastest path, instead of ``b_t - 15``, also redundant). The
        dimension stays 26.

    Returns
    -------
    (26,) float64
    """
    d_t = float(tables.dist_km(node, goal))
    d_chg = float(tables.dist_charger_km[node])
    x = np.empty(OBS_DIM + (0 if extension is None else len(extension)), dtype=np.float64)
    x[0] = tables.phi[node]
    x[1] = tables.phi[goal]
    x[2] = d_t
    x[3] = soc_pct
    x[4] = float(tables.is_charger[node])
    x[5] = 1.0 - d_t / d0_km if d0_km > 0 else 1.0
    x[6] = energy_kwh / dist_km if dist_km > 0 else 0.0
    x[7] = float(soc_pct < CRITICAL_SOC_PCT)
    x[8] = float(CRITICAL_SOC_PCT <= soc_pct < LOW_SOC_PCT)
    x[9] = float(d_t < NEAR_GOAL_KM)
    x[10] = float(d_chg < NEAR_CHARGER_KM)
    x[11] = d_chg
    x[12] = math.ceil(max(0.0, cap_pct - soc_pct) / CHARGE_STEP_PCT - 1e-9)
    x[NBR_SLICE] = cand_dists
    x[21] = stage
    x[22] = cand_count
    x[23] = t / n_max
    x[24] = session_start_soc_pct
    x[25] = max(0.0, soc_pct - CRITICAL_SOC_PCT)
    if need_next_pct is not None:
        x[12] = need_next_pct / CHARGE_STEP_PCT
    if need_path_pct is not None:
        x[25] = need_path_pct
    if extension is not None:
        x[OBS_DIM:] = extension
    return x


@njit(cache=True, nogil=True)
def need_ahead_pct(indptr, indices, edge_time_h, edge_energy_kwh, t2g, is_charger, node, goal, battery_kwh,
                   max_pct=100.0):
    """SoC (%) needed to reach the next charger and the goal along the fastest path from ``node``.

    The path follows ``argmin_e (time(e) + t2g[head(e)])`` (the backward-Dijkstra tree of the "network"
    ranking). "Needed" is the largest energy drawn on the way (regeneration included), as % of the battery.
    The next charger excludes ``node`` itself; the goal counts as one. Both values are capped at ``max_pct``
    (also where the path leaves the bounded search). Returns ``(need_next_pct, need_goal_pct)``.
    """
    cap_kwh = max_pct / 100.0 * battery_kwh
    u = node
    acc = 0.0
    peak = 0.0
    nxt = -1.0
    for _ in range(200000):
        if u == goal:
            if nxt < 0.0:
                nxt = peak
            return min(nxt, cap_kwh) / battery_kwh * 100.0, min(peak, cap_kwh) / battery_kwh * 100.0
        best = -1
        bt = np.inf
        for e in range(indptr[u], indptr[u + 1]):
            c = edge_time_h[e] + t2g[indices[e]]
            if c < bt:
                bt = c
                best = e
        if best < 0 or not np.isfinite(bt):
            break
        acc += edge_energy_kwh[best]
        if acc > peak:
            peak = acc
        u = indices[best]
        if nxt < 0.0 and is_charger[u]:
            nxt = peak
        if peak >= cap_kwh:
            break
    if nxt < 0.0:
        nxt = cap_kwh
    return min(nxt, cap_kwh) / battery_kwh * 100.0, max_pct


@njit(cache=True, nogil=True)
def rank_neighbours(nbr_row, edge_row, degree, t2g, edge_time_h, node, d_t, k_max, v_ref_kmh):
    """The network ranking of the moves at ``node`` (``EVRoutingEnv`` with ``ranking="network"``): the out-neighbours
    ``nbr_row[:degree]`` (edges ``edge_row``) sorted by the exact time to the goal through them (``t2g[v]`` + the
    edge's hours, stable), the first ``k_max``; their "distance to goal" slot is ``d_t`` plus the extra time over
    the best route in km at ``v_ref_kmh`` (clipped to [0, 1000] km, 1000 where the goal is out of reach).
    Returns ``(nodes, edges, dists, count)`` padded with -1 / -1 / ``d_t``."""
    nodes = np.full(k_max, -1, np.int64)
    edges = np.full(k_max, -1, np.int64)
    dists = np.full(k_max, d_t)
    if degree == 0:
        return nodes, edges, dists, 0
    via = np.empty(degree)
    for i in range(degree):
        via[i] = t2g[nbr_row[i]] + edge_time_h[edge_row[i]]
    order = np.argsort(via, kind="mergesort")
    c = min(degree, k_max)
    best = t2g[node] if np.isfinite(t2g[node]) else via[order[0]]
    for j in range(c):
        i = order[j]
        nodes[j] = nbr_row[i]
        edges[j] = edge_row[i]
        extra = v_ref_kmh * (via[i] - best) if np.isfinite(via[i]) else 1000.0
        dists[j] = d_t + min(max(extra, 0.0), 1000.0)
    return nodes, edges, dists, c


@njit(cache=True, nogil=True)
def reduced_times(indptr, indices, edge_time_h, t2g, beyond_h=1e3):
    """(E,) float64 reduced edge times ``max(0, time(e) + T(head) - T(tail))`` for the exact times to the goal
    ``t2g`` (N,) (h; ``beyond_h`` where the bounded backward search did not reach): Dijkstra on them settles
    nodes in order of time-from-here plus time-to-goal, as A* with an exact heuristic. One pass over the edges."""
    n = indptr.shape[0] - 1
    out = np.empty(edge_time_h.shape[0])
    for u in range(n):
        tu = t2g[u] if np.isfinite(t2g[u]) else beyond_h
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            tv = t2g[v] if np.isfinite(t2g[v]) else beyond_h
            r = edge_time_h[e] + tv - tu
            out[e] = r if r > 0.0 else 0.0
    return out


@njit(cache=True, nogil=True)
def first_target_kwh(indptr, indices, weight, energy, detour, source, target_mask, budget_kwh, detour_budget,
                     dist, acc, det, touched):
    """Energy (kWh) along the least-``weight`` path from ``source`` to the first settled ``target_mask`` node
    (``source`` itself excluded), exploring only nodes reached within ``budget_kwh`` of energy and
    ``detour_budget`` of accumulated ``detour`` (per-edge, e.g. reduced times); ``inf`` when none.

    ``dist`` / ``acc`` / ``det`` are (N,) workspaces filled with ``inf`` and ``touched`` an (N,) int64 buffer;
    the touched entries are reset to ``inf`` on return, so a call costs only the explored part of the graph.
    """
    n_t = 0
    dist[source] = 0.0
    acc[source] = 0.0
    det[source] = 0.0
    touched[n_t] = source
    n_t += 1
    heap = [(0.0, np.int64(source))]
    out = np.inf
    while len(heap) > 0:
        item = heapq.heappop(heap)
        d, u = item[0], item[1]
        if d > dist[u]:
            continue
        if u != source and target_mask[u]:
            out = acc[u]
            break
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            a = acc[u] + energy[e]
            dd = det[u] + detour[e]
            if a > budget_kwh or dd > detour_budget:
                continue
            nd = d + weight[e]
            if nd < dist[v]:
                if dist[v] == np.inf and n_t < touched.shape[0]:
                    touched[n_t] = v
                    n_t += 1
                dist[v] = nd
                acc[v] = a
                det[v] = dd
                heapq.heappush(heap, (nd, np.int64(v)))
    for i in range(n_t):
        dist[touched[i]] = np.inf
        acc[touched[i]] = np.inf
        det[touched[i]] = np.inf
    return out


#: divisors of the slots :func:`normalise` scales (1: kept as is; the others are overwritten there)
_NORM_DIVISORS = np.array([1.0, 1.0, 1.0, 100.0, 1.0, 1.0, 0.2, 1.0, 1.0, 1.0, 1.0, 1.0, 16.0]
                          + [1.0] * 8 + [7.0, 8.0, 1.0, 100.0, 100.0]
                          + [20.0, 500.0, 100.0, 60.0, 1.0, 100.0])


def normalise(x: np.ndarray) -> np.ndarray:
    """Network input from raw observations (fixed transform, keeps shape ``(..., 26)`` or ``(..., 32)``, float32).

    Distances are log-compressed; neighbour distances become the change in distance to goal relative to
    ``D_t`` (km / 5, clipped to [-3, 3]), which is what ranks the moves; SoC-like values are divided by 100.
    The ``"vehicle"`` slots: consumption / 20 kWh/100 km, range / 500 km, battery / 100 kWh, minutes 10-80 % / 60,
    next-step minutes / 10 (clipped at 3), reserve / 100.
    """
    x = np.asarray(x, dtype=np.float64)
    w = x.shape[-1]
    if w not in (OBS_DIM, len(OBS_SETS["vehicle"])):
        raise ValueError(f"observations have {w} values; expected {OBS_DIM} or {len(OBS_SETS['vehicle'])}")
    y = x / _NORM_DIVISORS[:w]  # the slots that are a plain scale (divisor 1: unchanged)
    y[..., 2] = np.log1p(x[..., 2]) / 8.0
    y[..., 5] = np.clip(x[..., 5], -2.0, 1.0)
    y[..., 11] = np.log1p(np.minimum(x[..., 11], 1e4)) / 5.0
    y[..., NBR_SLICE] = np.clip((x[..., NBR_SLICE] - x[..., 2:3]) / 5.0, -3.0, 3.0)
    if w > OBS_DIM:
        y[..., 30] = np.minimum(x[..., 30] / 10.0, 3.0)
    return y.astype(np.float32)
