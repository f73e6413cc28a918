"""Cameras and sensor models: calibrated pinhole cameras in the OpenCV convention, the
OpenGL matrices PyBullet needs, a structured-light depth noise model and a detection noise
model. Pure numpy/scipy; every random draw comes from the ``rng`` passed in.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy import ndimage

from fgs_core.types import CameraInfo, Detection

__all__ = [
    "look_at",
    "camera_info",
    "gl_matrices",
    "depth_from_buffer",
    "apply_depth_noise",
    "noisy_detections",
    "ring_camera_poses",
]

# OpenCV camera (x right, y down, z forward) -> OpenGL camera (x right, y up, z backward)
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def look_at(eye: Sequence[float], target: Sequence[float], up: Sequence[float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``T_world_cam`` (4x4) of a camera at ``eye`` looking at ``target``, OpenCV convention."""
    eye = np.asarray(eye, float)
    f = np.asarray(target, float) - eye
    f /= np.linalg.norm(f)
    up = np.asarray(up, float)
    r = np.cross(f, up)
    if np.linalg.norm(r) < 1e-9:  # looking straight along up: pick any right vector
        r = np.cross(f, [1.0, 0.0, 0.0] if abs(f[0]) < 0.9 else [0.0, 1.0, 0.0])
    r /= np.linalg.norm(r)
    d = np.cross(f, r)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = r, d, f, eye
    return T


def ring_camera_poses(target, distance: float, height: float, azimuths_deg: Sequence[float]) -> list[np.ndarray]:
    """Cameras on a horizontal circle of radius ``distance`` around ``target`` at ``height``."""
    t = np.asarray(target, float)
    out = []
    for a in azimuths_deg:
        a = math.radians(float(a))
        eye = [t[0] + distance * math.cos(a), t[1] + distance * math.sin(a), float(height)]
        out.append(look_at(eye, t))
    return out


def camera_info(name: str, T_world_cam: np.ndarray, width: int, height: int, fov_deg: float) -> CameraInfo:
    """A pinhole camera with square pixels and vertical field of view ``fov_deg``, as PyBullet's
    TinyRenderer images it.

    Pixel (u, v) = (0, 0) is the centre of the top-left pixel (OpenCV). TinyRenderer samples
    pixel i at window coordinate i (not i + 0.5) and flips rows, so the principal point is
    (W/2, H/2 - 1) rather than a centred sensor's ((W-1)/2, (H-1)/2); measured by
    back-projecting rendered depth of the table plane (residual < 0.01 mm) and the centroids of
    rendered spheres.
    """
    fy = (height / 2.0) / math.tan(math.radians(fov_deg) / 2.0)
    K = np.array([[fy, 0.0, width / 2.0], [0.0, fy, height / 2.0 - 1.0], [0.0, 0.0, 1.0]])
    return CameraInfo(name=name, K=K, width=int(width), height=int(height), T_world_cam=np.asarray(T_world_cam, float))


