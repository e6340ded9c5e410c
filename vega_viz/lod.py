"""Level of detail for drawing a road network in a browser that may render in software.

A browser without a GPU (SwiftShader) needs about 30 s for 100k line segments, so the explorer draws a
*simplified* network and full detail only for routes. Simplification is vertex clustering on the metric
map plane: nodes are snapped to a square grid of ``cell_km``, every cell is replaced by the mean of its
nodes, edges inside one cell vanish and parallel edges between two cells merge (keeping the most
important road class). The cell size is found by bisection as the smallest one that meets a segment
budget, so small regions are drawn exactly and the US network keeps its shape with ~20k segments. A tab draws a
lighter copy at a national or regional zoom (``LodConfig.overview_segments``, swapped by :func:`zoom_level`: the
explorer's :class:`~vega_viz.scene.NetworkView`), the full budget zoomed in.

The same grid (:func:`grid_cells`) thins the charging sites at a regional or national zoom: :func:`thin_points`
keeps the most powerful site per cell of a few screen pixels (the explorer's
:class:`~vega_viz.power_classes.ChargerView`), and :func:`points_near_polylines` finds the sites along the planned
routes, which are always drawn. Route polylines are simplified by Douglas-Peucker to about half a pixel at the
camera's zoom (:func:`simplify_polyline`, :func:`view_tolerance`, :func:`tolerance_level`).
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
        Segment budget for the whole network drawing (12k draws the US in a software renderer in seconds): the
        detail drawn when zoomed in (``vega serve --max-segments``).
    max_iterations : int
        Bisection steps on the cell size (each halves the cell-size bracket).
    overview_segments : int
        Segment budget at a national or regional zoom (camera ``overview_distance`` or farther): France's
        6,000 segments are cells of ~3.4 km, ~4 px at the framed view of a 700 km trip, motorways on top. At
        most ``max_segments`` is used.
    overview_distance : float
        Camera distance (scene units: the region spans ~100) from which the overview budget is drawn (with 10 %
        hysteresis, :func:`zoom_level`); the basemap's fine level starts at the same zoom.
    """

    max_segments: int = 12000
    max_iterations: int = 24
    overview_segments: int = 6000
    overview_distance: float = 45.0

    @property
    def overview_budget(self) -> int:
        """The segment budget of the overview: ``min(overview_segments, max_segments)``."""
        return min(self.overview_segments, self.max_segments)

    def __post_init__(self) -> None:
        if self.max_segments < 1:
            raise ValueError(f"max_segments must be >= 1, got {self.max_segments}")
        if self.overview_segments < 1:
            raise ValueError(f"overview_segments must be >= 1, got {self.overview_segments}")
        if not self.overview_distance > 0:
            raise ValueError(f"overview_distance must be > 0, got {self.overview_distance}")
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


def grid_cells(xy: np.ndarray, cell: float) -> tuple[np.ndarray, int]:
    """The square grid cell of side ``cell`` of every point: ``(cell index per point, number of cells)``.

    Cells are anchored at the origin (a point keeps its cell whatever else is gridded with it) and numbered in
    increasing (column, row) order from 0. Shared by the network's vertex clustering and the charging sites'
    thinning (:func:`thin_points`)."""
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] == 0:
        return np.zeros(0, dtype=np.int64), 0
    ij = np.floor(p / cell).astype(np.int64)
    ij -= ij.min(axis=0)
    cell_id = ij[:, 0] * (int(ij[:, 1].max()) + 1) + ij[:, 1]
    uniq, inv = np.unique(cell_id, return_inverse=True)
    return inv.reshape(-1).astype(np.int64), int(uniq.size)


