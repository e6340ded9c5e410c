"""Polylines as ragged arrays (points (P, 2) with offsets (L + 1,)): clipping to a box, densifying,
Douglas-Peucker importance and simplification, subsets, extents, segments and dashes. The basemap's geometry
(:mod:`vega_viz.basemap`), in scene units."""

from __future__ import annotations

import numpy as np

from vega_viz.lod import point_segment_distance


def _line_index(offs: np.ndarray) -> np.ndarray:
    """Polyline index of each point of a ragged array."""
    return np.repeat(np.arange(len(offs) - 1), np.diff(offs))


def _clip_segments(a: np.ndarray, b: np.ndarray, lo, hi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Liang-Barsky: ``(keep, t0, t1)`` of segments ``a -> b`` (each (S, 2)) against the box ``[lo, hi]``."""
    d = b - a
    t0 = np.zeros(len(a))
    t1 = np.ones(len(a))
    keep = np.ones(len(a), dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for p, q in ((-d[:, 0], a[:, 0] - lo[0]), (d[:, 0], hi[0] - a[:, 0]),
                     (-d[:, 1], a[:, 1] - lo[1]), (d[:, 1], hi[1] - a[:, 1])):
            r = q / p
            keep &= ~((p == 0) & (q < 0))
            neg, pos = p < 0, p > 0
            t0 = np.where(neg, np.maximum(t0, r), t0)
            t1 = np.where(pos, np.minimum(t1, r), t1)
    keep &= t0 <= t1
    keep &= np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
    return keep, t0, t1


def clip_lines(pts: np.ndarray, offs: np.ndarray, lo, hi, cut: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Polylines clipped to the box ``[lo, hi]``: the runs of consecutive segments that meet it.

    With ``cut`` the end segments of each run are cut at the box edge, else kept whole (a prefilter).
    Segments with non-finite ends are dropped (split the line).
    """
    if len(pts) < 2:
        return np.zeros((0, 2)), np.zeros(1, np.int64)
    line = _line_index(offs)
    valid = line[1:] == line[:-1]  # segment j joins points j and j + 1 of the same polyline
    j = np.flatnonzero(valid)
    a, b = pts[j], pts[j + 1]
    keep, t0, t1 = _clip_segments(a, b, lo, hi)
    j, a, b, t0, t1 = j[keep], a[keep], b[keep], t0[keep], t1[keep]
    if len(j) == 0:
        return np.zeros((0, 2)), np.zeros(1, np.int64)
    if cut:
        d = b - a
        a, b = a + t0[:, None] * d, a + t1[:, None] * d
    else:
        t0, t1 = np.zeros(len(j)), np.ones(len(j))
    # a run continues while the previous kept segment is the previous segment and ends inside
    cont = np.zeros(len(j), dtype=bool)
    cont[1:] = (j[1:] == j[:-1] + 1) & (t1[:-1] >= 1.0) & (t0[1:] <= 0.0)
    first = ~cont
    run = np.cumsum(first) - 1
    k = np.arange(len(j))
    out = np.empty((len(j) + int(first.sum()), 2))
    out[k + run + 1] = b
    starts = k[first] + run[first]
    out[starts] = a[first]
    return out, np.concatenate([starts, [len(out)]]).astype(np.int64)


def densify_lines(pts: np.ndarray, offs: np.ndarray, max_step: float) -> tuple[np.ndarray, np.ndarray]:
    """Insert points so that no segment is longer than ``max_step`` (in the points' own units)."""
    if len(pts) < 2:
        return pts, offs
    line = _line_index(offs)
    seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    pieces = np.where(line[1:] == line[:-1], np.maximum(np.ceil(seg_len / max_step), 1), 0).astype(np.int64)
    if not np.any(pieces > 1):
        return pts, offs
    # point i is followed by pieces[i] - 1 inserted points (the last point of each line by none)
    reps = np.concatenate([np.maximum(pieces, 1), [1]])
    src = np.repeat(np.arange(len(pts)), reps)
    frac = (np.arange(len(src)) - np.repeat(np.cumsum(reps) - reps, reps)) / np.repeat(np.maximum(reps, 1), reps)
    nxt = np.minimum(src + 1, len(pts) - 1)
    out = pts[src] + frac[:, None] * (pts[nxt] - pts[src])
    new_offs = np.concatenate([[0], np.cumsum(reps)])[offs]
    return out, new_offs.astype(np.int64)


def dp_importance(pts: np.ndarray, offs: np.ndarray, min_tolerance: float, max_rounds: int = 1000) -> np.ndarray:
    """Douglas-Peucker on many polylines at once, as a (P,) importance per point.

    ``importance > tol`` is the Douglas-Peucker simplification at tolerance ``tol`` for every
    ``tol >= min_tolerance`` (end points are ``inf``; points never needed at ``min_tolerance`` are 0), so
    one pass serves every level and every try of a segment budget.

    Every round splits every open interval (between consecutive kept points) at its interior point farthest
    from the chord, when that lies more than ``min_tolerance`` off; intervals that are close enough are
    settled and leave the computation. The rounds number the recursion depth, each vectorised over all
    open intervals of all lines. A point's importance is its distance from the chord it split, capped by
    the importance of the chord's ends (so a threshold keeps only points whose chord survives). Closed
    rings (first point = last point) start from their point farthest from the start.
    """
    n = len(pts)
    imp = np.zeros(n)
    if n == 0:
        return imp
    nonempty = np.diff(offs) > 0
    keep = np.zeros(n, dtype=bool)
    keep[offs[:-1][nonempty]] = True
    keep[offs[1:][nonempty] - 1] = True
    imp[keep] = np.inf
    act = np.flatnonzero(~keep)  # points inside open intervals, ascending
    for _ in range(max_rounds):
        if act.size == 0:
            break
        kept = np.flatnonzero(keep)
        iv = np.searchsorted(kept, act, side="right") - 1
        ia, ib = kept[iv], kept[iv + 1]
        d = point_segment_distance(pts[act], pts[ia], pts[ib])
        block = np.flatnonzero(np.concatenate([[True], iv[1:] != iv[:-1]]))
        mx = np.maximum.reduceat(d, block)
        blk = np.repeat(np.arange(block.size), np.diff(np.concatenate([block, [act.size]])))
        split = mx > min_tolerance
        cand = np.flatnonzero((d >= mx[blk]) & split[blk])
        _, first = np.unique(blk[cand], return_index=True)
        new = cand[first]
        m = act[new]
        keep[m] = True
        imp[m] = np.minimum(d[new], np.minimum(imp[ia[new]], imp[ib[new]]))
        still = split[blk]
        still[new] = False
        act = act[still]
    return imp


def douglas_peucker(pts: np.ndarray, offs: np.ndarray, tolerance: float) -> np.ndarray:
    """Douglas-Peucker on many polylines at once: the (P,) mask of the points to keep."""
    return dp_importance(pts, offs, tolerance) > tolerance


def subset_lines(pts: np.ndarray, offs: np.ndarray, keep_pt: np.ndarray | None = None,
            keep_line: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Ragged subset by a point mask and/or a line mask."""
    line = _line_index(offs)
    m = np.ones(len(pts), dtype=bool) if keep_pt is None else keep_pt.copy()
    if keep_line is not None:
        m &= keep_line[line]
    counts = np.bincount(line[m], minlength=len(offs) - 1)
    if keep_line is not None:
        counts = counts[keep_line]
    else:
        counts = counts[counts > 0]
    return pts[m], np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def line_extents(pts: np.ndarray, offs: np.ndarray) -> np.ndarray:
    """Larger bounding-box side of each (non-empty) polyline."""
    if len(offs) < 2:
        return np.zeros(0)
    s = offs[:-1]
    mx = np.maximum.reduceat(pts, s, axis=0)
    mn = np.minimum.reduceat(pts, s, axis=0)
    return (mx - mn).max(axis=1)


def line_segments(pts: np.ndarray, offs: np.ndarray) -> np.ndarray:
    """(S, 2, 2) consecutive point pairs of each polyline."""
    if len(pts) < 2:
        return np.zeros((0, 2, 2))
    line = _line_index(offs)
    j = np.flatnonzero(line[1:] == line[:-1])
    seg = np.stack([pts[j], pts[j + 1]], axis=1)
    return seg[np.any(seg[:, 0] != seg[:, 1], axis=1)]


def dashed_segments(pts: np.ndarray, offs: np.ndarray, on: float, off: float) -> np.ndarray:
    """(S, 2, 2) dash chords of length ``on`` every ``on + off`` along each polyline's arc length."""
    if len(pts) < 2:
        return np.zeros((0, 2, 2))
    line = _line_index(offs)
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    step[line[1:] != line[:-1]] = 0.0
    s = np.concatenate([[0.0], np.cumsum(step)])
    s0 = s[offs[:-1]]
    length = s[offs[1:] - 1] - s0
    # a gap of one period between lines keeps s strictly separated for np.interp
    period = on + off
    shift = np.arange(len(length)) * period
    sg = s + shift[line]
    n_d = np.ceil(np.maximum(length, 0.0) / period).astype(np.int64)
    ln = np.repeat(np.arange(len(length)), n_d)
    k = np.arange(n_d.sum()) - np.repeat(np.cumsum(n_d) - n_d, n_d)
    q0 = k * period
    q1 = np.minimum(q0 + on, length[ln])
    base = s0[ln] + shift[ln]
    ends = []
    for q in (q0, q1):
        ends.append(np.column_stack([np.interp(base + q, sg, pts[:, 0]), np.interp(base + q, sg, pts[:, 1])]))
    seg = np.stack(ends, axis=1)
    return seg[q1 - q0 > 1e-9]
