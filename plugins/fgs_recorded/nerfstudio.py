"""The nerfstudio ``transforms.json`` layout with depth, as an observation.

Read fields (nerfstudio's): ``fl_x``, ``fl_y``, ``cx``, ``cy``, ``w``, ``h`` (top level or
per frame), ``k1 k2 k3 k4 p1 p2`` (must be zero: images must be undistorted), and per frame
``file_path``, ``depth_file_path`` and ``transform_matrix`` (camera-to-world, OpenGL/Blender
camera axes: x right, y up, z backwards; converted here to OpenCV by flipping y and z).
Depth PNGs are scaled by ``depth_unit_scale_factor`` (nerfstudio's default: 0.001, i.e.
millimetres) unless a loader option ``depth_scale`` says otherwise.

forecast-gs extensions, all optional, under the top-level key ``"fgs"``:
``T_world_transforms`` (4x4: maps the file's world frame into the robot base frame, metres,
z up; identity when absent), ``robot``, ``workspace``, ``table_height``, ``instruction``,
``task`` as in ``capture.json``. Frames without ``depth_file_path`` are skipped with a warning.
"""

from __future__ import annotations

import json
import os
import warnings
from typing import Any, Mapping

import numpy as np

from fgs_core.errors import ObservationError
from fgs_core.types import CameraInfo, Observation, RGBDFrame, RobotState, to_jsonable
from fgs_recorded.capture import (
    DEFAULT_WORKSPACE,
    ObservationWarning,
    _bounds,
    _validated,
    check_depth_plausible,
    check_rigid,
    inside_folder,
    one_line_errors,
    read_depth,
    read_rgb,
)

__all__ = ["MANIFEST", "is_nerfstudio", "read_nerfstudio", "write_nerfstudio"]

MANIFEST = "transforms.json"
_GL_TO_CV = np.diag([1.0, -1.0, -1.0, 1.0])
_DISTORTION = ("k1", "k2", "k3", "k4", "p1", "p2")


def is_nerfstudio(path: str) -> str | None:
    """The ``transforms.json`` path if ``path`` is (or holds) one with a ``frames`` list."""
    p = os.path.join(path, MANIFEST) if os.path.isdir(path) else path
    if not (os.path.isfile(p) and p.lower().endswith(".json")):
        return None
    try:
        with open(p) as fh:
            data = json.load(fh)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError):
        return None
    return p if isinstance(data, dict) and isinstance(data.get("frames"), list) else None


