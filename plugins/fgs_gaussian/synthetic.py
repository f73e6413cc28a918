"""A synthetic tabletop made of Gaussians, rendered into multi-view RGB-D observations.

Used by the tests and the benchmark where the simulator is not wanted: a textured table top at
z = 0, a red sphere ("apple"), an open hemispherical shell ("bowl") and optionally a green box
("block"), seen by four cameras around the workspace. Depth is the rendered depth (metres),
missing (NaN) where the accumulated opacity is under 0.5; detections are the rendered
instance masks with their labels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fgs_core.testing.scenes import look_at_camera
from fgs_core.types import Bounds, CameraInfo, Detection, Observation, RGBDFrame


@dataclass
class SyntheticScene:
    """Ground truth of a synthetic tabletop: Gaussian parameters and per-Gaussian labels."""

    means: np.ndarray
    quats: np.ndarray
    scales: np.ndarray
    opacities: np.ndarray
    colors: np.ndarray
    instance: np.ndarray  # (N,) index into labels, -1 for the table
    labels: tuple[str, ...]


def look_at(name: str, eye, target, width: int = 320, height: int = 240, fov_deg: float = 60.0) -> CameraInfo:
    """A pinhole camera at ``eye`` looking at ``target`` (OpenCV frame, world z up), principal
    point at the centre pixel's centre."""
    return look_at_camera(name, eye, target, width, height, fov_deg, pixel_centers=True)


def default_cameras(width: int = 320, height: int = 240, n: int = 4) -> list[CameraInfo]:
    target = np.array([0.5, 0.0, 0.02])
    cams = []
    for k in range(n):
        a = np.radians(-150 + 300.0 * k / max(1, n - 1)) if n > 1 else np.pi
        eye = target + np.array([0.45 * np.cos(a), 0.45 * np.sin(a), 0.45])
        cams.append(look_at(f"cam{k}", eye, target, width, height))
    return cams


def make_scene(seed: int = 0, distractor: bool = True, spacing: float = 0.005) -> SyntheticScene:
    """The ground-truth Gaussians (positions in metres, world frame, table top at z = 0)."""
    rng = np.random.default_rng(seed)
    parts = []

    def add(points, colors, scale, inst, flat_normal=None):
        n = len(points)
        q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        s = np.tile(np.asarray(scale, dtype=float), (n, 1))
        parts.append((points, q, s, np.full(n, 0.95), colors, np.full(n, inst)))

    # table top with a two-tone wood-like texture
    xs = np.arange(0.15, 0.85, spacing)
    ys = np.arange(-0.4, 0.4, spacing)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    P = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], axis=1)
    stripes = 0.5 + 0.5 * np.sin(X.ravel() * 90.0 + 3.0 * np.sin(Y.ravel() * 25.0))
    check = ((np.floor(X.ravel() / 0.05) + np.floor(Y.ravel() / 0.05)) % 2) * 0.15
    base = np.array([0.62, 0.45, 0.30])
    col = np.clip(base[None] * (0.75 + 0.35 * stripes[:, None]) + check[:, None], 0, 1)
    add(P, col, [spacing * 0.7, spacing * 0.7, 0.0008], -1)

    labels = ["apple", "bowl"] + (["block"] if distractor else [])
    off = rng.uniform(-0.03, 0.03, size=(3, 2))
    # apple: sphere
    c = np.array([0.45 + off[0, 0], -0.12 + off[0, 1], 0.035])
    n = 1800
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pts = c + 0.035 * d
    shade = 0.75 + 0.25 * d[:, 2:3]
    add(pts, np.clip(np.array([0.85, 0.12, 0.10]) * shade + rng.normal(0, 0.02, (n, 3)), 0, 1), [0.004, 0.004, 0.004], 0)
    # bowl: open hemispherical shell, outer and inner surface
    c = np.array([0.52 + off[1, 0], 0.10 + off[1, 1], 0.06])
    n = 3000
    d = rng.normal(size=(n, 3))
    d[:, 2] = -np.abs(d[:, 2])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pts = np.concatenate([c + 0.06 * d, c + 0.055 * d])
    cols = np.concatenate([np.tile([0.15, 0.30, 0.80], (n, 1)), np.tile([0.35, 0.55, 0.95], (n, 1))])
    add(pts, cols, [0.004, 0.004, 0.004], 1)
    if distractor:
        c = np.array([0.62 + off[2, 0], -0.16 + off[2, 1], 0.025])
        n = 1500
        u = rng.uniform(-1, 1, size=(n, 3))
        ax = rng.integers(0, 3, n)
        u[np.arange(n), ax] = np.sign(u[np.arange(n), ax] + 1e-9)
        keep = ~((ax == 2) & (u[:, 2] < 0))
        pts = c + 0.025 * u[keep]
        add(pts, np.tile([0.2, 0.7, 0.25], (keep.sum(), 1)), [0.003, 0.003, 0.003], 2)
    means, quats, scales, opac, colors, inst = (np.concatenate(x) for x in zip(*parts))
    return SyntheticScene(means, quats, scales, opac, colors, inst.astype(int), tuple(labels))


