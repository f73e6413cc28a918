"""2-D polygons in the world's x,y plane (numpy; scipy's qhull for the hull): area, the convex
hull, inclusion, vertices pulled towards the centroid. Polygons are (M,2) arrays of x,y
vertices in metres, counter-clockwise."""

from __future__ import annotations

import numpy as np

__all__ = ["polygon_area", "convex_hull_2d", "pull_towards_centroid", "points_in_polygon", "share_within_hull"]


def polygon_area(poly: np.ndarray) -> float:
    """Signed area (m^2) of a polygon (M,2), positive for a counter-clockwise one."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def convex_hull_2d(
    xy: np.ndarray,
    degenerate: str = "points",
    pad: float = 1e-4,
    min_area: float = 1e-10,
    decimals: int | None = None,
    from_lowest: bool = False,
) -> np.ndarray:
    """Convex hull of (N,2) points, counter-clockwise (M,2), collinear points dropped (qhull).

    Degenerate input (fewer than three distinct points, all collinear) gives, with
    ``degenerate="points"``, the distinct points; with ``degenerate="box"``, the axis-aligned
    bounding box grown by ``pad`` (m), which is also what a hull of less than ``min_area``
    (m^2) gives (a footprint must have an inside). ``box`` of no points is a ValueError.
    ``decimals`` rounds the points first (nearly equal points become one); ``from_lowest``
    starts the polygon at its vertex of lowest x (then y), so that code that takes every
    k-th vertex gets the same ones whatever order the points came in."""
    if degenerate not in ("points", "box"):
        raise ValueError(f"degenerate must be 'points' or 'box', got {degenerate!r}")
    p = np.asarray(xy, dtype=float).reshape(-1, 2)
    if decimals is not None:
        p = np.unique(np.round(p, decimals), axis=0)
    hull = None
    if len(p) >= 3:
        from scipy.spatial import ConvexHull, QhullError

        try:
            hull = p[ConvexHull(p).vertices]  # qhull gives 2-D hull vertices counter-clockwise
        except (QhullError, ValueError):
            hull = None
    if hull is not None and from_lowest:
        hull = np.roll(hull, -int(np.lexsort((hull[:, 1], hull[:, 0]))[0]), axis=0)
    if degenerate == "points":
        return hull if hull is not None else np.unique(p, axis=0)
    if hull is not None and polygon_area(hull) > min_area:
        return hull
    if len(p) == 0:
        raise ValueError("convex_hull_2d: no points")
    lo, hi = p.min(axis=0) - pad, p.max(axis=0) + pad
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


def pull_towards_centroid(poly: np.ndarray, margin: float) -> np.ndarray:
    """Move the vertices of a convex polygon towards their mean by ``margin`` metres each
    (at most to half their distance). Not an inset by a distance (edges do not move by
    ``margin``): that is ``fgs_core.placement.shrink_polygon``."""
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


def share_within_hull(xy: np.ndarray, other_xy: np.ndarray, grow: float) -> float:
    """Share of the points ``xy`` (N,2) within ``grow`` metres of the convex hull of ``other_xy``
    (0 when either is too small for a hull)."""
    from scipy.spatial import ConvexHull, QhullError

    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    other_xy = np.asarray(other_xy, dtype=float).reshape(-1, 2)
    if len(xy) == 0 or len(other_xy) < 3:
        return 0.0
    try:
        eq = ConvexHull(other_xy).equations  # rows (nx, ny, c): n.p + c <= 0 inside, n unit
    except QhullError:
        return 0.0
    return float(np.mean((xy @ eq[:, :2].T + eq[:, 2]).max(axis=1) <= grow))