@one_line_errors
def read_nerfstudio(path: str, options: Mapping[str, Any] | None = None) -> Observation:
    """Load every frame of a nerfstudio ``transforms.json`` that has a depth image."""
    opts = dict(options or {})
    manifest = is_nerfstudio(path)
    if manifest is None:
        raise ObservationError(f"{path!r} is not a nerfstudio dataset: no {MANIFEST} with a \"frames\" list")
    root = os.path.dirname(os.path.abspath(manifest))
    inside_folder(root, os.path.basename(manifest), manifest)  # a manifest that is a link out of its folder is refused
    with open(manifest) as fh:
        data = json.load(fh)
    ext = data.get("fgs") or {}
    T_align = check_rigid(ext["T_world_transforms"], f"{manifest}: fgs.T_world_transforms") if "T_world_transforms" in ext else np.eye(4)
    scale = float(opts.get("depth_scale") or data.get("depth_unit_scale_factor", 1e-3))
    frames = []
    skipped = []
    for i, fr in enumerate(data["frames"]):
        what = f"{manifest}: frames[{i}]"
        if not isinstance(fr, dict) or "file_path" not in fr or "transform_matrix" not in fr:
            raise ObservationError(f"{what}: needs \"file_path\" and \"transform_matrix\"")
        if not fr.get("depth_file_path"):
            skipped.append(fr["file_path"])
            continue

        def get(key: str, _fr=fr, _what=what) -> Any:
            if key in _fr:
                return _fr[key]
            if key in data:
                return data[key]
            raise ObservationError(f"{_what}: missing intrinsic \"{key}\" (per frame or at the top level)")

        model = str(fr.get("camera_model", data.get("camera_model", "OPENCV")))
        if model not in ("OPENCV", "PINHOLE", "SIMPLE_PINHOLE"):
            raise ObservationError(f"{what}: camera_model {model!r} is not supported; use OPENCV or PINHOLE (undistorted)")
        dist = [float(fr.get(k, data.get(k, 0.0)) or 0.0) for k in _DISTORTION]
        if any(abs(v) > 1e-6 for v in dist):
            warnings.warn(f"{what}: distortion coefficients are ignored (pinhole model); undistort the images first", ObservationWarning, stacklevel=2)
        fx, fy = float(get("fl_x")), float(get("fl_y"))
        cx, cy = float(get("cx")), float(get("cy"))
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        if fx <= 0 or fy <= 0:
            raise ObservationError(f"{what}: focal lengths must be positive, got fl_x={fx}, fl_y={fy}")
        rgb = read_rgb(inside_folder(root, fr["file_path"], f"{what}.file_path"), what)
        depth = read_depth(inside_folder(root, fr["depth_file_path"], f"{what}.depth_file_path"), scale, what)
        if rgb.shape[:2] != depth.shape:
            raise ObservationError(
                f"{what}: the image {fr['file_path']!r} is {rgb.shape[1]}x{rgb.shape[0]} but the depth "
                f"{fr['depth_file_path']!r} is {depth.shape[1]}x{depth.shape[0]} (WxH)"
            )
        H, W = depth.shape
        w, h = int(fr.get("w", data.get("w", W))), int(fr.get("h", data.get("h", H)))
        if (w, h) != (W, H):
            raise ObservationError(f"{what}: w/h say {w}x{h} but the images are {W}x{H}")
        if fr.get("mask_path"):
            from fgs_recorded.capture import _read_mask

            keep = _read_mask(inside_folder(root, fr["mask_path"], f"{what}.mask_path"), (H, W), what)
            depth = np.where(keep, depth, 0.0).astype(np.float32)
        T_gl = check_rigid(fr["transform_matrix"], f"{what}.transform_matrix")
        T = T_align @ T_gl @ _GL_TO_CV
        name = os.path.splitext(os.path.basename(fr["file_path"]))[0]
        frames.append(RGBDFrame(rgb=rgb, depth=depth, camera=CameraInfo(name=name, K=K, width=W, height=H, T_world_cam=T)))
    if skipped:
        warnings.warn(f"{manifest}: {len(skipped)} frames without depth_file_path were skipped ({', '.join(skipped[:3])}...)", ObservationWarning, stacklevel=2)
    if not frames:
        raise ObservationError(f"{manifest}: no frame has a \"depth_file_path\"; forecast-gs needs RGB-D frames")
    robot = None
    if ext.get("robot"):
        r = ext["robot"]
        robot = RobotState(joint_names=tuple(r["joint_names"]), positions=np.asarray(r["positions"], float), gripper=float(r.get("gripper", 0.0)))
    workspace = _bounds(ext["workspace"], f"{manifest}: fgs.workspace") if ext.get("workspace") else DEFAULT_WORKSPACE
    meta = {
        "source": root,
        "format": "nerfstudio",
        "instruction": ext.get("instruction"),
        "task": ext.get("task"),
        "seed": ext.get("seed"),
        "depth_scale": scale,
    }
    frames_t = tuple(frames)
    obs = Observation(frames=frames_t, robot=robot, workspace=workspace, table_height=float(ext.get("table_height", 0.0) or 0.0), metadata=meta)
    _validated(obs, manifest)
    if opts.get("check_depth", True):
        meta["warnings"] = check_depth_plausible(frames_t, workspace, manifest)
    return obs


def write_nerfstudio(obs: Observation, folder: str, *, depth_scale: float = 0.001, instruction: str | None = None) -> str:
    """Write ``obs`` as a nerfstudio dataset (``images/``, ``depth/``, ``transforms.json`` with
    per-frame intrinsics); returns the manifest path. Detections are not written."""
    from PIL import Image

    os.makedirs(os.path.join(folder, "images"), exist_ok=True)
    os.makedirs(os.path.join(folder, "depth"), exist_ok=True)
    out_frames = []
    for i, f in enumerate(obs.frames):
        stem = f"frame_{i:05d}"
        Image.fromarray(np.asarray(f.rgb, np.uint8)).save(os.path.join(folder, "images", stem + ".png"))
        d = np.asarray(f.depth, float)
        q = np.where(np.isfinite(d) & (d > 0), np.rint(d / depth_scale), 0)
        q[q > 65535] = 0
        Image.fromarray(q.astype(np.uint16)).save(os.path.join(folder, "depth", stem + ".png"))
        K = f.camera.K
        out_frames.append(
            {
                "file_path": f"images/{stem}.png",
                "depth_file_path": f"depth/{stem}.png",
                "transform_matrix": to_jsonable(np.asarray(f.camera.T_world_cam) @ _GL_TO_CV),
                "fl_x": float(K[0, 0]), "fl_y": float(K[1, 1]), "cx": float(K[0, 2]), "cy": float(K[1, 2]),
                "w": int(f.camera.width), "h": int(f.camera.height),
            }
        )
    data = {
        "camera_model": "OPENCV",
        "depth_unit_scale_factor": depth_scale,
        "frames": out_frames,
        "fgs": {
            "robot": obs.robot.to_json() if obs.robot is not None else None,
            "workspace": obs.workspace.to_json(),
            "table_height": obs.table_height,
            "instruction": instruction,
        },
    }
    path = os.path.join(folder, MANIFEST)
    with open(path, "w") as fh:
        json.dump(data, fh, indent=1)
    return path
