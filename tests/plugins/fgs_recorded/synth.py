"""A small synthetic RGB-D observation: a red ball and a blue box on a table (z = 0), seen by
three cameras, ray cast exactly, with instance detections."""

from __future__ import annotations

import numpy as np

from fgs_core.testing.scenes import look_at_camera
from fgs_core.types import Bounds, Detection, Observation, RGBDFrame, RobotState

BALL = (np.array([0.5, 0.05, 0.04]), 0.04)
BOX = (np.array([0.45, -0.12, 0.03]), np.array([0.06, 0.06, 0.06]))
JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


def _cast(cam):
    H, W = cam.height, cam.width
    v, u = np.mgrid[0:H, 0:W].astype(float)
    K = cam.K
    dirs_c = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    R, o = cam.T_world_cam[:3, :3], cam.T_world_cam[:3, 3]
    d = dirs_c @ R.T  # world direction per pixel with unit z in the camera
    t = np.full((H, W), np.inf)
    ids = np.full((H, W), -1)
    # table plane z = 0 (x in [0, 1], y in [-0.6, 0.6])
    with np.errstate(divide="ignore", invalid="ignore"):
        tp = -o[2] / d[..., 2]
    p = o + tp[..., None] * d
    ok = (tp > 0) & (p[..., 0] > 0.0) & (p[..., 0] < 1.0) & (np.abs(p[..., 1]) < 0.6)
    t[ok], ids[ok] = tp[ok], 0
    # ball
    c, r = BALL
    oc = o - c
    a = (d * d).sum(-1)
    b = 2 * (d @ oc)
    cc = oc @ oc - r * r
    disc = b * b - 4 * a * cc
    hit = disc > 0
    tb = np.where(hit, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
    m = hit & (tb > 0) & (tb < t)
    t[m], ids[m] = tb[m], 1
    # box (slab test)
    bc, bs = BOX
    lo, hi = bc - bs / 2, bc + bs / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - o) / d
        t2 = (hi - o) / d
    tmin = np.minimum(t1, t2).max(-1)
    tmax = np.maximum(t1, t2).min(-1)
    m = (tmax >= tmin) & (tmin > 0) & (tmin < t)
    t[m], ids[m] = tmin[m], 2
    depth = np.where(np.isfinite(t), t, 0.0).astype(np.float32)  # t is z-depth: dirs have unit z
    colors = np.array([[140, 115, 90], [200, 20, 20], [30, 60, 200]], np.uint8)
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[ids >= 0] = colors[ids[ids >= 0]]
    return rgb, depth, ids


def make_observation(width: int = 160, height: int = 120) -> Observation:
    target = [0.48, -0.03, 0.02]
    eyes = [[1.1, 0.0, 0.6], [0.3, 0.6, 0.6], [0.3, -0.6, 0.6]]
    frames = []
    for i, eye in enumerate(eyes):
        cam = look_at_camera(f"cam{i}", eye, target, width=width, height=height, fov_deg=55.0)
        rgb, depth, ids = _cast(cam)
        dets = tuple(
            Detection(mask=ids == k, label=lab, confidence=0.9 - 0.1 * k) for k, lab in ((1, "ball"), (2, "box")) if (ids == k).sum() > 10
        )
        frames.append(RGBDFrame(rgb=rgb, depth=depth, camera=cam, detections=dets))
    robot = RobotState(joint_names=JOINTS, positions=np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]))
    ws = Bounds(lower=np.array([0.2, -0.35, -0.02]), upper=np.array([0.8, 0.35, 0.4]))
    return Observation(frames=tuple(frames), robot=robot, workspace=ws, timestamp=12.5, table_height=0.0, metadata={"note": "synthetic"})
