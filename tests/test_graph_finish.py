"""Property tests of the graph cleaning step (dedupe, self-loops, largest SCC, CSR) on random edge lists."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import connected_components

from vega_core.graph.build import finish_graph


@st.composite
def edge_lists(draw):
    n = draw(st.integers(2, 30))
    m = draw(st.integers(1, 120))
    u = draw(st.lists(st.integers(0, n - 1), min_size=m, max_size=m))
    v = draw(st.lists(st.integers(0, n - 1), min_size=m, max_size=m))
    length = draw(st.lists(st.floats(0.0, 50.0), min_size=m, max_size=m))
    speed = draw(st.lists(st.floats(0.0, 300.0), min_size=m, max_size=m))
    return n, np.array(u), np.array(v), np.array(length), np.array(speed)


@settings(max_examples=150, deadline=None)
@given(edge_lists())
def test_finish_graph_invariants(case):
    n, u, v, length, speed = case
    rng = np.random.default_rng(0)
    lat, lon = rng.uniform(40, 41, n), rng.uniform(2, 3, n)
    g, stats = finish_graph("t", lat, lon, u, v, length, speed, np.zeros(u.size, np.int8))
    assert g.indptr.shape == (g.n_nodes + 1,) and g.indptr[-1] == g.n_edges
    src = g.edge_source
    assert not np.any(src == g.indices)
    pair = src.astype(np.int64) * max(g.n_nodes, 1) + g.indices
    assert np.unique(pair).size == pair.size
    assert np.all(g.length_km > 0) and np.all((g.speed_kmh >= 5) & (g.speed_kmh <= 140))
    if g.n_nodes > 1:
        assert connected_components(g.to_scipy(), directed=True, connection="strong")[0] == 1
    assert stats["components_dropped"] == stats["components"] - 1
    # kept parallel edge is the shortest of its (u, v) group
    ok = (u != v) & (length > 0)
    for a, b, w in zip(src[:20], g.indices[:20], g.length_km[:20], strict=True):
        # map back through coordinates (nodes keep their original coordinates)
        ia = int(np.flatnonzero((lat == g.lat_deg[a]) & (lon == g.lon_deg[a]))[0])
        ib = int(np.flatnonzero((lat == g.lat_deg[b]) & (lon == g.lon_deg[b]))[0])
        assert w == length[ok & (u == ia) & (v == ib)].min()
