"""How 2D detection masks cover groups of 3D points, view by view, and the merges built on it.

A representation splits its points (voxels, Gaussians) into groups, then asks the views'
detection masks which groups belong together: an object seen in pieces is covered by one mask
in some view. Both first-party representations count the same thing, a ``DetectionCoverage``
(for each group and view: how many of the group's points the view sees, and how many of those
fall inside each detection), and decide with one of two rules here:

- ``union_within_detections``: groups of one label merge when, in some view, one detection
  covers at least ``min_share`` of each one's points there. One pass, transitive. The point
  cloud uses it: its segments already carry one label each (the voxels' votes).
- ``merge_agreeing_groups``: groups of any labels merge, a pair at a time, when some view's
  dominant detection is the same for both and no view covers them with two different
  dominant detections; the merged group is labelled by the views' votes. The Gaussian scene
  uses it: its groups are clusters of per-Gaussian labels, so one view's wrong label can cut a
  patch off an object, and only the views' masks can put it back.

Detections are numbered globally (across views); ``detection_labels[k]`` is detection k's label.
numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["DetectionCoverage", "union_within_detections", "merge_agreeing_groups"]


@dataclass(frozen=True)
class DetectionCoverage:
    """``seen[g, v]``: points of group g that view v sees; ``hits[g, v, k]``: how many of those
    fall inside detection k (a view's own detections only; a point in no mask counts in
    ``seen`` alone)."""

    seen: np.ndarray  # (G, V) int
    hits: np.ndarray  # (G, V, K) int

    @classmethod
    def from_points(cls, group: np.ndarray, view: np.ndarray, detection: np.ndarray, n_groups: int, n_views: int, n_detections: int) -> "DetectionCoverage":
        """From one row per (point, view that sees it): its group (-1: none, ignored), the view,
        and the detection whose mask holds it (-1: none)."""
        group, view, detection = (np.asarray(a, dtype=np.int64).ravel() for a in (group, view, detection))
        ok = group >= 0
        seen = np.bincount(group[ok] * n_views + view[ok], minlength=n_groups * n_views).reshape(n_groups, n_views)
        inm = ok & (detection >= 0)
        flat = (group[inm] * n_views + view[inm]) * max(n_detections, 1) + detection[inm]
        hits = np.bincount(flat, minlength=n_groups * n_views * max(n_detections, 1)).reshape(n_groups, n_views, max(n_detections, 1))
        return cls(seen=seen, hits=hits[:, :, :n_detections] if n_detections else hits[:, :, :0])

    @property
    def n_groups(self) -> int:
        return int(self.seen.shape[0])

    def dominant(self, min_share: float, min_count: int = 1, min_seen: int = 0) -> np.ndarray:
        """(G, V): the detection covering most of a group's points in a view (the lowest index
        on a tie), or -1 when the view sees fewer than ``min_seen`` of them or that detection
        holds fewer than ``max(min_count, min_share * seen)``."""
        G, V = self.seen.shape
        if self.hits.shape[2] == 0:
            return np.full((G, V), -1, dtype=np.int64)
        best = self.hits.argmax(axis=2)
        n = np.take_along_axis(self.hits, best[:, :, None], axis=2)[:, :, 0]
        ok = (self.seen >= min_seen) & (n >= min_count) & (n >= min_share * self.seen)
        return np.where(ok, best, -1)

    def combined(self, rows: Sequence[Sequence[int]]) -> "DetectionCoverage":
        """The coverage of groups made by pooling the listed groups (a point counted once per
        group it belongs to, as the groups' points are concatenated)."""
        return DetectionCoverage(
            seen=np.stack([self.seen[list(r)].sum(axis=0) for r in rows]) if rows else self.seen[:0],
            hits=np.stack([self.hits[list(r)].sum(axis=0) for r in rows]) if rows else self.hits[:0],
        )


def union_within_detections(coverage: DetectionCoverage, labels: Sequence[int], min_share: float, min_count: int = 5) -> np.ndarray:
    """For each group, the smallest group it is merged with (itself when none): groups of one
    label (``labels[g] >= 0``; -1 never merges) merge when one detection holds, in its view, at
    least ``max(min_count, min_share * seen)`` of each one's points; merges are transitive."""
    G = coverage.n_groups
    labels = np.asarray(labels, dtype=np.int64)
    g, v, k = np.nonzero(coverage.hits)
    n = coverage.hits[g, v, k]
    held = (n >= min_count) & (n >= min_share * coverage.seen[g, v]) & (labels[g] >= 0)
    g, k = g[held], k[held]
    if len(g) == 0:
        return np.arange(G)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    # group -- (detection, label) node -- group: one detection joins only the groups of one label
    label_of = labels[g]
    keys, node = np.unique(np.stack([k, label_of], axis=1), axis=0, return_inverse=True)
    node = node.ravel() + G
    size = G + len(keys)
    _, comp = connected_components(coo_matrix((np.ones(len(g)), (g, node)), shape=(size, size)), directed=False)
    comp = comp[:G]
    smallest = np.full(comp.max() + 1, G, dtype=np.int64)
    np.minimum.at(smallest, comp, np.arange(G))
    return smallest[comp]


def merge_agreeing_groups(coverage: DetectionCoverage, sizes: Sequence[int], labels: Sequence[str], detection_labels: Sequence[str],
                          min_share: float = 0.2, min_seen: int = 10) -> list[tuple[str, list[int]]]:
    """Merge groups, a pair at a time, while some pair is covered by the same dominant detection
    in some view and by no two different dominant detections in any view (``dominant(min_share,
    min_seen=min_seen)``). The first such pair in order (i < j) merges; the merged group goes
    last, labelled by the views' votes (each view's dominant detection's label over the pooled
    group), ties going to the label of the larger of the two (the first on equal ``sizes``).
    Returns (label, the original groups pooled) in the final order."""
    members: list[list[int]] = [[g] for g in range(coverage.n_groups)]
    label = [str(x) for x in labels]
    size = [int(s) for s in sizes]
    cov = coverage
    while True:
        dom = cov.dominant(min_share, min_seen=min_seen)  # (G, V)
        pair = None
        for i in range(len(members)):
            a = dom[i]
            for j in range(i + 1, len(members)):
                b = dom[j]
                both = (a >= 0) & (b >= 0)
                if (both & (a == b)).any() and not (both & (a != b)).any():
                    pair = (i, j)
                    break
            if pair:
                break
        if pair is None:
            return list(zip(label, members))
        i, j = sorted(pair, key=lambda g: size[g], reverse=True)
        pooled = cov.combined([[i, j]])
        votes: dict[str, int] = {}
        for k in pooled.dominant(min_share, min_seen=min_seen)[0]:
            if k >= 0:
                votes[detection_labels[k]] = votes.get(detection_labels[k], 0) + 1
        best = max(votes.values(), default=0)
        new_label = label[i] if votes.get(label[i], 0) == best else max(votes, key=votes.get)
        keep = [g for g in range(len(members)) if g not in pair]
        cov = DetectionCoverage(seen=np.concatenate([cov.seen[keep], pooled.seen]), hits=np.concatenate([cov.hits[keep], pooled.hits]))
        members = [members[g] for g in keep] + [members[i] + members[j]]
        label = [label[g] for g in keep] + [new_label]
        size = [size[g] for g in keep] + [size[i] + size[j]]
