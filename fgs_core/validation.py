"""Checks of an Observation (and its feature maps) that every representation runs before it
builds anything, so bad input fails early with the frame and the problem named."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from fgs_core.errors import ObservationError
from fgs_core.safe_text import printable  # noqa: F401 - its old home; fgs_core.safe_text is the one function
from fgs_core.types import FeatureMap, Observation, RGBDFrame

MAX_TABLE_HEIGHT_M = 2.0  # |table_height| beyond this (world frame, the robot base at z = 0) is not a tabletop
MAX_MEDIAN_DEPTH_M = 20.0  # a median depth beyond this is taken as a unit error (millimetres)
MIN_MEDIAN_DEPTH_M = 0.02  # and below this (depth scaled a thousand times too small)


def frame_name(i: int, frame: RGBDFrame) -> str:
    """How errors name a frame: ``frame 2 (cam2)``."""
    name = getattr(frame.camera, "name", "") or ""
    return f"frame {i} ({name})" if name else f"frame {i}"


def _check_camera(n: str, frame: RGBDFrame, shape: tuple[int, int]) -> None:
    cam = frame.camera
    if (int(cam.height), int(cam.width)) != shape:
        raise ObservationError(f"{n}: the camera says {cam.width}x{cam.height} (WxH) but the images are {shape[1]}x{shape[0]}")
    K = np.asarray(cam.K, dtype=float)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise ObservationError(f"{n}: K must be a finite 3x3 intrinsic matrix with positive focal lengths, got {K.tolist()}")
    T = np.asarray(cam.T_world_cam, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ObservationError(f"{n}: T_world_cam must be a finite 4x4 matrix, got shape {T.shape}")
    R = T[:3, :3]
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > 1e-4 or np.linalg.det(R) < 0:
        raise ObservationError(
            f"{n}: the rotation of T_world_cam is not orthonormal and right-handed (|R^T R - I| = {err:.3g}, "
            f"det {np.linalg.det(R):.6f}); T_world_cam must be a rigid transform"
        )
    if not np.allclose(T[3], [0, 0, 0, 1]):
        raise ObservationError(f"{n}: the last row of T_world_cam must be [0, 0, 0, 1]")


def _check_depth(n: str, depth: np.ndarray) -> None:
    if not np.issubdtype(depth.dtype, np.number):
        raise ObservationError(f"{n}: depth must be numbers (metres), got dtype {depth.dtype}")
    inf = int(np.isinf(depth).sum())
    if inf:
        raise ObservationError(f"{n}: depth has {inf} infinite values; a pixel without depth is 0 or NaN")
    neg = int((depth < 0).sum())
    if neg:
        raise ObservationError(f"{n}: depth has {neg} negative values (min {float(np.nanmin(depth)):.3g}); depth is a distance in metres, 0 or NaN where missing")
    valid = np.isfinite(depth) & (depth > 0)
    if not valid.any():
        raise ObservationError(f"{n}: every depth pixel is missing (no valid pixel: all 0 or NaN)")
    med = float(np.median(depth[valid]))
    if med > MAX_MEDIAN_DEPTH_M:
        raise ObservationError(f"{n}: median depth {med:.1f} looks like millimetres; depth must be in metres: set depth_scale "
                               "(metres per depth unit: 0.001 for millimetres) in the capture, or divide by 1000")
    if med < MIN_MEDIAN_DEPTH_M:
        raise ObservationError(f"{n}: median depth {1000 * med:.3g} mm is too near for a camera over a table; the depth's unit looks "
                               "wrong: set depth_scale (metres per depth unit: 0.001 for millimetres) in the capture")


def _check_features(frames: Sequence[RGBDFrame], features: Sequence[FeatureMap]) -> None:
    features = tuple(features)
    if len(features) != len(frames):
        raise ObservationError(f"{len(features)} feature maps for {len(frames)} frames; give one per frame, in frame order")
    for i, (f, fm) in enumerate(zip(frames, features)):
        n = frame_name(i, f)
        F = np.asarray(fm.features)
        shape = np.asarray(f.rgb).shape[:2]
        if F.ndim != 3 or F.shape[:2] != shape:
            raise ObservationError(f"{n}: features of shape {F.shape} do not match the image {shape}; expected (H,W,D)")
        if len(fm.vocabulary) == 0:
            raise ObservationError(f"{n}: the features' vocabulary is empty; the extractor saw no labels")
        E = np.asarray(fm.text_embeddings)
        if E.shape != (len(fm.vocabulary), F.shape[2]):
            raise ObservationError(
                f"{n}: text_embeddings of shape {E.shape} do not match the vocabulary ({len(fm.vocabulary)}) "
                f"and feature dimension ({F.shape[2]})"
            )


def _finite_number(v: object) -> bool:
    try:
        return bool(np.isfinite(float(v)))  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        return False


def _check_world(obs: Observation, known_joints: Sequence[str] | None) -> None:
    """The observation's own numbers: workspace, table height, robot joint state, timestamp."""
    ws = obs.workspace
    if ws is not None:
        lo, hi = np.asarray(ws.lower, dtype=float), np.asarray(ws.upper, dtype=float)
        if lo.shape != (3,) or hi.shape != (3,) or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) or np.any(hi <= lo):
            raise ObservationError(f"the workspace must be finite 3-vectors with lower below upper (metres, world frame), "
                                   f"got lower {lo.tolist()} upper {hi.tolist()}")
    h = obs.table_height
    if not _finite_number(h) or abs(float(h)) > MAX_TABLE_HEIGHT_M:
        raise ObservationError(f"table_height {h!r} is not a table top: it must be a finite height in metres (world frame, the "
                               f"robot base at z = 0), within {MAX_TABLE_HEIGHT_M:g} m of the base")
    if ws is not None and not float(np.asarray(ws.lower, float)[2]) - 0.5 <= float(h) <= float(np.asarray(ws.upper, float)[2]):
        raise ObservationError(f"table_height {float(h):g} m lies outside the workspace's height "
                               f"{float(np.asarray(ws.lower, float)[2]):g}..{float(np.asarray(ws.upper, float)[2]):g} m; the table "
                               "must be under the workspace")
    if not _finite_number(obs.timestamp):
        raise ObservationError(f"the timestamp {obs.timestamp!r} must be a finite number of seconds")
    r = obs.robot
    if r is not None:
        names = tuple(r.joint_names)
        q = np.asarray(r.positions, dtype=float).reshape(-1)
        if len(names) != len(q) or not names:
            raise ObservationError(f"the robot state has {len(names)} joint names for {len(q)} positions")
        if len(set(names)) != len(names) or not all(isinstance(n, str) and n.strip() for n in names):
            raise ObservationError(f"the robot's joint names must be unique, non-empty names, got {[printable(n) for n in names]}")
        bad = [printable(n) for n, v in zip(names, q) if not np.isfinite(v)]
        if bad:
            raise ObservationError(f"the robot's joint positions must be finite (radians); not finite: {', '.join(bad)}")
        if not _finite_number(r.gripper):
            raise ObservationError(f"the robot's gripper opening {r.gripper!r} must be a finite number of metres")
        if known_joints is not None:
            unknown = [printable(n) for n in names if n not in set(known_joints)]
            missing = [n for n in known_joints if n not in set(names)]
            if unknown or missing:
                raise ObservationError(
                    "the robot state does not fit the configured arm: "
                    + "; ".join(([f"unknown joints {', '.join(unknown)}"] if unknown else [])
                                + ([f"missing {', '.join(missing)}"] if missing else []))
                    + f" (the arm's joints: {', '.join(known_joints)}); record the capture with the arm the config names (robot=...)"
                )


