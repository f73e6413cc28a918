"""Camera and point geometry shared by the core and the plugins (numpy; scipy where a
function says so, imported when used): back-projection of depth, depth edges, voxels, plane
fits, URDF origins.

Frames follow ``fgs_core.types``: depth in metres along the camera's optical axis (OpenCV
camera frame), 0 or NaN missing; ``T_world_cam`` maps camera points to the world.
"""

from __future__ import annotations

import numpy as np

from fgs_core.types import CameraInfo

__all__ = ["backproject", "depth_edge_mask", "voxel_ids", "voxel_boxes", "column_boxes", "beneath_surface", "fit_plane", "urdf_origin"]


def backproject(depth: np.ndarray, camera: CameraInfo, mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """World points of the valid pixels of a depth image.

    Returns ``(points, pixel_index)``: (N,3) float64 world points and the (N,) flat pixel
    indices (``v * W + u``) they came from. A pixel is used when its depth is finite and > 0
    (and ``mask`` is true there); pixel (u, v) sits at column u, row v.
    """
    depth = np.asarray(depth, dtype=np.float64)
    H, W = depth.shape
    valid = np.isfinite(depth) & (depth > 0)
    if mask is not None:
        valid &= mask
    pix = np.flatnonzero(valid)
    z = depth.reshape(-1)[pix]
    v, u = np.divmod(pix, W)
    # element-wise (no BLAS call for 3x3 products: it stalls on busy machines)
    Ki = np.linalg.inv(np.asarray(camera.K, dtype=np.float64))
    x = (Ki[0, 0] * u + Ki[0, 1] * v + Ki[0, 2]) * z
    y = (Ki[1, 0] * u + Ki[1, 1] * v + Ki[1, 2]) * z
    zc = (Ki[2, 0] * u + Ki[2, 1] * v + Ki[2, 2]) * z
    T = np.asarray(camera.T_world_cam, dtype=np.float64)
    out = np.empty((len(pix), 3), dtype=np.float64)
    for r in range(3):
        out[:, r] = T[r, 0] * x + T[r, 1] * y + T[r, 2] * zc + T[r, 3]
    return out, pix


def depth_edge_mask(depth: np.ndarray, rel_jump: float) -> np.ndarray:
    """True at pixels whose depth jumps by more than ``rel_jump * depth`` to a 4-neighbour
    (flying pixels between a foreground edge and the background)."""
    d = np.asarray(depth, dtype=np.float32)
    d = np.where(np.isfinite(d) & (d > 0), d, np.nan)
    jump = np.zeros(d.shape, dtype=np.float32)
    for axis in (0, 1):
        diff = np.abs(np.diff(d, axis=axis))
        diff = np.nan_to_num(diff, nan=0.0)
        if axis == 0:
            jump[1:, :] = np.maximum(jump[1:, :], diff)
            jump[:-1, :] = np.maximum(jump[:-1, :], diff)
        else:
            jump[:, 1:] = np.maximum(jump[:, 1:], diff)
            jump[:, :-1] = np.maximum(jump[:, :-1], diff)
    with np.errstate(invalid="ignore"):
        return jump > rel_jump * np.nan_to_num(d, nan=np.inf)


def voxel_ids(points: np.ndarray, voxel_size: float, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Group points by voxel: returns ``(inverse, coords, shape)`` where ``inverse[i]`` is the
    voxel of point i, ``coords`` (M,3) int the voxels' integer coordinates from ``origin``,
    ``shape`` the grid size that holds them."""
    ijk = np.floor((np.asarray(points) - origin) / voxel_size).astype(np.int64)
    ijk -= ijk.min(axis=0) if len(ijk) else 0
    shape = ijk.max(axis=0) + 1 if len(ijk) else np.zeros(3, np.int64)
    key = (ijk[:, 0] * shape[1] + ijk[:, 1]) * shape[2] + ijk[:, 2]
    uniq, inverse = np.unique(key, return_inverse=True)
    coords = np.stack(np.unravel_index(uniq, tuple(int(s) for s in shape)), axis=1)
    return inverse.reshape(-1), coords, shape


def voxel_boxes(points: np.ndarray, voxel: float, pad: float = 0.0, columns: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned boxes over the ``voxel`` cells that (N,3) ``points`` occupy, each the
    bounding box of its points grown by ``pad`` on every side, so the boxes hug the surface
    and a hollow object stays hollow: (centres (B,3), half extents (B,3)), sorted by cell.
    With ``columns`` each vertical run of occupied cells is one box. Metres, the points'
    frame."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    cells, inverse = np.unique(np.floor(pts / voxel).astype(np.int64), axis=0, return_inverse=True)  # sorted x, y, z
    inverse = inverse.reshape(-1)
    if columns:
        same_column = np.all(cells[1:, :2] == cells[:-1, :2], axis=1) & (cells[1:, 2] == cells[:-1, 2] + 1)
        group_of_cell = np.r_[0, np.cumsum(~same_column)]
    else:
        group_of_cell = np.arange(len(cells))
    group = group_of_cell[inverse]
    n = int(group_of_cell[-1]) + 1
    lo = np.full((n, 3), np.inf)
    hi = np.full((n, 3), -np.inf)
    np.minimum.at(lo, group, pts)
    np.maximum.at(hi, group, pts)
    lo -= pad
    hi += pad
    return (lo + hi) / 2, (hi - lo) / 2


def fit_plane(points: np.ndarray, inlier_m: float, iterations: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int]:
    """RANSAC then least squares: (point on the plane, unit normal with z > 0, inlier count)."""
    best = None
    n = len(points)
    for _ in range(iterations):
        a, b, c = points[rng.choice(n, 3, replace=False)]
        normal = np.cross(b - a, c - a)
        length = np.linalg.norm(normal)
        if length < 1e-9:
            continue
        inl = np.abs((points - a) @ (normal / length)) < inlier_m
        if best is None or inl.sum() > best.sum():
            best = inl
    if best is None:
        return points.mean(axis=0), np.array([0.0, 0.0, 1.0]), 0
    inliers = points[best]
    centre = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centre, full_matrices=False)[2][2]
    return centre, normal * np.sign(normal[2] or 1.0), int(best.sum())


def urdf_origin(xyz: str | None, rpy: str | None) -> np.ndarray:
    """The 4x4 transform of a URDF ``<origin xyz=".." rpy="..">`` (strings as in the file,
    either may be None for zero): translation in metres, then fixed-axis roll, pitch, yaw in
    radians, as the URDF specification defines them."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [float(v) for v in (rpy or "0 0 0").split()]).as_matrix()
    T[:3, 3] = [float(v) for v in (xyz or "0 0 0").split()]
    return T


def column_boxes(points: np.ndarray, voxel: float, pad: float = 0.0015) -> tuple[np.ndarray, np.ndarray]:
    """Boxes over the occupied ``voxel`` cells of ``points``, each vertical run of cells
    merged into one box that is the bounding box of the run's points grown by ``pad``
    (so the boxes hug the surface instead of filling whole cells): (centres (B,3), half
    extents (B,3)), sorted by cell (``voxel_boxes`` with ``columns=True``)."""
    return voxel_boxes(points, voxel, pad, columns=True)


def beneath_surface(points: np.ndarray, owner: np.ndarray, radius: float, rise: float = 0.003) -> np.ndarray:
    """Mask of ``points`` (another object's, world frame, metres) that lie beneath the object
    ``owner``'s surface: some point of the owner within ``radius`` in xy stands no lower than
    ``rise`` under them (scipy). Such points are the owner's surface given to a neighbour at a
    mask's edge (a coaster's mask holds points of the top and sides of the soap on it: kept as
    the coaster's, they stand where the tool meets the soap and beside the soap as it is
    lifted, and every pick collides) or the neighbour's part under and against the owner,
    which a tool coming down onto the owner does not reach. An object standing on the owner, or
    the part of a neighbour that rises above it, is kept. The converse of
    ``fgs_planners.collision.carried_points``."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    q = np.asarray(owner, dtype=float).reshape(-1, 3)
    out = np.zeros(len(p), dtype=bool)
    if len(p) == 0 or len(q) == 0:
        return out
    from scipy.spatial import cKDTree

    lo, hi = q[:, :2].min(axis=0) - radius, q[:, :2].max(axis=0) + radius
    near = np.nonzero(np.all((p[:, :2] >= lo) & (p[:, :2] <= hi), axis=1))[0]
    if len(near) == 0:
        return out
    for i, nb in zip(near, cKDTree(q[:, :2]).query_ball_point(p[near, :2], radius)):
        if nb and q[nb, 2].max() >= p[i, 2] - rise:
            out[i] = True
    return out
