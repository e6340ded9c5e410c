"""The policy's view of a graph with stations as nodes: each station folded onto its road attach point.

The graphs of VEGA put every charging site on its own node, joined to the road by two access legs
(:mod:`vega_core.graph.stations`). The learned policy was trained, as in the paper, on graphs whose chargers
sit on road nodes: its observation (Table II: ``charger_here``, ``dist_charger_km``, the neighbour distances)
and its charge action mean "charge at this node". :func:`fold_stations` gives it that view without changing
the plan a driver follows:

- the folded graph has the road nodes and road edges only (site nodes and legs removed), and marks each
  attach point ``P`` as a charger with the site's name, stalls and power;
- where several sites attach at one ``P``, the folded charger is the one with the highest power under the
  trip's options (each site's own power, or one curve for all: then the shortest leg), ties by the shorter
  leg;
- :meth:`FoldedStations.unfold` turns the policy's actions on the folded graph (folded edge ids and
  charge actions) back into actions on the real graph: a stop at ``P`` becomes ``P -> site`` (the access leg),
  the charge actions at the site, and ``site -> P``. The shared simulator then re-simulates the real trip,
  legs included, so every number of the Trip is the real graph's.

The environment accounts for the legs while it rolls out (``EVRoutingEnv(site_legs=...)``): a stop's first
charge action drives the leg out (its energy and time) and the first move after a stop drives it back.
Graphs without site nodes (synthetic ones, chargers on road nodes) fold to themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vega_core.graph.road_graph import RoadGraph


@dataclass
class FoldedStations:
    """A folded graph and the maps back to the real one.

    Attributes
    ----------
    graph : RoadGraph            the folded graph (road nodes and edges only; chargers at attach points)
    node_of : (Nf,) int64        real node id of each folded node
    edge_of : (Ef,) int64        real edge id of each folded edge
    leg_out : (Nf,) int64        real edge ``P -> site`` of the folded charger at P (-1: none, or no legs)
    leg_in : (Nf,) int64         real edge ``site -> P`` (-1: none)
    identity : bool              the real graph has no site nodes (nothing folded)
    """

    graph: RoadGraph
    node_of: np.ndarray
    edge_of: np.ndarray
    leg_out: np.ndarray
    leg_in: np.ndarray
    identity: bool

    @classmethod
    def unfolded(cls, graph: RoadGraph) -> FoldedStations:
        """The identity view of ``graph`` (nothing folded)."""
        n = graph.n_nodes
        return cls(graph, np.arange(n, dtype=np.int64), np.arange(graph.n_edges, dtype=np.int64),
                   np.full(n, -1, np.int64), np.full(n, -1, np.int64), True)

    def folded_node(self, node: int) -> int:
        """The folded id of real road node ``node``; ``ValueError`` for a station node."""
        if self.identity:
            return int(node)
        k = int(np.searchsorted(self.node_of, int(node)))
        if k >= self.node_of.size or self.node_of[k] != int(node):
            raise ValueError(f"node {node} is a charging-site node: start and goal must be road nodes")
        return k

    def unfold(self, actions: list[int], start: int, charge: int) -> list[int]:
        """Real-graph actions of folded ``actions`` (folded edge ids >= 0, ``charge`` codes) from folded
        node ``start``."""
        if self.identity:
            return list(actions)
        out: list[int] = []
        node = int(start)
        at_site = False
        fg = self.graph
        for a in actions:
            if a == charge:
                if not at_site and self.leg_out[node] >= 0:
                    out.append(int(self.leg_out[node]))
                    at_site = True
                out.append(charge)
                continue
            if at_site:
                out.append(int(self.leg_in[node]))
                at_site = False
            out.append(int(self.edge_of[a]))
            node = int(fg.indices[a])
        if at_site:
            out.append(int(self.leg_in[node]))
        return out

    def leg_tables(self, energy_kwh: np.ndarray, time_h: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                               np.ndarray, np.ndarray]:
        """``(out_kwh, out_h, in_kwh, in_h)`` (Nf,) of each folded charger's legs from the real graph's edge
        energy (kWh) and time (h); zeros where there is no leg."""
        res = []
        for leg in (self.leg_out, self.leg_in):
            ok = leg >= 0
            e = np.zeros(leg.shape[0])
            t = np.zeros(leg.shape[0])
            e[ok] = energy_kwh[leg[ok]]
            t[ok] = time_h[leg[ok]]
            res += [e, t]
        return res[0], res[1], res[2], res[3]


def fold_stations(graph: RoadGraph, site_kw_cap: np.ndarray | None = None) -> FoldedStations:
    """Fold every site node of ``graph`` onto its attach point (see the module docstring).

    Parameters
    ----------
    graph : RoadGraph
        A graph with stations as nodes (or without: then the identity view).
    site_kw_cap : (N,) float, optional
        Effective charging power of each real node under the trip's options, kW (``inf``: uncapped); picks
        the folded charger where several sites share an attach point. None: all equal (shortest leg wins).
    """
    site = graph.is_site_node
    n = graph.n_nodes
    if not site.any():
        return FoldedStations.unfolded(graph)
    road = np.flatnonzero(~site)
    new_id = np.full(n, -1, np.int64)
    new_id[road] = np.arange(road.size)
    src = graph.edge_source.astype(np.int64)
    dst = graph.indices.astype(np.int64)
    keep = ~site[src] & ~site[dst]
    e_keep = np.flatnonzero(keep)  # CSR order is kept (sorted by tail, then head; new ids are monotone)
    fs, fd = new_id[src[e_keep]], new_id[dst[e_keep]]
    nf = road.size
    indptr = np.zeros(nf + 1, np.int64)
    np.cumsum(np.bincount(fs, minlength=nf), out=indptr[1:])
    # the legs of each site: P -> S (into a site) and S -> P (out of it)
    into = np.flatnonzero(site[dst] & ~site[src])
    outof = np.flatnonzero(site[src] & ~site[dst])
    s_in = dst[into]
    p_of_site = np.full(n, -1, np.int64)
    p_of_site[s_in] = src[into]
    leg_out_of_site = np.full(n, -1, np.int64)
    leg_out_of_site[s_in] = into
    leg_in_of_site = np.full(n, -1, np.int64)
    leg_in_of_site[src[outof]] = outof
    # a station node that is no charger (left out by the charger filters) folds away with its legs
    sites = np.flatnonzero(site & graph.is_charger & (p_of_site >= 0) & (leg_in_of_site >= 0))
    kw = np.ones(n) if site_kw_cap is None else np.asarray(site_kw_cap, np.float64)
    leg_km = graph.length_km[leg_out_of_site[sites]]
    # best site per attach point: highest power, then shortest leg
    order = np.lexsort((leg_km, -kw[sites], p_of_site[sites]))
    sites = sites[order]
    first = np.ones(sites.size, bool)
    first[1:] = p_of_site[sites[1:]] != p_of_site[sites[:-1]]
    best = sites[first]
    p_new = new_id[p_of_site[best]]
    leg_out = np.full(nf, -1, np.int64)
    leg_in = np.full(nf, -1, np.int64)
    leg_out[p_new] = leg_out_of_site[best]
    leg_in[p_new] = leg_in_of_site[best]
    # folded charger arrays from the chosen real sites
    site_row = {int(graph.charger_node[k]): k for k in range(graph.charger_node.size)}
    rows = np.array([site_row[int(s)] for s in best], dtype=np.int64)
    order_c = np.argsort(p_new, kind="stable")
    rows, p_sorted = rows[order_c], p_new[order_c]
    meta = dict(graph.meta)
    meta["road_classes"] = [c for c in meta.get("road_classes", []) if c != "access"]
    meta["folded_from"] = "stations folded onto their attach points (vega_core.rl.stations_view)"
    fg = RoadGraph(region=graph.region, lat_deg=graph.lat_deg[road], lon_deg=graph.lon_deg[road], indptr=indptr,
                   indices=fd.astype(np.int32), length_km=graph.length_km[e_keep], speed_kmh=graph.speed_kmh[e_keep],
                   road_class=graph.road_class[e_keep], charger_node=p_sorted.astype(np.int32),
                   charger_lat_deg=graph.charger_lat_deg[rows], charger_lon_deg=graph.charger_lon_deg[rows],
                   charger_stalls=graph.charger_stalls[rows], charger_kw=graph.charger_kw[rows],
                   charger_name=[graph.charger_name[k] for k in rows], meta=meta,
                   **graph.terrain_subset(road, e_keep))
    return FoldedStations(fg, road.astype(np.int64), e_keep.astype(np.int64), leg_out, leg_in, False)
