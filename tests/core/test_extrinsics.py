"""fgs_core.geometry.extrinsics: re-levelling reported camera poses on the table plane."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fgs_core.geometry.extrinsics import level_cameras_on_table
from fgs_core.types import Bounds, CameraInfo, Detection, Observation, RGBDFrame, make_transform

W, H = 160, 120
K = np.array([[120.0, 0, W / 2], [0, 120.0, H / 2], [0, 0, 1]])
TABLE = 0.02
WORKSPACE = Bounds((0.2, -0.35, -0.05), (0.8, 0.35, 0.4))


def _look_at(eye, target=(0.5, 0.0, TABLE)) -> np.ndarray:
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return make_transform(np.stack([x, y, z], 1), eye)


def _frame(T_true: np.ndarray, T_reported: np.ndarray, block: bool = True) -> RGBDFrame:
    """Depth of the table (z = TABLE) seen from the true pose, with a 10 cm block on it (covered
    by a detection) that must not count as table; the frame reports ``T_reported``."""
    v, u = np.mgrid[0:H, 0:W]
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, float)], -1)
    R, t = T_true[:3, :3], T_true[:3, 3]
    dirs = rays @ R.T
    depth = (TABLE - t[2]) / dirs[..., 2]  # z-depth along the optical axis (rays have z = 1)
    depth[~np.isfinite(depth) | (depth < 0)] = 0.0
    mask = np.zeros((H, W), bool)
    if block:
        hit = t + depth[..., None] * dirs
        mask = (np.abs(hit[..., 0] - 0.5) < 0.05) & (np.abs(hit[..., 1]) < 0.05) & (depth > 0)
        depth = np.where(mask, depth * 0.9, depth)  # nearer: the block's top
    camera = CameraInfo(name="cam", K=K, width=W, height=H, T_world_cam=T_reported)
    return RGBDFrame(rgb=np.zeros((H, W, 3), np.uint8), depth=depth.astype(np.float32), camera=camera,
                     detections=(Detection(mask=mask, label="block"),) if block else ())


def _obs(*frames) -> Observation:
    return Observation(frames=tuple(frames), robot=None, workspace=WORKSPACE, table_height=TABLE)


def _table_z_through(T: np.ndarray, frame: RGBDFrame) -> np.ndarray:
    """World z of the frame's table pixels (no detection) back-projected through pose ``T``."""
    d = np.asarray(frame.depth, float)
    v, u = np.nonzero((d > 0) & ~frame.detections[0].mask)
    pc = np.stack([(u - K[0, 2]) / K[0, 0] * d[v, u], (v - K[1, 2]) / K[1, 1] * d[v, u], d[v, u]], 1)
    return (pc @ T[:3, :3].T + T[:3, 3])[:, 2]


def test_a_tilted_and_raised_report_is_levelled_onto_the_table():
    T_true = _look_at([1.2, -0.3, 0.7])
    error = make_transform(Rotation.from_euler("xyz", [0.5, -0.4, 0.3], degrees=True).as_matrix(), [0.004, -0.003, 0.006])
    frame = _frame(T_true, T_true @ error)
    before = _table_z_through(frame.camera.T_world_cam, frame)
    assert np.ptp(before) > 0.01  # seen through the reported pose the table is slanted and off
    levelled, (rec,) = level_cameras_on_table(_obs(frame))
    T = levelled.frames[0].camera.T_world_cam
    z = _table_z_through(T, frame)
    assert rec["applied"] and rec["inliers"] > 500
    assert np.abs(z - TABLE).max() < 1e-4
    # the camera's optical axis now tilts as the true one does (to within what a plane cannot fix)
    tilt_true = np.degrees(np.arccos(T_true[2, 2]))
    assert np.degrees(np.arccos(T[2, 2])) == pytest.approx(tilt_true, abs=0.02)
    assert 0.3 < rec["tilt_deg"] < 1.0 and rec["shift_m"] != 0.0
    np.testing.assert_array_equal(levelled.frames[0].depth, frame.depth)  # the images are untouched


def test_exact_poses_stay_put_and_the_block_is_not_taken_for_the_table():
    T_true = _look_at([0.5, 0.8, 0.6])
    frame = _frame(T_true, T_true)
    levelled, (rec,) = level_cameras_on_table(_obs(frame))
    assert rec["applied"] and rec["tilt_deg"] < 1e-3 and abs(rec["shift_m"]) < 1e-5
    np.testing.assert_allclose(levelled.frames[0].camera.T_world_cam, T_true, atol=1e-6)


def test_a_correction_beyond_the_limits_or_too_little_table_leaves_the_pose_with_a_reason():
    T_true = _look_at([1.2, 0.3, 0.7])
    far_off = T_true @ make_transform(Rotation.from_euler("x", 2.0, degrees=True).as_matrix(), [0.0, 0.0, 0.0])
    frame = _frame(T_true, far_off)
    levelled, (rec,) = level_cameras_on_table(_obs(frame), max_tilt_deg=1.0)
    assert not rec["applied"] and "max_tilt_deg=1.0" in rec["reason"]
    assert levelled.frames[0].camera.T_world_cam is frame.camera.T_world_cam
    blank = RGBDFrame(rgb=frame.rgb, depth=np.zeros_like(frame.depth), camera=frame.camera, detections=())
    _, (rec,) = level_cameras_on_table(_obs(blank))
    assert not rec["applied"] and "table points" in rec["reason"]
