"""The visual hull of one object's masks: where an object stands whose depth is mostly missing.

A clear bottle or a black bag gives depth on a fifth to a third of its mask's pixels (holes
where the light passes or is swallowed), so its fused points are a few patches and the
planner moves the arm through the rest. Its masks still outline it in every view. The hull
is the space that projects into the object's mask in every view that has one, except where
something nearer hides it there, and that no view sees through: a voxel is carved by a view
when it projects outside that view's mask and the pixel has no depth or a depth behind it, or
(in a view without a mask of the object) when the pixel's depth lies behind it. What is left
and inside at least ``min_views`` masks is the hull: larger than the object, never smaller
where the masks are whole, which is what a collision check wants. World frame, metres; numpy.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from fgs_core.types import CameraInfo

__all__ = ["visual_hull"]


def _grid(lower: np.ndarray, upper: np.ndarray, step: float) -> tuple[np.ndarray, tuple[int, ...]]:
    """The centres of the cells of ``step`` filling the box, (N,3) in C order, and the grid's shape."""
    axes = [np.arange(lo + 0.5 * step, hi, step) for lo, hi in zip(lower, upper)]
    shape = tuple(len(a) for a in axes)
    if 0 in shape:
        return np.zeros((0, 3)), shape
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([x.reshape(-1) for x in g], axis=1), shape


def _carve(points: np.ndarray, views: Sequence[tuple[CameraInfo, np.ndarray, np.ndarray | None]], depth_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """(kept (N,) bool, the number of masks each point falls in (N,)) for ``points`` against
    ``views``: (camera, depth image, the object's mask or None) each."""
    keep = np.ones(len(points), bool)
    in_masks = np.zeros(len(points), np.int64)
    for cam, depth, mask in views:
        uv, z = cam.project(points)
        H, W = depth.shape
        u, v = np.floor(uv[:, 0]).astype(np.int64), np.floor(uv[:, 1]).astype(np.int64)
        inside = (z > 0) & (u >= 0) & (u < W) & (v >= 0) & (v < H)
        idx = np.flatnonzero(inside)
        d = depth[v[idx], u[idx]]
        valid = np.isfinite(d) & (d > 0)
        behind = valid & (d > z[idx] + depth_tol)  # the view sees past the point: free space
        if mask is None:
            keep[idx[behind]] = False
            continue
        m = mask[v[idx], u[idx]]
        hidden = valid & (d < z[idx] - depth_tol)  # something nearer covers the point in this view
        keep[idx[~m & ~hidden]] = False
        in_masks[idx[m]] += 1
    return keep, in_masks


def visual_hull(views: Sequence[tuple[CameraInfo, np.ndarray, np.ndarray | None]], lower: Sequence[float], upper: Sequence[float],
                step: float, coarse: float = 0.012, depth_tol: float = 0.01, min_views: int = 2, shell: bool = True) -> np.ndarray:
    """(K,3) points ``step`` apart filling (or, with ``shell``, bounding) the visual hull of one
    object within the box ``lower``..``upper`` (the workspace above the table). ``views``:
    (camera, depth image in metres, the object's (H,W) mask or None where no mask of it was
    given) per frame. Found on a ``coarse`` grid first, then refined at ``step`` within the
    coarse hull's box grown by one coarse cell."""
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    if not any(m is not None and np.any(m) for _, _, m in views):
        return np.zeros((0, 3))
    pts, _ = _grid(lo, hi, coarse)
    keep, n = _carve(pts, views, depth_tol + coarse)
    pts = pts[keep & (n >= min_views)]
    if len(pts) == 0:
        return np.zeros((0, 3))
    box_lo, box_hi = np.maximum(pts.min(axis=0) - coarse, lo), np.minimum(pts.max(axis=0) + coarse, hi)
    fine, shape = _grid(box_lo, box_hi, step)
    keep, n = _carve(fine, views, depth_tol)
    ok = keep & (n >= min_views)
    if not shell or not ok.any():
        return fine[ok]
    occ = ok.reshape(shape)
    from scipy import ndimage

    inner = ndimage.binary_erosion(occ, structure=ndimage.generate_binary_structure(3, 1))
    return fine[(occ & ~inner).reshape(-1)]