def gl_matrices(cam: CameraInfo, near: float, far: float) -> tuple[list[float], list[float]]:
    """PyBullet's (column-major) view and projection matrices for ``cam``."""
    T_gl = cam.T_world_cam @ _CV_TO_GL
    view = np.linalg.inv(T_gl)
    fy = cam.K[1, 1]
    fov = 2.0 * math.degrees(math.atan((cam.height / 2.0) / fy))
    aspect = cam.width / cam.height
    f = 1.0 / math.tan(math.radians(fov) / 2.0)
    proj = np.array(
        [
            [f / aspect, 0, 0, 0],
            [0, f, 0, 0],
            [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
            [0, 0, -1, 0],
        ]
    )
    return view.T.reshape(-1).tolist(), proj.T.reshape(-1).tolist()


def depth_from_buffer(zbuf: np.ndarray, near: float, far: float) -> np.ndarray:
    """Metric depth along the optical axis from an OpenGL depth buffer in [0,1]; the far plane
    (nothing hit) becomes 0 (missing)."""
    zbuf = np.asarray(zbuf, dtype=np.float64)
    depth = far * near / (far - (far - near) * zbuf)
    depth[zbuf >= 1.0 - 1e-7] = 0.0
    return depth.astype(np.float32)


def _disk(radius: int) -> np.ndarray:
    r = int(radius)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return (xx * xx + yy * yy) <= r * r + 0.25


def apply_depth_noise(depth: np.ndarray, rng: np.random.Generator, model, fx: float = 0.0) -> np.ndarray:
    """A structured-light sensor's depth: lateral jitter, projector shadows beside nearer
    surfaces, axial noise growing with depth^2, dropout at depth discontinuities, random holes
    and isolated missing pixels (0 = missing).

    ``model`` is a ``fgs_sim.config.DepthNoiseConfig``; ``depth`` (H,W) metres, 0 = missing;
    ``fx`` the focal length in pixels (0: no shadows).
    """
    d = np.asarray(depth, dtype=np.float32)
    H, W = d.shape
    valid = d > 0
    # lateral jitter: each pixel reads its depth from a slightly displaced pixel
    if model.lateral_sigma_px > 0:
        dy = np.rint(rng.normal(0.0, model.lateral_sigma_px, size=(H, W))).astype(np.int64)
        dx = np.rint(rng.normal(0.0, model.lateral_sigma_px, size=(H, W))).astype(np.int64)
        yy = np.clip(np.arange(H)[:, None] + dy, 0, H - 1)
        xx = np.clip(np.arange(W)[None, :] + dx, 0, W - 1)
        d = d[yy, xx]
        valid = d > 0
    # projector shadow: the projector sits ``baseline_m`` to the camera's right (+u), so a
    # background pixel k columns left of a nearer surface is not lit when the disparity jump
    # f b (1/z_near - 1/z_far) reaches k (the nearer surface blocks the projector's ray)
    if model.baseline_m > 0 and fx > 0:
        fb = float(fx) * float(model.baseline_m)
        inv = np.where(valid, 1.0 / np.maximum(d, 1e-6), 0.0)
        shadow = np.zeros((H, W), dtype=bool)
        kmax = int(min(model.max_shadow_px, W - 1))
        for k in range(1, kmax + 1):
            right = np.zeros_like(inv)
            right[:, :-k] = inv[:, k:]  # the surface k pixels to the right
            shadow |= valid & (right > 0) & (fb * (right - inv) >= k)
        valid_before_shadow = valid
        d = np.where(shadow, 0.0, d).astype(np.float32)
        valid = valid_before_shadow & ~shadow
    # axial noise (Nguyen et al.): sigma(z) = a + b (z - z0)^2
    sigma = model.sigma_base_m + model.sigma_quad_m * (d - model.sigma_ref_depth_m) ** 2
    out = d + rng.normal(0.0, 1.0, size=(H, W)).astype(np.float32) * sigma.astype(np.float32)
    # dropout at depth edges (shadows of the projector, mixed pixels)
    d_inf = np.where(valid, d, np.float32(1e3))
    span = ndimage.maximum_filter(d_inf, size=3) - ndimage.minimum_filter(d_inf, size=3)
    edge = span > model.edge_threshold_m
    drop = edge & (rng.random((H, W)) < model.edge_dropout_prob)
    # small holes
    n_holes = int(rng.poisson(model.hole_rate * H * W))
    if n_holes > 0:
        rmin, rmax = int(model.hole_radius_px[0]), int(model.hole_radius_px[-1])
        holes = np.zeros((H, W), dtype=bool)
        cy = rng.integers(0, H, size=n_holes)
        cx = rng.integers(0, W, size=n_holes)
        rr = rng.integers(rmin, rmax + 1, size=n_holes)
        for y, x, r in zip(cy, cx, rr):
            k = _disk(int(r))
            y0, y1 = max(y - r, 0), min(y + r + 1, H)
            x0, x1 = max(x - r, 0), min(x + r + 1, W)
            holes[y0:y1, x0:x1] |= k[y0 - (y - r) : y1 - (y - r), x0 - (x - r) : x1 - (x - r)]
        drop |= holes
    drop |= rng.random((H, W)) < model.pixel_dropout_prob
    drop |= ~valid | (out < model.min_range_m) | (out > model.max_range_m)
    out[drop] = 0.0
    return out.astype(np.float32)


def noisy_detections(
    masks: Sequence[tuple[np.ndarray, str]],
    vocabulary: Sequence[str],
    rng: np.random.Generator,
    model,
    enabled: bool = True,
) -> tuple[Detection, ...]:
    """Detections from ground-truth instance masks ``(mask, label)`` through a noise model
    (``fgs_sim.config.DetectionNoiseConfig``): misses, eroded/dilated masks, wrong labels drawn
    from ``vocabulary``. The order is shuffled, as a detector's would be. With ``enabled=False``
    every mask with at least ``min_visible_px`` pixels is passed through with confidence 1."""
    out: list[Detection] = []
    lo, hi = float(model.confidence_range[0]), float(model.confidence_range[-1])
    for mask, label in masks:
        if int(mask.sum()) < int(model.min_visible_px):
            continue
        if not enabled:
            out.append(Detection(mask=mask, label=label, confidence=1.0))
            continue
        if rng.random() < model.miss_prob:
            continue
        k = int(rng.integers(-model.max_mask_morph_px, model.max_mask_morph_px + 1)) if model.max_mask_morph_px > 0 else 0
        m = mask
        if k > 0:
            m = ndimage.binary_dilation(mask, iterations=k)
        elif k < 0:
            eroded = ndimage.binary_erosion(mask, iterations=-k)
            m = eroded if eroded.sum() >= max(1, int(model.min_visible_px) // 2) else mask
        lab = label
        others = [v for v in vocabulary if v != label]
        if others and rng.random() < model.wrong_label_prob:
            lab = others[int(rng.integers(len(others)))]
        out.append(Detection(mask=np.asarray(m, dtype=bool), label=lab, confidence=float(rng.uniform(lo, hi))))
    order = rng.permutation(len(out)) if enabled and out else np.arange(len(out))
    return tuple(out[i] for i in order)
