"""Camera geometry shared by the core and the plugins (numpy only).

Frames follow ``fgs_core.types``: depth in metres along the camera's optical axis (OpenCV
camera frame), 0 or NaN missing; ``T_world_cam`` maps camera points to the world.
"""

from __future__ import annotations

import numpy as np

from fgs_core.types import CameraInfo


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