def thin_points(xy: np.ndarray, cell: float, priority: np.ndarray | None = None,
                keep: np.ndarray | None = None) -> np.ndarray:
    """Indices of the points to draw at a zoom where ``cell`` (same units as ``xy``) is a few pixels: the point of
    highest ``priority`` in every grid cell (:func:`grid_cells`; ties: the lower index), plus every index in
    ``keep``. ``cell <= 0``: every point. Returns increasing int64 indices."""
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    n = p.shape[0]
    if not cell > 0.0 or n == 0:
        return np.arange(n, dtype=np.int64)
    pr = np.zeros(n) if priority is None else np.asarray(priority, dtype=np.float64).reshape(-1)
    if pr.shape[0] != n:
        raise ValueError(f"{n} points but {pr.shape[0]} priorities")
    pr = np.where(np.isfinite(pr), pr, -np.inf)
    inv, _ = grid_cells(p, cell)
    order = np.lexsort((np.arange(n), -pr, inv))  # by cell, then highest priority, then lowest index
    first = np.ones(n, dtype=bool)
    first[1:] = inv[order][1:] != inv[order][:-1]
    mask = np.zeros(n, dtype=bool)
    mask[order[first]] = True
    if keep is not None and len(keep):
        kk = np.asarray(keep, dtype=np.int64).reshape(-1)
        mask[kk[(kk >= 0) & (kk < n)]] = True
    return np.flatnonzero(mask).astype(np.int64)


def _cluster(xy: np.ndarray, a: np.ndarray, b: np.ndarray, r: np.ndarray, cell: float):
    """Vertex clustering with square cells of side ``cell`` (:func:`grid_cells`); returns (segments, ranks)."""
    inv, n_cells = grid_cells(xy, cell)
    cnt = np.bincount(inv, minlength=n_cells).astype(np.float64)
    cx = np.bincount(inv, weights=xy[:, 0], minlength=n_cells) / cnt
    cy = np.bincount(inv, weights=xy[:, 1], minlength=n_cells) / cnt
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


def zoom_level(camera_distance_units: float, thresholds, current: int | None = None, hysteresis: float = 0.1) -> int:
    """Zoom level for a camera at this distance from its look-at point (scene units).

    Level k + 1 starts below ``thresholds[k]`` (decreasing distances), so the overview (60-90 units away)
    is level 0. With ``current``, the level changes only once the distance is ``hysteresis`` (relative)
    past a threshold, so a camera resting near one does not flicker between levels.
    """
    d = float(camera_distance_units)
    th = [float(t) for t in thresholds]
    level = sum(d < t for t in th)
    if current is None or level == current:
        return level
    cur = min(max(int(current), 0), len(th))
    new = cur
    if level > cur:  # zooming in: past each threshold by the margin
        for k in range(cur, level):
            if d >= th[k] * (1.0 - hysteresis):
                break
            new = k + 1
    else:  # zooming out
        for k in range(cur - 1, level - 1, -1):
            if d < th[k] * (1.0 + hysteresis):
                break
            new = k
    return new


# ---------------------------------------------------------------------------- polylines (routes)
def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points ``p`` to segments ``a``-``b`` (arrays of shape (..., D), broadcast against each other:
    e.g. (M, D) points against one segment's (D,) ends, or N points against N segments); a zero-length
    segment is its end point."""
    d = b - a
    dd = np.sum(d * d, axis=-1)
    t = np.clip(np.sum((p - a) * d, axis=-1) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * d), axis=-1)


def points_near_polylines(xy: np.ndarray, polylines, radius: float, tol: float | None = None) -> np.ndarray:
    """Indices (increasing) of the points of ``xy`` (N, 2) within ``radius`` of any of ``polylines`` (each (K, 2)).

    Each line is first simplified to ``tol`` (default ``radius / 4``: a point up to that much beyond ``radius``
    may count) and only the points in its bounding box plus ``radius`` are measured, so thousands of points
    against a few long routes take milliseconds."""
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    near = np.zeros(p.shape[0], dtype=bool)
    r = float(radius)
    for line in polylines:
        q = np.asarray(line, dtype=np.float64).reshape(-1, 2)
        if q.shape[0] == 0 or p.shape[0] == 0:
            continue
        q = q[simplify_polyline(q, r / 4.0 if tol is None else float(tol))]
        lo, hi = q.min(axis=0) - r, q.max(axis=0) + r
        cand = np.flatnonzero(~near & np.all((p >= lo) & (p <= hi), axis=1))
        if cand.size == 0:
            continue
        if q.shape[0] == 1:
            d = np.linalg.norm(p[cand] - q[0], axis=1)
        else:
            d = np.full(cand.size, np.inf)
            for a, b in zip(q[:-1], q[1:], strict=True):
                d = np.minimum(d, point_segment_distance(p[cand], a, b))
        near[cand[d <= r]] = True
    return np.flatnonzero(near).astype(np.int64)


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
