"""The segment merge labels each segment with the smallest segment of its connected component
(what the hand-written union-find it replaced gave), from scipy's connected components."""

from __future__ import annotations

import numpy as np

from fgs_pointcloud.builder import _component_minimum


def _by_search(n, edges):
    adj = {i: set() for i in range(n)}
    for a, b in edges:
        adj[a].add(b)
        adj[b].add(a)
    out = np.arange(n)
    for s in range(n):
        seen, todo = {s}, [s]
        while todo:
            for v in adj[todo.pop()] - seen:
                seen.add(v)
                todo.append(v)
        out[s] = min(seen)
    return out


def test_each_node_gets_its_components_smallest_node():
    rng = np.random.default_rng(1)
    for _ in range(20):
        n = int(rng.integers(1, 30))
        edges = [tuple(int(v) for v in rng.integers(0, n, 2)) for _ in range(int(rng.integers(0, n)))]
        assert np.array_equal(_component_minimum(n, edges), _by_search(n, edges)), (n, edges)
    assert _component_minimum(3, []).tolist() == [0, 1, 2]
