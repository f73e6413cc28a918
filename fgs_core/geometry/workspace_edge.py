"""What continues past the workspace's sides: a fixture (the arm, its mount, a wall) told apart
from an object that only stands near the edge.

A detector crops its points to the workspace box. A piece cut by a side is either a fixture
that goes on outside the box, or an object that stands at the edge and ends within a few
centimetres of it (a box at the table's near edge, where the workspace ends too). The points
just outside the box tell which: ``reach_past_sides`` follows the points outside the box that
connect to the piece and measures how far they go. Metres, world frame, z up; numpy and scipy.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["beyond_sides", "outside_distance", "reach_past_sides"]


def outside_distance(xy: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(N,) how far each (N,2) world x, y lies outside the box's sides ``lo[:2]``..``hi[:2]``
    (metres; 0 inside)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    lo2, hi2 = np.asarray(lo, float)[:2], np.asarray(hi, float)[:2]
    return np.maximum(np.maximum(lo2 - xy, xy - hi2).max(axis=1), 0.0)


def beyond_sides(points: np.ndarray, lo: np.ndarray, hi: np.ndarray, pad: float) -> np.ndarray:
    """(N,) bool: the points outside the box's sides but within ``pad`` metres of them, between
    its bottom and top (the ring a piece cut by a side may continue into)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    d = outside_distance(p[:, :2], lo, hi)
    return (d > 0) & (d <= pad) & (p[:, 2] >= lo[2]) & (p[:, 2] <= hi[2])


def reach_past_sides(pieces: Sequence[np.ndarray], context: np.ndarray, lo: np.ndarray, hi: np.ndarray, voxel: float) -> np.ndarray:
    """(len(pieces),) how far (metres) past the box's sides each piece continues: the largest
    outside distance (``outside_distance``) of the ``context`` points (N,3: points outside the
    box, off the table, as ``beyond_sides`` gives) connected to the piece, at ``voxel`` metres
    (neighbouring ``voxel`` cells, diagonals included). 0 for a piece with no such point, or for
    an empty piece."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    out = np.zeros(len(pieces))
    ctx = np.asarray(context, dtype=float).reshape(-1, 3)
    if not len(ctx) or not len(pieces):
        return out
    cells = np.unique(np.floor(ctx / voxel).astype(np.int64), axis=0)
    centres = (cells + 0.5) * voxel
    tree = cKDTree(centres)
    link = 1.75 * voxel  # the 26 neighbours of a cell (sqrt(3) cells), not the next ring
    pairs = tree.query_pairs(link, output_type="ndarray")
    n = len(centres)
    graph = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n)) if len(pairs) else coo_matrix((n, n), dtype=np.int8)
    comp = connected_components(graph, directed=False)[1]
    reach = np.zeros(int(comp.max()) + 1)
    np.maximum.at(reach, comp, outside_distance(centres[:, :2], lo, hi))
    for k, piece in enumerate(pieces):
        pts = np.asarray(piece, dtype=float).reshape(-1, 3)
        if not len(pts):
            continue
        d, idx = tree.query(pts, distance_upper_bound=link + 0.5 * voxel)
        hit = np.isfinite(d)
        if hit.any():
            out[k] = float(reach[comp[idx[hit]]].max())
    return out
