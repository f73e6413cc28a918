"""Re-levelling the cameras' reported extrinsics on the table (``level_cameras.enabled=true``).

A hand-eye calibration that is off by a fraction of a degree tilts each camera's view of the
table: seen through the reported pose, the table top is a slightly slanted plane centimetres
above or below ``Observation.table_height``, a different one per camera. Flat objects then sink
into the table or float above it, and the views of one object disagree. The table plane makes
three of a camera's six degrees of freedom observable: its tilt (two rotations) and its height.
For each frame this module fits the table plane to the depth pixels no detection covers, in
the world frame of the reported pose, and corrects the pose so that the plane is horizontal at
``table_height``: a rotation about the camera's centre (where a rotation error of the
calibration acts) and a vertical shift. The horizontal position and the heading (x, y, yaw)
are not observable from a plane and are left as reported.

Assumes the table top is horizontal in the world frame (the robot stands on the table, or its
base is level with it) and that ``table_height`` is known. Frames: world z up, metres.
Only numpy (and scipy's Rotation, imported lazily) is used.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from fgs_core.geometry.points import backproject, fit_plane
from fgs_core.types import Observation, RGBDFrame


def _table_points(frame: RGBDFrame, lower: np.ndarray, upper: np.ndarray, table_height: float, band_m: float, stride: int) -> np.ndarray:
    """World points (N,3), through the frame's reported pose, of the depth pixels no detection
    covers that fall inside the workspace's x-y footprint within ``band_m`` of the table."""
    depth = np.asarray(frame.depth, dtype=float)
    keep = np.zeros(depth.shape, dtype=bool)
    keep[::stride, ::stride] = True
    for det in frame.detections or ():
        keep &= ~np.asarray(det.mask, dtype=bool)
    pw, _ = backproject(depth, frame.camera, keep)
    inside = np.all((pw[:, :2] >= lower[:2]) & (pw[:, :2] <= upper[:2]), axis=1) & (np.abs(pw[:, 2] - table_height) <= band_m)
    return pw[inside]


def level_cameras_on_table(
    obs: Observation,
    max_tilt_deg: float = 3.0,
    max_shift_m: float = 0.03,
    band_m: float = 0.03,
    inlier_m: float = 0.003,
    min_points: int = 500,
    stride: int = 2,
    iterations: int = 200,
    seed: int = 0,
) -> tuple[Observation, list[dict[str, Any]]]:
    """The observation with each frame's ``T_world_cam`` re-levelled on the table, and one
    record per frame: ``camera``, ``applied``, ``tilt_deg`` and ``shift_m`` (the rotation and
    the vertical shift found, applied or not), ``inliers`` (table points on the plane) and,
    when not applied, ``reason``. Frames without detections use every depth pixel near the
    table; the RANSAC threshold ``inlier_m`` keeps low parts of objects out of the plane.

    A frame is left as reported when it sees fewer than ``min_points`` table points, or when
    the correction would exceed ``max_tilt_deg`` or ``max_shift_m`` (then the plane found is
    more likely something else than the table, or the calibration is too far off for this to
    be the fix). Depth and images are not touched; the result is deterministic (``seed``)."""
    from scipy.spatial.transform import Rotation

    lower, upper = np.asarray(obs.workspace.lower, dtype=float), np.asarray(obs.workspace.upper, dtype=float)
    table = float(obs.table_height)
    frames, records = [], []
    for frame in obs.frames:
        rec: dict[str, Any] = {"camera": frame.camera.name, "applied": False, "tilt_deg": 0.0, "shift_m": 0.0, "inliers": 0}
        pts = _table_points(frame, lower, upper, table, band_m, stride)
        if len(pts) < min_points:
            rec["reason"] = f"{len(pts)} table points seen, fewer than {min_points}"
            frames.append(frame)
            records.append(rec)
            continue
        centre, normal, inliers = fit_plane(pts, inlier_m, iterations, np.random.default_rng(seed))
        rot = Rotation.align_vectors([[0.0, 0.0, 1.0]], [normal])[0]
        R = rot.as_matrix()
        T = np.asarray(frame.camera.T_world_cam, dtype=float)
        pivot = T[:3, 3]  # rotation errors of a calibration turn the camera about its centre
        C = np.eye(4)
        C[:3, :3] = R
        C[:3, 3] = pivot - R @ pivot
        C[2, 3] += table - (R @ centre + C[:3, 3])[2]
        tilt = math.degrees(rot.magnitude())
        rec.update(tilt_deg=tilt, shift_m=float(C[2, 3] - (pivot - R @ pivot)[2]), inliers=inliers)
        if tilt > max_tilt_deg or abs(rec["shift_m"]) > max_shift_m:
            rec["reason"] = (f"correction of {tilt:.2f} deg and {100 * rec['shift_m']:.1f} cm exceeds max_tilt_deg={max_tilt_deg} "
                             f"or max_shift_m={max_shift_m}")
            frames.append(frame)
            records.append(rec)
            continue
        rec["applied"] = True
        camera = dataclasses.replace(frame.camera, T_world_cam=C @ T)
        frames.append(dataclasses.replace(frame, camera=camera))
        records.append(rec)
    return dataclasses.replace(obs, frames=tuple(frames)), records