def validate_observation(obs: Observation, features: Sequence[FeatureMap] | None = None, need_depth: bool = True,
                         known_joints: Sequence[str] | None = None) -> None:
    """Raise ``ObservationError`` naming the frame and the problem for malformed input.

    Checks: at least one frame; unique camera names; rgb (H,W,3); depth (H,W) matching rgb and the camera's size; a
    finite 3x3 K with positive focal lengths; a rigid ``T_world_cam`` (orthonormal, right-handed
    rotation, last row 0 0 0 1); detection masks of the image's size; with ``need_depth``, some
    valid depth, none infinite or negative (0 or NaN is missing), and depth in metres (median 2 cm to 20 m); and, when features are given, one per
    frame, of the frame's size, with a non-empty vocabulary embedded in the features' space;
    finite detection confidences. The world: a finite workspace (lower below upper), a
    finite table height within ``MAX_TABLE_HEIGHT_M`` of the base and under the workspace's top,
    a finite timestamp, and a robot state of unique joint names with finite positions (with
    ``known_joints``, exactly those joints: the configured arm's).
    """
    frames = tuple(obs.frames)
    if not frames:
        raise ObservationError("the observation has no frames")
    _check_world(obs, known_joints)
    seen: dict[str, int] = {}
    for i, f in enumerate(frames):
        name = getattr(f.camera, "name", "") or ""
        if name and name in seen:
            raise ObservationError(f"frames {seen[name]} and {i} both name their camera {name!r}; camera names must be unique "
                                   "(corrections, relation frames and the viewer key cameras by name)")
        seen.setdefault(name, i)
    for i, f in enumerate(frames):
        n = frame_name(i, f)
        rgb, depth = np.asarray(f.rgb), np.asarray(f.depth)
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ObservationError(f"{n}: rgb must be (H,W,3), got shape {rgb.shape}")
        if depth.ndim != 2 or depth.shape != rgb.shape[:2]:
            raise ObservationError(f"{n}: depth shape {depth.shape} does not match the rgb image {rgb.shape[:2]}")
        _check_camera(n, f, depth.shape)
        for j, det in enumerate(f.detections or ()):
            if np.asarray(det.mask).shape != depth.shape:
                raise ObservationError(f"{n}: detection {j} ({det.label!r}) has a mask of shape {np.asarray(det.mask).shape}, the image is {depth.shape}")
            if not _finite_number(det.confidence):
                raise ObservationError(f"{n}: detection {j} ({det.label!r}) has the confidence {det.confidence!r}; it must be a finite number")
        if need_depth:
            _check_depth(n, depth)
    if features is not None:
        _check_features(frames, features)
