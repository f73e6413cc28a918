"""Geometry helpers for RGB-D point clouds: input checks, back-projection, voxels, polygons.

Frames follow ``fgs_core.types``: depth in metres along the camera's optical axis (OpenCV
camera frame), 0 or NaN missing; ``T_world_cam`` maps camera points to the world.
"""

from __future__ import annotations

import numpy as np

from fgs_core.geometry import backproject, depth_edge_mask, voxel_ids  # re-exported: shared with the core and the detectors
from fgs_core.validation import validate_observation  # re-exported: the pointcloud's input checks are the shared ones

__all__ = [
    "validate_observation",
    "backproject",
    "depth_edge_mask",
    "voxel_ids",
    "convex_hull_2d",
    "shrink_polygon",
    "points_in_polygon",
]


def convex_hull_2d(xy: np.ndarray) -> np.ndarray:
    """Convex hull of (N,2) points, counter-clockwise (M,2); degenerate inputs (fewer than
    three distinct or collinear points) give the distinct points."""
    p = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(p) < 3:
        return np.unique(p, axis=0)
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(p)
    except (QhullError, ValueError):
        return np.unique(p, axis=0)
    return p[hull.vertices]  # qhull gives 2-D hull vertices counter-clockwise


def shrink_polygon(poly: np.ndarray, margin: float) -> np.ndarray:
    """Move the vertices of a convex polygon towards its centroid by ``margin`` metres
    (at most to half their distance)."""
    poly = np.asarray(poly, dtype=float)
    if len(poly) == 0 or margin <= 0:
        return poly
    c = poly.mean(axis=0)
    d = poly - c
    r = np.linalg.norm(d, axis=1, keepdims=True)
    scale = np.maximum(r - margin, 0.5 * r) / np.maximum(r, 1e-12)
    return c + d * scale


def points_in_polygon(xy: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Boolean mask of (N,2) points inside a convex counter-clockwise polygon (M,2)."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    poly = np.asarray(poly, dtype=float)
    if len(poly) < 3:
        return np.zeros(len(xy), dtype=bool)
    a = poly
    b = np.roll(poly, -1, axis=0)
    e = b - a
    rel = xy[:, None, :] - a[None, :, :]
    cross = e[None, :, 0] * rel[:, :, 1] - e[None, :, 1] * rel[:, :, 0]
    return np.all(cross >= -1e-12, axis=1)
