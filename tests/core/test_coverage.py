"""fgs_core.geometry.coverage: how detections cover groups of points, and the two merge rules on it."""

import numpy as np

from fgs_core.geometry.coverage import DetectionCoverage, merge_agreeing_groups, union_within_detections


def coverage(rows, n_groups, n_views, n_detections):
    """rows: (group, view, detection or -1, how many points)."""
    g, v, k = (np.repeat([r[i] for r in rows], [r[3] for r in rows]) for i in range(3))
    return DetectionCoverage.from_points(g, v, k, n_groups, n_views, n_detections)


def test_counts_and_dominant_detection():
    cov = coverage([(0, 0, 1, 8), (0, 0, -1, 2), (0, 1, 2, 3), (0, 1, 3, 3), (1, 0, 0, 4), (1, 1, -1, 9)], 2, 2, 4)
    assert cov.seen.tolist() == [[10, 6], [4, 9]]
    assert cov.hits[0, 0].tolist() == [0, 8, 0, 0]
    dom = cov.dominant(min_share=0.5)
    assert dom.tolist() == [[1, 2], [0, -1]]  # a tie goes to the lower index; no detection in view 1 for group 1
    assert cov.dominant(min_share=0.5, min_seen=5).tolist() == [[1, 2], [-1, -1]]
    assert cov.dominant(min_share=0.9).tolist() == [[-1, -1], [0, -1]]


def test_union_joins_only_groups_of_one_label_and_is_transitive():
    # detection 0 holds groups 0 (label 1), 1 and 2 (label 0); detection 1 (another view) holds 2 and 3
    cov = coverage([(0, 0, 0, 10), (1, 0, 0, 10), (2, 0, 0, 10), (2, 1, 1, 10), (3, 1, 1, 10), (4, 0, -1, 10)], 5, 2, 2)
    roots = union_within_detections(cov, [1, 0, 0, 0, 0], min_share=0.5)
    assert roots.tolist() == [0, 1, 1, 1, 4]  # the label-1 group under the same mask does not block 1 and 2
    assert union_within_detections(cov, [1, 0, -1, 0, 0], min_share=0.5).tolist() == [0, 1, 2, 3, 4]  # unlabelled: never merged
    assert union_within_detections(cov, [1, 0, 0, 0, 0], min_share=0.5, min_count=11).tolist() == [0, 1, 2, 3, 4]


def test_agreeing_groups_merge_unless_a_view_tells_them_apart():
    # groups 0 and 1 share detection 0 in view 0; view 1 covers them with detections 1 and 2
    apart = coverage([(0, 0, 0, 20), (1, 0, 0, 20), (0, 1, 1, 20), (1, 1, 2, 20)], 2, 2, 3)
    assert merge_agreeing_groups(apart, [20, 20], ["box", "cutter"], ["box", "box", "cutter"]) == [("box", [0]), ("cutter", [1])]
    # the same without view 1's second detection: one object, named by the views' votes
    agree = coverage([(0, 0, 0, 20), (1, 0, 0, 20), (0, 1, 1, 20), (1, 1, -1, 20)], 2, 2, 2)
    merged = merge_agreeing_groups(agree, [30, 10], ["cup", "apple"], ["apple", "apple"])
    assert merged == [("apple", [0, 1])]  # both views vote apple over the larger group's cup
    # a view that sees too little of a group has no say
    few = coverage([(0, 0, 0, 20), (1, 0, 0, 5)], 2, 1, 1)
    assert merge_agreeing_groups(few, [20, 5], ["a", "a"], ["a"], min_seen=10) == [("a", [0]), ("a", [1])]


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


def test_union_gives_each_group_its_components_smallest_group():
    """Each group is labelled with the smallest group of its connected component (what the
    point cloud's hand-written union-find gave, before scipy's connected components)."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        n = int(rng.integers(1, 30))
        edges = [tuple(int(v) for v in rng.integers(0, n, 2)) for _ in range(int(rng.integers(0, n)))]
        # edge e: detection e, in a view of its own, holds all of both ends' points there
        rows = [(g, e, e, 10) for e, (a, b) in enumerate(edges) for g in {a, b}]
        cov = coverage(rows, n, max(len(edges), 1), max(len(edges), 1)) if rows else DetectionCoverage.from_points([], [], [], n, 1, 0)
        assert np.array_equal(union_within_detections(cov, [0] * n, min_share=0.5), _by_search(n, edges)), (n, edges)
