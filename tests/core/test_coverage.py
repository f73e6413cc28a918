"""fgs_core.coverage: how detections cover groups of points, and the two merge rules on it."""

import numpy as np

from fgs_core.coverage import DetectionCoverage, merge_agreeing_groups, union_within_detections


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
