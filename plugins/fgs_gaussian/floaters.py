"""Floaters: Gaussians outside the workspace that no view's depth supports.

The fit starts Gaussians on every pixel, the backdrop behind pixels without depth included,
and lets them move and grow to match colour. Outside the workspace many end as sheets in free
space or far behind the sensor's range: they help the input views' colour a little and are
noise in every other use (the exported ``scene.ply``, the viewer, a forecast rendered from a
new camera). A Gaussian is a *floater* when both hold:

- its centre lies outside the workspace box grown by ``margin_m`` on every side, and
- no view supports it: in each view where its centre projects inside the image, its
  distance along the optical axis lies more than ``max(tolerance_m, 2 * its largest scale)``
  outside the range of the valid depths within ``window_px`` pixels of that point (a window,
  so that a surface the sensor sees with scattered holes, a far floor, still supports its
  Gaussians), or there is no valid depth there at all.

Gaussians inside the (grown) workspace are never floaters, so the objects and the table the
scorers and the planner see do not change. Frames: world points, OpenCV cameras
(``CameraInfo.T_world_cam``), depth in metres along the optical axis (0 or NaN missing).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

__all__ = ["depth_supported", "floater_mask"]


def _depth_range(depth: np.ndarray, window_px: int) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of the valid depths within ``window_px`` of each pixel (inf, -inf: none)."""
    from scipy import ndimage

    d = np.asarray(depth, dtype=np.float64)
    ok = np.isfinite(d) & (d > 0)
    size = 2 * int(window_px) + 1
    lo = ndimage.minimum_filter(np.where(ok, d, np.inf), size=size, mode="constant", cval=np.inf)
    hi = ndimage.maximum_filter(np.where(ok, d, -np.inf), size=size, mode="constant", cval=-np.inf)
    return lo, hi


def depth_supported(means: np.ndarray, max_scales: np.ndarray, frames: Sequence[Any], tolerance_m: float,
                    window_px: int = 2) -> np.ndarray:
    """(N,) bool: the centre of Gaussian i lies on the observed surface of at least one frame
    (module doc)."""
    means = np.asarray(means, dtype=np.float64)
    tol = np.maximum(float(tolerance_m), 2.0 * np.asarray(max_scales, dtype=np.float64))
    out = np.zeros(len(means), dtype=bool)
    for f in frames:
        if f.depth is None:
            continue
        K = np.asarray(f.camera.K, dtype=np.float64)
        T_cam_world = np.linalg.inv(np.asarray(f.camera.T_world_cam, dtype=np.float64))
        pc = means @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
        z = pc[:, 2]
        front = z > 1e-6
        zs = np.where(front, z, 1.0)
        u = np.floor(K[0, 0] * pc[:, 0] / zs + K[0, 2]).astype(np.int64)
        v = np.floor(K[1, 1] * pc[:, 1] / zs + K[1, 2]).astype(np.int64)
        h, w = f.depth.shape[:2]
        inside = front & (u >= 0) & (u < w) & (v >= 0) & (v < h)
        lo, hi = _depth_range(f.depth, window_px)
        dlo, dhi = np.full(len(means), np.inf), np.full(len(means), -np.inf)
        dlo[inside], dhi[inside] = lo[v[inside], u[inside]], hi[v[inside], u[inside]]
        out |= inside & (z >= dlo - tol) & (z <= dhi + tol)
    return out


def floater_mask(means: np.ndarray, max_scales: np.ndarray, frames: Sequence[Any], workspace: Any,
                 margin_m: float, tolerance_m: float, window_px: int = 2) -> np.ndarray:
    """(N,) bool: Gaussian i is a floater (module doc). ``workspace``: an object with ``lower``
    and ``upper`` (3,) world bounds in metres, or None (then nothing is a floater)."""
    means = np.asarray(means, dtype=np.float64)
    if workspace is None or len(means) == 0:
        return np.zeros(len(means), dtype=bool)
    lo = np.asarray(workspace.lower, dtype=np.float64) - margin_m
    hi = np.asarray(workspace.upper, dtype=np.float64) + margin_m
    outside = ((means < lo) | (means > hi)).any(axis=1)
    if not outside.any():
        return outside
    out = np.zeros(len(means), dtype=bool)
    idx = np.nonzero(outside)[0]
    out[idx] = ~depth_supported(means[idx], np.asarray(max_scales)[idx], frames, tolerance_m, window_px)
    return out
