"""Level of detail for drawing a road network in a browser that may render in software.

A browser without a GPU (SwiftShader) needs about 30 s for 100k line segments, so the explorer draws a
*simplified* network and full detail only for routes. Simplification is vertex clustering on the metric
map plane: nodes are snapped to a square grid of ``cell_km``, every cell is replaced by the mean of its
nodes, edges inside one cell vanish and parallel edges between two cells merge (keeping the most
important road class). The cell size is found by bisection as the smallest one that meets a segment
budget, so small regions are drawn exactly and the US network keeps its shape with ~20k segments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LodConfig:
    """Level-of-detail settings for the network drawing.

    Attributes
    ----------
    max_segments : int
        Segment budget for the whole network drawing (12k draws the US in a software renderer in seconds).
    max_iterations : int
        Bisection steps on the cell size (each halves the cell-size bracket).
    """

    max_segments: int = 12000
    max_iterations: int = 24

    def __post_init__(self) -> None:
        if self.max_segments < 1:
            raise ValueError(f"max_segments must be >= 1, got {self.max_segments}")
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations}")


@dataclass
class NetworkLod:
    """A simplified network ready for drawing.

    Attributes
    ----------
    segments_km : (S, 2, 2) float64
        Segment end points on the map plane, km (x east, y north).
    rank : (S,) int64
        Importance rank of each segment (0 = most important class among the merged edges).
    cell_km : float
        Grid cell used (0 when the network is drawn exactly).
    n_input : int
        Undirected edges before simplification.
    """

    segments_km: np.ndarray
    rank: np.ndarray
    cell_km: float
    n_input: int

    @property
    def n_segments(self) -> int:
        return int(self.segments_km.shape[0])


def undirected_edges(u: np.ndarray, v: np.ndarray, rank: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique undirected edges, keeping the most important (lowest) rank of duplicates.

    Parameters
    ----------
    u, v : (E,) int
        Tail and head node of each directed edge.
    rank : (E,) int
        Importance rank per edge (0 = most important).

    Returns
    -------
    (a, b, rank) : (M,) int64 arrays with ``a < b`` (self loops dropped).
    """
    a = np.minimum(u, v).astype(np.int64)
    b = np.maximum(u, v).astype(np.int64)
    r = np.asarray(rank, dtype=np.int64)
    keep = a != b
    a, b, r = a[keep], b[keep], r[keep]
    if a.size == 0:
        return a, b, r
    key = a * (int(b.max()) + 1) + b
    order = np.lexsort((r, key))  # by key, then best rank first
    key_s = key[order]
    first = np.ones(key_s.size, dtype=bool)
    first[1:] = key_s[1:] != key_s[:-1]
    sel = order[first]
    return a[sel], b[sel], r[sel]


def _cluster(xy: np.ndarray, a: np.ndarray, b: np.ndarray, r: np.ndarray, cell: float):
    """Vertex clustering with square cells of side ``cell``; returns (segments, ranks)."""
    ij = np.floor(xy / cell).astype(np.int64)
    ij -= ij.min(axis=0)
    cell_id = ij[:, 0] * (int(ij[:, 1].max()) + 1) + ij[:, 1]
    uniq, inv = np.unique(cell_id, return_inverse=True)
    cnt = np.bincount(inv, minlength=uniq.size).astype(np.float64)
    cx = np.bincount(inv, weights=xy[:, 0], minlength=uniq.size) / cnt
    cy = np.bincount(inv, weights=xy[:, 1], minlength=uniq.size) / cnt
    ca, cb, cr = undirected_edges(inv[a], inv[b], r)
    seg = np.stack([np.stack([cx[ca], cy[ca]], -1), np.stack([cx[cb], cy[cb]], -1)], axis=1)
    return seg, cr


def simplify_network(xy_km: np.ndarray, u: np.ndarray, v: np.ndarray, rank: np.ndarray,
                     config: LodConfig | None = None) -> NetworkLod:
    """Simplify a road network to a segment budget by vertex clustering.

    Parameters
    ----------
    xy_km : (N, 2) float
        Node positions on the metric map plane, km.
    u, v : (E,) int
        Directed edges (tail, head); both directions of a road collapse to one segment.
    rank : (E,) int
        Road-class importance rank per edge (0 = most important).
    config : LodConfig, optional
        Segment budget.

    Returns
    -------
    NetworkLod
    """
    cfg = config or LodConfig()
    xy = np.asarray(xy_km, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"xy_km must have shape (N, 2), got {xy.shape}")
    if not (len(u) == len(v) == len(rank)):
        raise ValueError("u, v and rank must have the same length")
    a, b, r = undirected_edges(np.asarray(u), np.asarray(v), np.asarray(rank))
    n_input = int(a.size)
    if n_input <= cfg.max_segments:
        seg = np.stack([xy[a], xy[b]], axis=1)
        return NetworkLod(seg, r, 0.0, n_input)
    lo = 0.0
    hi = float(np.ptp(xy, axis=0).max()) / 4.0 or 1.0
    best = _cluster(xy, a, b, r, hi)
    while best[0].shape[0] > cfg.max_segments:  # extremely dense budget: widen until it fits
        hi *= 2.0
        best = _cluster(xy, a, b, r, hi)
    best_cell = hi
    for _ in range(cfg.max_iterations):
        mid = 0.5 * (lo + hi)
        seg, cr = _cluster(xy, a, b, r, mid)
        if seg.shape[0] <= cfg.max_segments:
            hi, best, best_cell = mid, (seg, cr), mid
        else:
            lo = mid
        if hi - lo < 1e-3 * hi:
            break
    return NetworkLod(best[0], best[1], best_cell, n_input)


