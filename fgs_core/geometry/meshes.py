"""Triangle meshes of collision geometry (numpy; scipy's qhull): the convex hull of points,
axis-aligned boxes, and the column boxes that hug a point set. World frame, metres; a mesh is
(vertices (V,3), triangles (F,3))."""

from __future__ import annotations

import numpy as np

from fgs_core.geometry.points import column_boxes

__all__ = ["hull_mesh", "box_mesh", "column_mesh"]


def hull_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V,3), triangles (F,3)) of the convex hull of ``points``."""
    from scipy.spatial import ConvexHull

    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    try:
        h = ConvexHull(pts)
        used = np.unique(h.simplices)
        remap = -np.ones(len(pts), dtype=int)
        remap[used] = np.arange(len(used))
        return pts[used], remap[h.simplices]
    except Exception:  # flat point sets: their bounding box, 1 mm thick at least
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        hi = np.maximum(hi, lo + 1e-3)
        return box_mesh(((lo + hi) / 2)[None], (hi - lo)[None])


_CUBE_V = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
_CUBE_F = np.array(
    [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
     [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
)


def box_mesh(centers: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (8B,3), triangles (12B,3)) of B axis-aligned boxes of full ``sizes`` (B,3) at ``centers``."""
    n = len(centers)
    v = centers[:, None, :] + _CUBE_V[None] * np.asarray(sizes).reshape(-1, 1, 3)
    f = _CUBE_F[None] + 8 * np.arange(n)[:, None, None]
    return v.reshape(-1, 3), f.reshape(-1, 3)


def column_mesh(
    points: np.ndarray, voxel: float, min_z: float | None = None, min_points: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes hugging ``points`` (``column_boxes``) as a mesh: (vertices, triangles, box
    centres (B,3)). ``min_z``: only the points above it (a container's walls without its
    floor); ``min_points``: only cells holding at least this many points (drops stray
    noisy points)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if min_z is not None:
        pts = pts[pts[:, 2] > min_z]
    if min_points > 1 and len(pts):
        _, inv, counts = np.unique(np.floor(pts / voxel).astype(np.int64), axis=0, return_inverse=True, return_counts=True)
        pts = pts[counts[inv.reshape(-1)] >= min_points]
    if len(pts) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3))
    centers, halves = column_boxes(pts, voxel)
    v, f = box_mesh(centers, 2 * halves)
    return v, f, centers
