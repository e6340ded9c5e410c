"""Exact fastest times to one node on a road graph with its degree-2 chains contracted.

Most nodes of a road graph only continue a road: they have exactly two distinct neighbours (73 % of the
folded US graph). The backward search for the fastest times to a goal (the learned policy's time-to-goal,
``vega_core.rl.features.GraphTables.time_to_goal``) spends most of its heap work on them. A :class:`Chains`
contraction keeps the *core* nodes (any other degree), replaces each chain ``A - v1 - ... - vL - B`` between two
core nodes by up to two shortcut edges ``A -> B`` and ``B -> A`` (when every edge of that direction exists, the
sum of their times), runs Dijkstra on the core only, and fills the chain nodes from their two ends:
``T(v) = min(time v -> A along the chain + T(A), time v -> B + T(B))``, plus the direct way along the chain when
the goal itself lies on it. The result equals the full-graph search up to float round-off (~1e-15 relative:
sums are taken in another order). The same stop rule is kept for bounded searches (``stop_node`` /
``stop_factor``, as :func:`vega_core.planners.kernels.dijkstra_kernel`): nodes farther than ``stop_factor``
times the stop node's time get ``inf``.

On the folded US graph (228,214 nodes) the core has 63,324 nodes; France 10 %, Japan 17 % of the nodes.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class Chains:
    """The chain contraction of a directed graph (``N`` nodes) with edge times (h).

    Attributes
    ----------
    chain_of : (N,) int64      chain id of each chain node, -1 for core nodes
    pos_of : (N,) int64        index of each chain node in ``nodes`` (-1 for core nodes)
    ptr : (C+1,) int64         chain ``c`` is ``nodes[ptr[c]:ptr[c+1]]``, ordered from end ``a[c]`` to ``b[c]``
    nodes : (M,) int64         chain nodes, chain by chain
    a, b : (C,) int64          the core nodes at the two ends of each chain (equal for a loop)
    fwd_h, bwd_h : (M,) float  time of the edge from each chain node to its next (towards ``b``) and previous
                               (towards ``a``) neighbour, h (inf where that edge does not exist)
    a_out_h, b_out_h : (C,)    time of the edge ``a -> first node`` and ``b -> last node``, h (inf: none)
    rindptr, rindices, rw : the reversed core graph over the N node ids (chain nodes have no edges): core
                               edges and chain shortcuts, weights in h
    """

    chain_of: np.ndarray
    pos_of: np.ndarray
    ptr: np.ndarray
    nodes: np.ndarray
    a: np.ndarray
    b: np.ndarray
    fwd_h: np.ndarray
    bwd_h: np.ndarray
    a_out_h: np.ndarray
    b_out_h: np.ndarray
    rindptr: np.ndarray
    rindices: np.ndarray
    rw: np.ndarray

    @property
    def n_core(self) -> int:
        """Number of core nodes."""
        return int(np.sum(self.chain_of < 0))

    @classmethod
    def build(cls, indptr: np.ndarray, indices: np.ndarray, time_h: np.ndarray) -> Chains:
        """Contract the chains of the CSR graph ``(indptr, indices)`` with edge times ``time_h`` (E,) h."""
        indptr = np.asarray(indptr, np.int64)
        indices = np.asarray(indices, np.int64)
        time_h = np.asarray(time_h, np.float64)
        n = indptr.shape[0] - 1
        src = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
        # fastest directed edge per ordered pair (parallel edges: the fastest counts), self-loops dropped
        keep = src != indices
        key = src[keep] * n + indices[keep]
        order = np.lexsort((time_h[keep], key))
        key, t = key[order], time_h[keep][order]
        first = np.ones(key.shape[0], bool)
        first[1:] = key[1:] != key[:-1]
        pair_key, pair_h = key[first], t[first]
        # distinct undirected neighbours
        lo, hi = np.minimum(pair_key // n, pair_key % n), np.maximum(pair_key // n, pair_key % n)
        und = np.unique(lo * n + hi)
        ua, ub = und // n, und % n
        deg = np.bincount(ua, minlength=n) + np.bincount(ub, minlength=n)
        nb_ptr = np.zeros(n + 1, np.int64)
        np.cumsum(deg, out=nb_ptr[1:])
        ends = np.concatenate([ua, ub])
        other = np.concatenate([ub, ua])
        o = np.argsort(ends, kind="stable")
        nbrs = other[o]
        chain = deg == 2
        chain_of, seq_nodes, ptr, a_end, b_end = _walk(nb_ptr, nbrs, chain)
        # leftover chain nodes form isolated cycles: they become core
        chain_of = np.where(chain & (chain_of < 0), -1, chain_of)

        def edge_h(u: np.ndarray, w: np.ndarray) -> np.ndarray:
            k = u * n + w
            i = np.searchsorted(pair_key, k)
            i = np.minimum(i, pair_key.shape[0] - 1)
            return np.where(pair_key[i] == k, pair_h[i], np.inf)

        m = seq_nodes.shape[0]
        n_ch = ptr.shape[0] - 1
        cid = np.repeat(np.arange(n_ch, dtype=np.int64), np.diff(ptr))
        idx = np.arange(m, dtype=np.int64)
        is_first = idx == ptr[cid]
        is_last = idx == ptr[cid + 1] - 1
        prev = np.where(is_first, a_end[cid], np.roll(seq_nodes, 1))
        nxt = np.where(is_last, b_end[cid], np.roll(seq_nodes, -1))
        fwd_h, bwd_h = edge_h(seq_nodes, nxt), edge_h(seq_nodes, prev)
        a_out = edge_h(a_end, seq_nodes[ptr[:-1]]) if n_ch else np.zeros(0)
        b_out = edge_h(b_end, seq_nodes[ptr[1:] - 1]) if n_ch else np.zeros(0)
        pos_of = np.full(n, -1, np.int64)
        pos_of[seq_nodes] = idx
        # the core graph: edges between core nodes, and the chain shortcuts
        core = chain_of < 0
        e_src, e_dst = src, indices
        ce = core[e_src] & core[e_dst]
        s_list, d_list, w_list = [e_src[ce]], [e_dst[ce]], [time_h[ce]]
        if n_ch:
            ab = a_out + np.add.reduceat(fwd_h, ptr[:-1])
            ba = b_out + np.add.reduceat(bwd_h, ptr[:-1])
            ok = np.isfinite(ab)
            s_list += [a_end[ok]]
            d_list += [b_end[ok]]
            w_list += [ab[ok]]
            ok = np.isfinite(ba)
            s_list += [b_end[ok]]
            d_list += [a_end[ok]]
            w_list += [ba[ok]]
        cs, cd, cw = np.concatenate(s_list), np.concatenate(d_list), np.concatenate(w_list)
        o = np.argsort(cd, kind="stable")  # reversed: edges grouped by their head
        rindptr = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(cd, minlength=n), out=rindptr[1:])
        return cls(chain_of, pos_of, ptr, seq_nodes, a_end, b_end, fwd_h, bwd_h, a_out, b_out,
                   rindptr, cs[o].astype(np.int64), cw[o].astype(np.float64))

    def time_to(self, goal: int, stop_node: int = -1, stop_factor: float = np.inf) -> np.ndarray:
        """(N,) fastest hours from every node to ``goal`` (inf where unreachable or beyond the bound: with
        ``stop_node``, nodes farther than ``stop_factor`` times that node's time)."""
        return _time_to(self.chain_of, self.pos_of, self.ptr, self.nodes, self.a, self.b, self.fwd_h, self.bwd_h,
                        self.a_out_h, self.b_out_h, self.rindptr, self.rindices, self.rw, int(goal),
                        int(stop_node), float(stop_factor))


@njit(cache=True)
def _walk(nb_ptr, nbrs, chain):
    """Chains from every core node through chain nodes to the next core node (see :meth:`Chains.build`)."""
    n = chain.shape[0]
    chain_of = np.full(n, -1, np.int64)
    seq = np.empty(n, np.int64)
    m = 0
    ptr = [0]
    a_end = []
    b_end = []
    c = 0
    for s in range(n):
        if chain[s]:
            continue
        for j in range(nb_ptr[s], nb_ptr[s + 1]):
            x = nbrs[j]
            if not chain[x] or chain_of[x] >= 0:
                continue
            prev, cur = s, x
            while chain[cur] and chain_of[cur] < 0:
                chain_of[cur] = c
                seq[m] = cur
                m += 1
                p0 = nbrs[nb_ptr[cur]]
                p1 = nbrs[nb_ptr[cur] + 1]
                nxt = p1 if p0 == prev else p0
                prev, cur = cur, nxt
            a_end.append(s)
            b_end.append(cur)
            ptr.append(m)
            c += 1
    return chain_of, seq[:m].copy(), np.array(ptr, np.int64), np.array(a_end, np.int64), np.array(b_end, np.int64)


@njit(cache=True, nogil=True)
def _along(ptr_c0, ptr_c1, fwd_h, bwd_h, p):
    """Times from chain position ``p`` (flat index, chain ``[ptr_c0, ptr_c1)``) to the chain ends along the
    chain, summed from the far end as Dijkstra would: ``(to_a, to_b)`` (inf where an edge is missing).
    The last edge to each end (``first -> a``, ``last -> b``) is included."""
    to_a = 0.0
    for k in range(ptr_c0, p + 1):
        to_a += bwd_h[k]
    to_b = 0.0
    for k in range(p, ptr_c1):
        to_b += fwd_h[k]
    return to_a, to_b


@njit(cache=True, nogil=True)
def _time_to(chain_of, pos_of, ptr, nodes, a, b, fwd_h, bwd_h, a_out_h, b_out_h, rindptr, rindices, rw, goal,
             stop_node, stop_factor):
    n = chain_of.shape[0]
    dist = np.full(n, np.inf)
    done = np.zeros(n, np.bool_)
    heap = [(0.0, np.int64(0))]
    heap.pop()
    gc = chain_of[goal]
    gp = pos_of[goal]
    if gc < 0:
        dist[goal] = 0.0
        heapq.heappush(heap, (0.0, np.int64(goal)))
    else:  # the goal on a chain: its two ends are the sources, at their times along the chain
        c0, c1 = ptr[gc], ptr[gc + 1]
        da = a_out_h[gc]
        for k in range(c0, gp):
            da += fwd_h[k]
        db = b_out_h[gc]
        for k in range(gp + 1, c1):
            db += bwd_h[k]
        if da < dist[a[gc]]:
            dist[a[gc]] = da
        if db < dist[b[gc]]:
            dist[b[gc]] = db
        for s in (a[gc], b[gc]):
            if np.isfinite(dist[s]):
                heapq.heappush(heap, (dist[s], np.int64(s)))
    # the stop rule: D = the stop node's time, known once the heap key reaches the best candidate
    s1, s2, o1, o2 = -1, -1, 0.0, 0.0
    d_cand = np.inf
    if stop_node >= 0 and np.isfinite(stop_factor):
        sc = chain_of[stop_node]
        if sc < 0:
            s1 = stop_node
        else:
            sp = pos_of[stop_node]
            o1, o2 = _along(ptr[sc], ptr[sc + 1], fwd_h, bwd_h, sp)
            s1, s2 = a[sc], b[sc]
            if sc == gc:
                d_direct = 0.0
                if sp < gp:
                    for k in range(sp, gp):
                        d_direct += fwd_h[k]
                elif sp > gp:
                    for k in range(gp + 1, sp + 1):
                        d_direct += bwd_h[k]
                d_cand = d_direct
    bound = np.inf
    d_known = stop_node < 0 or not np.isfinite(stop_factor)
    while len(heap) > 0:
        item = heapq.heappop(heap)
        key, u = item[0], item[1]
        if done[u]:
            continue
        if not d_known and key >= d_cand:
            d_known = True
            bound = stop_factor * d_cand
        if key > bound:
            break
        done[u] = True
        if u == s1 and dist[u] + o1 < d_cand:
            d_cand = dist[u] + o1
        if u == s2 and dist[u] + o2 < d_cand:
            d_cand = dist[u] + o2
        du = dist[u]
        for e in range(rindptr[u], rindptr[u + 1]):
            v = rindices[e]
            if done[v]:
                continue
            nd = du + rw[e]
            if nd < dist[v]:
                dist[v] = nd
                heapq.heappush(heap, (nd, v))
    if not d_known:
        bound = stop_factor * d_cand if np.isfinite(d_cand) else np.inf
    for v in range(n):  # unsettled core nodes
        if chain_of[v] < 0 and not done[v]:
            dist[v] = np.inf
    if gc >= 0:
        dist[goal] = 0.0
    # chain nodes from their ends (and, on the goal's chain, along it to the goal)
    for c in range(ptr.shape[0] - 1):
        c0, c1 = ptr[c], ptr[c + 1]
        t = dist[b[c]]
        for k in range(c1 - 1, c0 - 1, -1):  # towards b
            t = fwd_h[k] + t
            dist[nodes[k]] = t
        t = dist[a[c]]
        for k in range(c0, c1):  # towards a
            t = bwd_h[k] + t
            if t < dist[nodes[k]]:
                dist[nodes[k]] = t
        if c == gc:
            dist[goal] = 0.0
            t = 0.0
            for k in range(gp - 1, c0 - 1, -1):
                t = fwd_h[k] + t
                if t < dist[nodes[k]]:
                    dist[nodes[k]] = t
            t = 0.0
            for k in range(gp + 1, c1):
                t = bwd_h[k] + t
                if t < dist[nodes[k]]:
                    dist[nodes[k]] = t
        for k in range(c0, c1):
            if dist[nodes[k]] > bound:
                dist[nodes[k]] = np.inf
    return dist
