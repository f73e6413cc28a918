"""Synthetic RGB-D observations by exact ray casting of simple shapes on a table (z = 0).

Shapes: spheres (an apple), axis-aligned boxes (a sponge, a block), open bowls (a spherical
cap shell). Each frame gets the true per-pixel instance ids, detections made from them (with
optional noise: a missed mask, a wrong label, or none at all) and depth noise. Numpy only:
conformance suites, plugin tests and benchmarks use it without a simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fgs_core.testing.scenes import look_at_camera
from fgs_core.types import Bounds, CameraInfo, Detection, Observation, RGBDFrame

TABLE_COLOR = (0.55, 0.45, 0.35)


@dataclass
class Shape:
    kind: str  # "sphere", "box", "bowl"
    label: str
    center: tuple  # sphere: centre; box: centre; bowl: (x, y) of its axis, base on the table
    size: tuple  # sphere: (r,); box: (sx, sy, sz); bowl: (R, h) sphere radius and depth
    color: tuple

    def bowl_rim_radius(self) -> float:
        R, h = self.size
        return float(np.sqrt(R * R - (R - h) ** 2))

    def contains(self, p: np.ndarray, tol: float = 0.004) -> np.ndarray:
        """Points within ``tol`` of the shape's solid (for IoU-style checks)."""
        c = np.asarray(self.center, dtype=float)
        if self.kind == "sphere":
            return np.linalg.norm(p - c, axis=1) <= self.size[0] + tol
        if self.kind == "box":
            return np.all(np.abs(p - c) <= np.asarray(self.size) / 2 + tol, axis=1)
        R, h = self.size
        cc = np.array([c[0], c[1], R])
        d = np.linalg.norm(p - cc, axis=1)
        return (np.abs(d - R) <= tol + 0.002) & (p[:, 2] <= h + tol)


