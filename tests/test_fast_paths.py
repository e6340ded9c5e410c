"""The scalar fast paths added for inference speed (issue 15) give the same numbers as the array paths."""

from __future__ import annotations

import numpy as np

from vega_core.energy.physics import soc_after_edge_pct, soc_after_move_pct
from vega_core.geo import haversine_km
from vega_core.rl.features import NBR_SLICE, normalise


def test_scalar_soc_updates_equal_the_array_ones():
    rng = np.random.default_rng(0)
    b, d, e = rng.uniform(0, 100, 5000), rng.normal(0, 3, 5000), rng.normal(0, 2, 5000)
    assert np.array_equal(soc_after_edge_pct(b, d), [soc_after_edge_pct(float(x), float(y)) for x, y in zip(b, d, strict=True)])
    for battery in (75.0, np.float64(64.3)):
        want = soc_after_move_pct(b, e, battery)
        got = [soc_after_move_pct(float(x), float(y), battery) for x, y in zip(b, e, strict=True)]
        assert np.array_equal(want, got)
    assert soc_after_edge_pct(95.0, -10.0) == 100.0  # never above a full battery


def test_scalar_haversine_equals_the_array_one():
    rng = np.random.default_rng(1)
    p = rng.uniform(-80, 80, (4, 5000)) * np.array([[1], [2], [1], [2]])
    want = haversine_km(*p)
    got = [haversine_km(*(float(v) for v in p[:, i])) for i in range(p.shape[1])]
    assert np.array_equal(want, got)
    assert haversine_km(0.0, 0.0, 0.0, 0.0) == 0.0


def _normalise_reference(x: np.ndarray) -> np.ndarray:
    """The slot-by-slot transform as documented in :func:`normalise` (the form before issue 15's rewrite)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.empty_like(x)
    y[..., 0:2] = x[..., 0:2]
    y[..., 2] = np.log1p(x[..., 2]) / 8.0
    y[..., 3] = x[..., 3] / 100.0
    y[..., 4] = x[..., 4]
    y[..., 5] = np.clip(x[..., 5], -2.0, 1.0)
    y[..., 6] = x[..., 6] / 0.2
    y[..., 7:11] = x[..., 7:11]
    y[..., 11] = np.log1p(np.minimum(x[..., 11], 1e4)) / 5.0
    y[..., 12] = x[..., 12] / 16.0
    y[..., NBR_SLICE] = np.clip((x[..., NBR_SLICE] - x[..., 2:3]) / 5.0, -3.0, 3.0)
    y[..., 21] = x[..., 21] / 7.0
    y[..., 22] = x[..., 22] / 8.0
    y[..., 23] = x[..., 23]
    y[..., 24] = x[..., 24] / 100.0
    y[..., 25] = x[..., 25] / 100.0
    if x.shape[-1] > 26:
        y[..., 26] = x[..., 26] / 20.0
        y[..., 27] = x[..., 27] / 500.0
        y[..., 28] = x[..., 28] / 100.0
        y[..., 29] = x[..., 29] / 60.0
        y[..., 30] = np.minimum(x[..., 30] / 10.0, 3.0)
        y[..., 31] = x[..., 31] / 100.0
    return y.astype(np.float32)


def test_normalise_is_bit_identical_to_the_slot_by_slot_transform():
    rng = np.random.default_rng(2)
    for w in (26, 32):
        for shape in ((w,), (64, w)):
            x = rng.normal(size=shape) * rng.choice([0.01, 1.0, 100.0, 1e5], size=shape)
            x[..., 2] = np.abs(x[..., 2])
            x[..., 11] = np.abs(x[..., 11])
            got = normalise(x)
            assert got.dtype == np.float32 and np.array_equal(got, _normalise_reference(x))
    import pytest

    with pytest.raises(ValueError, match="expected 26 or 32"):
        normalise(np.zeros(27))


def _rank_reference(nb, ed, t2g, edge_time_h, node, d_t, k_max=8, v_ref_kmh=100.0):
    """The network ranking as numpy (the form before issue 15 moved it into a numba kernel)."""
    nodes = np.full(k_max, -1, dtype=np.int64)
    edges = np.full(k_max, -1, dtype=np.int64)
    dists = np.full(k_max, d_t)
    c = 0
    if nb.size:
        via = t2g[nb] + edge_time_h[ed]
        order = np.argsort(via, kind="stable")[:k_max]
        c = order.shape[0]
        nodes[:c], edges[:c] = nb[order], ed[order]
        best = t2g[node] if np.isfinite(t2g[node]) else via[order[0]]
        with np.errstate(invalid="ignore"):
            extra = np.where(np.isfinite(via[order]), v_ref_kmh * (via[order] - best), 1000.0)
        dists[:c] = d_t + np.clip(extra, 0.0, 1000.0)
    return nodes, edges, dists, c


def test_rank_neighbours_equals_the_numpy_ranking():
    from vega_core.rl.features import rank_neighbours

    rng = np.random.default_rng(3)
    n, e = 50, 400
    t2g = rng.uniform(0, 10, n)
    t2g[rng.choice(n, 8, replace=False)] = np.inf
    t2g[[3, 4]] = 2.5  # ties keep their order
    edge_time_h = rng.uniform(0, 1, e)
    edge_time_h[:20] = 0.5
    for _ in range(300):
        d = int(rng.integers(0, 12))
        nb = rng.integers(0, n, d).astype(np.int32)
        ed = rng.integers(0, e, d).astype(np.int64)
        node = int(rng.integers(0, n))
        d_t = float(rng.uniform(0, 900))
        pad_nb = np.concatenate([nb, np.full(3, -1, np.int32)])
        pad_ed = np.concatenate([ed, np.full(3, -1, np.int64)])
        got = rank_neighbours(pad_nb, pad_ed, d, t2g, edge_time_h, node, d_t, 8, 100.0)
        want = _rank_reference(nb, ed, t2g, edge_time_h, node, d_t)
        for g_, w_ in zip(got[:3], want[:3], strict=True):
            assert np.array_equal(g_, w_)
        assert got[3] == want[3]