# ---------------------------------------------------------------------------- polylines (routes)
def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points ``p`` to segments ``a``-``b`` (arrays of shape (..., D), broadcast against each other:
    e.g. (M, D) points against one segment's (D,) ends, or N points against N segments); a zero-length
    segment is its end point."""
    d = b - a
    dd = np.sum(d * d, axis=-1)
    t = np.clip(np.sum((p - a) * d, axis=-1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * d), axis=-1)


def simplify_polyline(xy: np.ndarray, tol_units: float, keep: np.ndarray | None = None) -> np.ndarray:
    """Douglas-Peucker simplification of a polyline; returns the indices of the points kept.

    Every input point lies within ``tol_units`` of the simplified polyline's segment that replaces it (so the
    whole input line does: the distance to a segment is convex along a straight input segment).

    Parameters
    ----------
    xy : (K, D) float
        Points (any dimension D >= 1: e.g. scene x, y and the ribbon height).
    tol_units : float
        Largest allowed deviation, in the units of ``xy`` (0 or less: every point is kept).
    keep : array of int, optional
        Indices that must stay (e.g. charging stops); the first and last point always do.

    Returns
    -------
    (M,) int64, increasing, ``M >= min(K, 2)``.
    """
    p = np.asarray(xy, dtype=np.float64)
    if p.ndim == 1:
        p = p[:, None]
    k = p.shape[0]
    if k <= 2 or not tol_units > 0.0:
        return np.arange(k, dtype=np.int64)
    mask = np.zeros(k, dtype=bool)
    mask[0] = mask[-1] = True
    if keep is not None and len(keep):
        kk = np.asarray(keep, dtype=np.int64)
        mask[kk[(kk >= 0) & (kk < k)]] = True
    anchors = np.flatnonzero(mask)
    stack = [(int(a), int(b)) for a, b in zip(anchors[:-1], anchors[1:], strict=True) if b - a > 1]
    tol = float(tol_units)
    while stack:
        a, b = stack.pop()
        d = point_segment_distance(p[a + 1:b], p[a], p[b])
        j = int(np.argmax(d))
        if d[j] > tol:
            m = a + 1 + j
            mask[m] = True
            if m - a > 1:
                stack.append((a, m))
            if b - m > 1:
                stack.append((m, b))
    return np.flatnonzero(mask).astype(np.int64)


def polyline_deviation(xy: np.ndarray, idx: np.ndarray) -> float:
    """Largest distance of the points of ``xy`` from the polyline through ``xy[idx]`` (the segment that
    replaces each point), in the units of ``xy``; 0 for an unsimplified line."""
    p = np.asarray(xy, dtype=np.float64)
    if p.ndim == 1:
        p = p[:, None]
    idx = np.asarray(idx, dtype=np.int64)
    worst = 0.0
    for a, b in zip(idx[:-1], idx[1:], strict=True):
        if b - a > 1:
            worst = max(worst, float(point_segment_distance(p[a + 1:b], p[a], p[b]).max()))
    return worst


def view_tolerance(distance_units: float, fov_deg: float = 50.0, viewport_px: int = 860,
                   px: float = 0.5) -> float:
    """Polyline tolerance (scene units) that is ``px`` pixels on screen at ``distance_units`` from a camera
    with vertical field of view ``fov_deg`` over ``viewport_px`` pixels."""
    return float(px * 2.0 * max(distance_units, 1e-9) * np.tan(np.radians(fov_deg) / 2.0) / max(viewport_px, 1))


def tolerance_level(tol_units: float, base: float = 0.05) -> float:
    """``tol_units`` rounded down to a level ``base * 2**k`` (k integer), so a route is re-simplified (and
    re-sent) only when the view changes by a factor of two."""
    if not tol_units > 0.0:
        return 0.0
    return float(base * 2.0 ** np.floor(np.log2(tol_units / base)))