def _ray_hits(shape: Shape, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Distance along each ray (N,) to the first hit, inf for none; d are unit directions."""
    n = len(d)
    t = np.full(n, np.inf)
    c = np.asarray(shape.center, dtype=float)
    if shape.kind in ("sphere", "bowl"):
        if shape.kind == "sphere":
            cc, r = c, shape.size[0]
        else:
            R, h = shape.size
            cc, r = np.array([c[0], c[1], R]), R
        oc = o - cc
        b = d @ oc
        disc = b * b - (oc @ oc - r * r)
        ok = disc >= 0
        sq = np.sqrt(np.where(ok, disc, 0))
        for cand in (-b - sq, -b + sq):
            z = o[2] + cand * d[:, 2]
            good = ok & (cand > 1e-6) & np.isinf(t)
            if shape.kind == "bowl":
                good &= z <= shape.size[1]
            t = np.where(good, cand, t)
        return t
    half = np.asarray(shape.size, dtype=float) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (c - half - o) / d
        t2 = (c + half - o) / d
    tmin = np.nanmax(np.minimum(t1, t2), axis=1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=1)
    ok = (tmax >= tmin) & (tmin > 1e-6)
    t[ok] = tmin[ok]
    return t


def _normal(shape: Shape, p: np.ndarray) -> np.ndarray:
    c = np.asarray(shape.center, dtype=float)
    if shape.kind == "sphere":
        n = p - c
    elif shape.kind == "bowl":
        n = np.array([c[0], c[1], shape.size[0]]) - p
    else:
        q = (p - c) / (np.asarray(shape.size) / 2)
        n = np.zeros_like(p)
        k = np.abs(q).argmax(axis=1)
        n[np.arange(len(p)), k] = np.sign(q[np.arange(len(p)), k])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)


def render_frame(shapes, cam: CameraInfo, rng=None, depth_noise: float = 0.0, dropout: float = 0.0,
                 table_xy: tuple = ((-0.1, 1.1), (-0.7, 0.7))):
    """Ray-cast one view: returns (rgb uint8, depth float32 with NaN missing, instance int (-1 table, -2 nothing)).
    The table is the rectangle ``table_xy`` ((x0, x1), (y0, y1), metres) of the plane z = 0."""
    H, W = cam.height, cam.width
    v, u = np.mgrid[0:H, 0:W]
    rays = np.stack([u.ravel(), v.ravel(), np.ones(H * W)], 1) @ np.linalg.inv(cam.K).T
    T = cam.T_world_cam
    dw = rays @ T[:3, :3].T
    norm = np.linalg.norm(dw, axis=1)
    dunit = dw / norm[:, None]
    o = T[:3, 3]
    best = np.full(H * W, np.inf)
    inst = np.full(H * W, -2, dtype=np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        tt = -o[2] / dunit[:, 2]
    pt = o + tt[:, None] * dunit
    (x0, x1), (y0, y1) = table_xy
    table = (tt > 0) & (pt[:, 0] > x0) & (pt[:, 0] < x1) & (pt[:, 1] > y0) & (pt[:, 1] < y1)
    best[table] = tt[table]
    inst[table] = -1
    for i, s in enumerate(shapes):
        t = _ray_hits(s, o, dunit)
        closer = t < best
        best[closer] = t[closer]
        inst[closer] = i
    hit = np.isfinite(best)
    p = o + np.where(hit, best, 0.0)[:, None] * dunit  # rays that hit nothing: unused
    rgb = np.zeros((H * W, 3))
    rgb[inst == -1] = TABLE_COLOR
    light = np.array([0.3, -0.2, 0.93])
    light /= np.linalg.norm(light)
    for i, s in enumerate(shapes):
        m = inst == i
        if m.any():
            shade = 0.6 + 0.4 * np.clip(_normal(s, p[m]) @ light, 0, 1)
            rgb[m] = np.asarray(s.color)[None, :] * shade[:, None]
    depth = np.where(hit, best / norm, np.nan)  # z along the optical axis
    rng = rng or np.random.default_rng(0)
    if depth_noise > 0:
        depth = depth + rng.normal(size=depth.shape) * depth_noise * depth**2
    if dropout > 0:
        depth[rng.random(depth.shape) < dropout] = np.nan
    return (
        (np.clip(rgb, 0, 1) * 255).astype(np.uint8).reshape(H, W, 3),
        depth.astype(np.float32).reshape(H, W),
        inst.reshape(H, W),
    )


def default_cameras(width: int = 320, height: int = 240) -> list[CameraInfo]:
    target = [0.5, 0.0, 0.02]
    eyes = [[0.5, -0.55, 0.55], [0.5, 0.55, 0.55], [1.05, 0.0, 0.6], [0.05, 0.25, 0.65]]
    return [look_at_camera(f"cam{i}", e, target, width=width, height=height, fov_deg=60) for i, e in enumerate(eyes)]


def default_shapes() -> list[Shape]:
    return [
        Shape("sphere", "apple", (0.42, -0.12, 0.04), (0.04,), (0.85, 0.1, 0.1)),
        Shape("bowl", "bowl", (0.58, 0.1, 0.0), (0.09, 0.055), (0.2, 0.4, 0.85)),
        Shape("box", "sponge", (0.6, -0.15, 0.0125), (0.09, 0.06, 0.025), (0.95, 0.85, 0.2)),
    ]


WORKSPACE = Bounds(lower=np.array([0.15, -0.4, -0.05]), upper=np.array([0.9, 0.4, 0.4]))


def make_observation(
    shapes=None,
    cameras=None,
    seed: int = 0,
    depth_noise: float = 0.0,
    dropout: float = 0.0,
    missed: dict | None = None,
    wrong_labels: dict | None = None,
    confidence: float = 0.9,
    with_detections: bool = True,
) -> tuple[Observation, list[np.ndarray]]:
    """An observation of ``shapes`` from ``cameras`` with detections from the true instances.

    ``missed`` maps a frame index to shape indices whose mask that frame misses;
    ``wrong_labels`` maps a frame index to {shape index: wrong label}. Returns the
    observation and the true instance images (shape index, -1 table, -2 nothing).
    ``with_detections=False`` gives frames without masks, as a real camera delivers them.
    """
    shapes = default_shapes() if shapes is None else shapes
    cameras = default_cameras() if cameras is None else cameras
    rng = np.random.default_rng(seed)
    frames, truth = [], []
    for fi, cam in enumerate(cameras):
        rgb, depth, inst = render_frame(shapes, cam, rng, depth_noise, dropout)
        dets = []
        for i, s in enumerate(shapes if with_detections else ()):
            if missed and i in missed.get(fi, ()):
                continue
            m = inst == i
            if not m.any():
                continue
            label = (wrong_labels or {}).get(fi, {}).get(i, s.label)
            dets.append(Detection(mask=m, label=label, confidence=confidence))
        frames.append(RGBDFrame(rgb=rgb, depth=depth, camera=cam, detections=tuple(dets)))
        truth.append(inst)
    obs = Observation(frames=tuple(frames), robot=None, workspace=WORKSPACE, table_height=0.0)
    return obs, truth


def true_instances(obs: Observation, truth: list[np.ndarray] | None = None, shapes=None):
    """``ObjectInstance``s of the shapes from their true instance images (``make_observation``'s
    second result; recomputed by ray casting when not given): the ideal class-agnostic
    segmentation, for testing labellers without a detector."""
    from fgs_core.geometry.points import backproject
    from fgs_core.types import ObjectInstance

    shapes = default_shapes() if shapes is None else shapes
    if truth is None:
        truth = [render_frame(shapes, f.camera)[2] for f in obs.frames]
    out = []
    for i in range(len(shapes)):
        masks = tuple((t == i) if (t == i).any() else None for t in truth)
        pts, cols = [], []
        for f, m in zip(obs.frames, masks):
            if m is None:
                continue
            p, pix = backproject(f.depth, f.camera, m)
            pts.append(p)
            cols.append(np.asarray(f.rgb).reshape(-1, 3)[pix] / 255.0)
        if pts:
            out.append(ObjectInstance(id=len(out), masks=masks, points=np.concatenate(pts), colors=np.concatenate(cols)))
    return out
