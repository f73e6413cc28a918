"""Support surfaces an object offers, estimated from its points' top-down height map.

A *container* (bowl, box, tray) has an interior lower than its rim: the surface is the
interior region whose height is below the middle of the wall, at the floor's height. A
*flat* object (sponge, book, closed box) has a top where most of its footprint is within a
few millimetres of its highest points.
"""

from __future__ import annotations

import numpy as np

from fgs_core.types import SupportSurface

from fgs_pointcloud.geometry import convex_hull_2d, points_in_polygon, shrink_polygon

__all__ = ["estimate_supports"]


def _height_map(points: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Max z per xy cell: returns (hm (nx,ny) with NaN empty, cell centres x (nx,), y (ny,))."""
    xy = points[:, :2]
    lo = xy.min(axis=0)
    ij = np.floor((xy - lo) / cell).astype(np.int64)
    nx, ny = ij.max(axis=0) + 1
    hm = np.full((nx, ny), -np.inf)
    np.maximum.at(hm, (ij[:, 0], ij[:, 1]), points[:, 2])
    hm[~np.isfinite(hm)] = np.nan
    xs = lo[0] + (np.arange(nx) + 0.5) * cell
    ys = lo[1] + (np.arange(ny) + 0.5) * cell
    return hm, xs, ys


def estimate_supports(
    points: np.ndarray,
    table_height: float,
    cell: float = 0.005,
    container_min_wall: float = 0.012,
    flat_tol: float = 0.006,
    flat_min_fraction: float = 0.5,
    min_cells: int = 6,
) -> tuple[SupportSurface, ...]:
    """The support surfaces of an object from its (N,3) world points (metres).

    Returns at most one surface: a ``container`` (interior polygon, floor height, wall height
    above the floor) when the interior sits at least ``container_min_wall`` below the rim (or
    is unseen inside a rim that high: a deep cup, floor taken at its lowest point), or
    a ``flat`` top when at least ``flat_min_fraction`` of the footprint cells lie within
    ``flat_tol`` of the top; otherwise none (a round fruit, a tool lying on its side).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) < 20:
        return ()
    hm, xs, ys = _height_map(pts, cell)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    filled = np.isfinite(hm)
    if filled.sum() < min_cells:
        return ()
    hull = convex_hull_2d(pts[:, :2])
    if len(hull) < 3:
        return ()
    top = float(np.nanpercentile(hm, 98))
    rim = top
    # Interior: the hull shrunk well away from the walls.
    extent = np.ptp(hull, axis=0)
    inner = shrink_polygon(hull, 0.3 * float(min(extent)))
    cxy = np.c_[X[filled], Y[filled]]
    hv = hm[filled]
    in_inner = points_in_polygon(cxy, inner)
    inner_cells = points_in_polygon(np.c_[X.ravel(), Y.ravel()], inner).sum()
    inner_fill = in_inner.sum() / max(int(inner_cells), 1)
    floor_lo = float(pts[:, 2].min())
    if in_inner.sum() >= min_cells:
        interior_h = hv[in_inner]
        floor = float(np.percentile(interior_h, 20))
        wall = rim - floor
        if wall >= container_min_wall and float(np.median(interior_h)) < rim - 0.5 * container_min_wall:
            low = hv < floor + 0.5 * wall
            low_xy = cxy[low & points_in_polygon(cxy, shrink_polygon(hull, 0.5 * cell))]
            if len(low_xy) >= 3:
                poly = convex_hull_2d(low_xy)
                if len(poly) >= 3:
                    return (SupportSurface(polygon=poly, height=floor, wall_height=float(wall), kind="container"),)
    if inner_cells >= min_cells and inner_fill < 0.3 and rim - floor_lo >= container_min_wall:
        # A deep, narrow container (a cup): the cameras see its rim and walls but not its
        # floor. A solid object would show its top here. Floor at the lowest point seen.
        poly = shrink_polygon(hull, 2 * cell)
        return (SupportSurface(polygon=poly, height=floor_lo, wall_height=float(rim - floor_lo), kind="container"),)
    # Flat top.
    near_top = hv >= top - flat_tol
    top_covers_inside = inner_cells < min_cells or inner_fill >= 0.6
    if near_top.sum() >= min_cells and near_top.mean() >= flat_min_fraction and top_covers_inside and top - table_height > 0.003:
        poly = convex_hull_2d(cxy[near_top])
        if len(poly) >= 3:
            return (SupportSurface(polygon=poly, height=float(np.median(hv[near_top])), wall_height=0.0, kind="flat"),)
    return ()