def render_observation(scene: SyntheticScene, cameras=None, depth_noise: float = 0.0, seed: int = 0) -> Observation:
    """Render RGB-D frames with detections of ``scene`` from ``cameras`` (default: four views)."""
    import torch

    from fgs_gaussian.rasterizer import CPURasterizer, PinholeView

    cameras = cameras or default_cameras()
    rng = np.random.default_rng(seed)
    K = len(scene.labels)
    onehot = np.zeros((len(scene.means), K))
    obj = scene.instance >= 0
    onehot[np.nonzero(obj)[0], scene.instance[obj]] = 1.0
    vals = torch.tensor(np.concatenate([scene.colors, onehot], axis=1), dtype=torch.float32)
    args = [torch.tensor(a, dtype=torch.float32) for a in (scene.means, scene.quats, scene.scales, scene.opacities)]
    r = CPURasterizer()
    frames = []
    for cam in cameras:
        with torch.no_grad():
            v, d, a = (t.numpy().copy() for t in r.render(*args, vals, PinholeView.from_camera(cam)))
        rgb = np.clip(v[..., :3], 0, 1)
        valid = a > 0.5
        depth = np.where(valid, d / np.maximum(a, 1e-6), np.nan).astype(np.float32)
        if depth_noise > 0:
            depth = depth + rng.normal(0, depth_noise, depth.shape).astype(np.float32) * depth
        dets = []
        inst = v[..., 3:]
        best = inst.argmax(axis=-1) if K else np.zeros(a.shape, int)
        for k, label in enumerate(scene.labels):
            mask = (best == k) & (inst[..., k] > 0.5 * a) & valid
            if mask.sum() > 10:
                dets.append(Detection(mask=mask, label=label, confidence=1.0))
        frames.append(RGBDFrame(rgb=(rgb * 255 + 0.5).astype(np.uint8), depth=depth, camera=cam, detections=tuple(dets)))
    ws = Bounds(lower=np.array([0.15, -0.4, -0.02]), upper=np.array([0.85, 0.4, 0.3]))
    return Observation(frames=tuple(frames), robot=None, workspace=ws, table_height=0.0)


def depth_error_on_objects(scene, obs, missed_m: float | None = None) -> float:
    """Median |rendered - observed| depth (metres) over the pixels the frames' detections mark
    and the frame has depth for (finite, above 0). With ``missed_m``, such pixels the render
    leaves empty count as an error of ``missed_m`` metres; without it they are left out."""
    errs = []
    for f in obs.frames:
        r = scene.render(f.camera)
        m = np.zeros(f.depth.shape, bool)
        for d in f.detections:
            m |= d.mask
        m &= np.isfinite(f.depth) & (f.depth > 0)
        errs.append(np.abs(r.depth[m & (r.depth > 0)] - f.depth[m & (r.depth > 0)]))
        if missed_m is not None:
            errs.append(np.full(int((m & (r.depth <= 0)).sum()), float(missed_m)))
    e = np.concatenate(errs)
    return float(np.median(e)) if len(e) else float("inf")


def psnr(scene, obs) -> float:
    """Mean PSNR (dB) of the scene rendered from every frame's camera against the frame's rgb."""
    vals = []
    for f in obs.frames:
        r = scene.render(f.camera)
        mse = np.mean((r.rgb.astype(float) - f.rgb.astype(float)) ** 2) / 255.0**2
        vals.append(10 * np.log10(1.0 / max(mse, 1e-12)))
    return float(np.mean(vals))
