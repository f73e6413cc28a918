"""The capture-folder format: a recorded multi-view RGB-D observation on disk.

Layout (paths inside ``capture.json`` are relative to the folder; this layout is what
``write_capture`` produces, any other relative paths work too)::

    capture.json            the manifest (below)
    rgb/<camera>.png        colour, 8-bit RGB (PNG or JPEG)
    depth/<camera>.png      depth, 16-bit PNG; metres = value * depth_scale; 0 = missing
                            (or <camera>.npy: float32 metres, lossless, depth_scale unused)
    masks/<camera>/<k>.png  optional instance masks, one 1-bit PNG per detection

``capture.json`` (format ``fgs-capture``, version 1)::

    {
      "format": "fgs-capture", "version": 1,
      "depth_scale": 0.001,                  # metres per depth unit (0.001: millimetres)
      "cameras": [{
          "name": "cam0",
          "rgb": "rgb/cam0.png", "depth": "depth/cam0.png",
          "width": 320, "height": 240,
          "K": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]],   # or "intrinsics": {fx, fy, cx, cy}
          "T_world_cam": [[...4x4...]],        # camera pose in the world, OpenCV camera frame
          "depth_scale": 0.001,                # optional per-camera override
          "detections": [{"label": "apple", "confidence": 0.93, "mask": "masks/cam0/0.png"}]
      }],
      "robot": {"joint_names": [...], "positions": [...], "gripper": 0.0},   # optional
      "workspace": {"lower": [x, y, z], "upper": [x, y, z]},               # optional
      "table_height": 0.0, "instruction": "put the apple in the bowl",      # optional
      "task": "apple_to_bowl", "seed": 0, "timestamp": 0.0, "metadata": {}  # optional
    }

World frame: z up, metres, the robot base at the origin (see ``docs/real-robot.md`` for the
hand-eye calibration that gives ``T_world_cam``). Pixel (0, 0) is the centre of the top-left
pixel (OpenCV). Depth is measured along the optical axis (a z-buffer, not a ray length).
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import warnings
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from fgs_core.errors import ObservationError
from fgs_core.types import Bounds, CameraInfo, Detection, Observation, RGBDFrame, RobotState, to_jsonable

__all__ = [
    "FORMAT",
    "VERSION",
    "MANIFEST",
    "DEFAULT_WORKSPACE",
    "ObservationWarning",
    "write_capture",
    "read_capture",
    "is_capture",
    "read_rgb",
    "read_depth",
    "check_rigid",
    "check_depth_plausible",
]

FORMAT = "fgs-capture"
VERSION = 1
MANIFEST = "capture.json"
# The reachable table top in front of a UR5e at the origin, used when a capture names none.
DEFAULT_WORKSPACE = Bounds(lower=np.array([0.1, -0.5, -0.05]), upper=np.array([0.95, 0.5, 0.6]))
# A tabletop camera sees its scene from about 0.1 m to 4 m; outside this the unit is suspect.
PLAUSIBLE_DEPTH_M = (0.1, 4.0)
# The most pixels an image of a capture may have (its header is read first: a PNG that claims
# more is refused before it is decoded). 50 MP is above any RGB-D camera's 8K colour stream.
MAX_IMAGE_PIXELS = 50_000_000


class ObservationWarning(UserWarning):
    """A recorded observation loads but looks wrong (depth unit, extrinsics, distortion)."""


# --------------------------------------------------------------------------- images


def _open_image(path: str, what: str, kind: str, shape: tuple[int, int] | None = None):
    """The image at ``path`` opened lazily (nothing decoded yet), its header checked: at most
    ``MAX_IMAGE_PIXELS``, and ``shape`` (H, W) when given (a mask must be its image's size);
    ``ObservationError`` naming the file otherwise. Every image of a capture is opened here."""
    import warnings as _w

    from PIL import Image

    if not os.path.isfile(path):
        raise ObservationError(f"{what}: the {kind} {path!r} does not exist")
    try:
        with _w.catch_warnings():
            _w.simplefilter("error", Image.DecompressionBombWarning)
            im = Image.open(path)
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        raise ObservationError(f"{what}: the {kind} {path!r} claims too many pixels ({exc}); refused before decoding") from None
    except Exception as exc:  # not an image (PIL's UnidentifiedImageError is an OSError), truncated, ...
        raise ObservationError(f"{what}: cannot read the {kind} {path!r} as an image: {type(exc).__name__}") from None
    W, H = im.size
    if W * H > MAX_IMAGE_PIXELS:
        im.close()
        raise ObservationError(f"{what}: the {kind} {path!r} claims {W}x{H} pixels, above {MAX_IMAGE_PIXELS}; refused before decoding")
    if shape is not None and (H, W) != tuple(shape):
        im.close()
        raise ObservationError(f"{what}: the {kind} {path!r} is {W}x{H} (WxH), the image is {shape[1]}x{shape[0]}")
    return im


def read_rgb(path: str, what: str = "rgb") -> np.ndarray:
    """An (H,W,3) uint8 image from a PNG/JPEG file; ``ObservationError`` naming the file."""
    im = _open_image(path, what, "colour image")
    try:
        with im:
            if im.mode in ("I;16", "I;16B", "I", "F"):
                raise ObservationError(f"{what}: {path!r} is a {im.mode} (16/32-bit) image; a colour image must be 8-bit RGB")
            return np.asarray(im.convert("RGB"), dtype=np.uint8).copy()
    except ObservationError:
        raise
    except Exception as exc:
        raise ObservationError(f"{what}: cannot read the colour image {path!r}: {exc}") from exc


def read_depth(path: str, scale: float, what: str = "depth") -> np.ndarray:
    """Depth in metres (H,W) float32 from a 16-bit PNG (value * ``scale``; 0 = missing) or a
    ``.npy`` array already in metres (``scale`` ignored; NaN is missing, with a warning that
    counts it; an infinite or negative value is an ``ObservationError``)."""

    if not os.path.isfile(path):
        raise ObservationError(f"{what}: the depth image {path!r} does not exist")
    if path.lower().endswith(".npy"):
        try:
            d = np.load(path, allow_pickle=False).astype(np.float32)
        except Exception as exc:
            raise ObservationError(f"{what}: cannot read the depth array {path!r}: {exc}") from exc
        if d.ndim != 2:
            raise ObservationError(f"{what}: the depth array {path!r} has shape {d.shape}; it must be (H,W) metres")
        inf, neg = int(np.isinf(d).sum()), int((d < 0).sum())
        if inf or neg:
            raise ObservationError(f"{what}: the depth array {path!r} has {inf} infinite and {neg} negative values; "
                                   "depth is metres, 0 or NaN where missing")
        nan = int(np.isnan(d).sum())
        if nan:
            import warnings

            warnings.warn(f"{what}: {nan} NaN pixels of {path!r} ({100 * nan / d.size:.1f} %) read as missing depth",
                          ObservationWarning, stacklevel=2)
        return np.where(np.isfinite(d) & (d > 0), d, 0.0).astype(np.float32)
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise ObservationError(f"{what}: depth_scale must be a positive number of metres per unit, got {scale!r}")
    im = _open_image(path, what, "depth image")
    try:
        with im:
            mode = im.mode
            raw = np.asarray(im)
    except Exception as exc:
        raise ObservationError(f"{what}: cannot read the depth image {path!r}: {exc}") from exc
    if mode not in ("I;16", "I;16B", "I;16L", "I") or raw.ndim != 2:
        raise ObservationError(
            f"{what}: {path!r} is a {mode} image of shape {raw.shape}; depth must be a single-channel 16-bit PNG "
            "(metres = value * depth_scale, 0 = missing)"
        )
    return (raw.astype(np.float64) * float(scale)).astype(np.float32)


def inside_folder(root: str, rel: object, what: str) -> str:
    """The file ``rel`` names, relative to the capture folder ``root``; an absolute path, one
    that climbs out of the folder (``../``, or a link that leads outside) or one that is not a
    string is an ``ObservationError``: a capture from someone else reads only its own files."""
    if not isinstance(rel, str) or not rel.strip():
        raise ObservationError(f"{what}: a file path must be a non-empty string relative to the capture folder, got {rel!r}")
    if os.path.isabs(rel) or rel.startswith(("~", "\\")):
        raise ObservationError(f"{what}: {rel!r} is an absolute path; paths in a capture are relative to its folder {root}")
    base = os.path.realpath(root)
    path = os.path.realpath(os.path.join(base, rel))
    if os.path.commonpath([base, path]) != base:
        raise ObservationError(f"{what}: {rel!r} leads out of the capture folder {root}; a capture reads only files inside it")
    return path


def _read_mask(path: str, shape: tuple[int, int], what: str) -> np.ndarray:
    im = _open_image(path, what, "mask", shape)  # its header's size is checked before it is decoded
    try:
        with im:
            m = np.asarray(im.convert("L")) > 0
    except Exception as exc:  # a truncated or corrupt image
        raise ObservationError(f"{what}: cannot read the mask {path!r} as an image: {type(exc).__name__}") from None
    if m.shape != shape:
        raise ObservationError(f"{what}: the mask {path!r} is {m.shape[1]}x{m.shape[0]} (WxH), the image is {shape[1]}x{shape[0]}")
    return m


# --------------------------------------------------------------------------- checks


def check_rigid(T: Any, what: str, tol: float = 1e-3) -> np.ndarray:
    """``T`` as a 4x4 rigid transform (a 3x4 gets the row 0 0 0 1); ``ObservationError`` naming
    ``what`` when it is not finite, not orthonormal, reflected or has a wrong last row."""
    try:
        M = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ObservationError(f"{what}: not a numeric matrix ({exc})") from None
    if M.shape == (3, 4):
        M = np.vstack([M, [0.0, 0.0, 0.0, 1.0]])
    if M.shape != (4, 4):
        raise ObservationError(f"{what}: must be a 4x4 (or 3x4) matrix, got shape {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ObservationError(f"{what}: has non-finite entries")
    if not np.allclose(M[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise ObservationError(f"{what}: the last row must be [0, 0, 0, 1], got {M[3].tolist()}")
    R = M[:3, :3]
    dev = float(np.abs(R.T @ R - np.eye(3)).max())
    det = float(np.linalg.det(R))
    if dev > tol or det < 0:
        raise ObservationError(
            f"{what}: not a rigid transform: its rotation deviates from orthonormal by {dev:.3g} and has determinant "
            f"{det:.6f} (must be 1); scaled, sheared or mirrored extrinsics usually mean a wrong calibration file"
        )
    # Re-orthonormalise within the tolerance so downstream checks (1e-4..1e-6) pass.
    U, _, Vt = np.linalg.svd(R)
    M = M.copy()
    M[:3, :3] = U @ Vt
    return M


def _intrinsics(cam: Mapping[str, Any], what: str) -> np.ndarray:
    if "K" in cam:
        K = np.asarray(cam["K"], dtype=float)
        if K.shape != (3, 3):
            raise ObservationError(f"{what}.K: must be 3x3, got shape {K.shape}")
    elif "intrinsics" in cam:
        ii = cam["intrinsics"]
        missing = [k for k in ("fx", "fy", "cx", "cy") if k not in ii]
        if missing:
            raise ObservationError(f"{what}.intrinsics: missing {', '.join(missing)} (needs fx, fy, cx, cy in pixels)")
        K = np.array([[ii["fx"], ii.get("skew", 0.0), ii["cx"]], [0.0, ii["fy"], ii["cy"]], [0.0, 0.0, 1.0]], dtype=float)
    else:
        raise ObservationError(f"{what}: needs intrinsics: \"K\" (3x3) or \"intrinsics\": {{fx, fy, cx, cy}}")
    if not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise ObservationError(f"{what}: intrinsics must be finite with positive focal lengths, got {K.tolist()}")
    dist = cam.get("distortion")
    if dist is not None and np.any(np.abs(np.asarray(dist, dtype=float)) > 1e-6):
        warnings.warn(
            f"{what}: non-zero distortion coefficients are ignored (pinhole model); undistort the images first",
            ObservationWarning,
            stacklevel=3,
        )
    return K


def check_depth_plausible(frames: Sequence[RGBDFrame], workspace: Bounds | None, source: str) -> list[str]:
    """Warn (``ObservationWarning``) when the depth looks like the wrong unit: a median depth
    outside 0.1-4 m, or almost none of the back-projected points inside the workspace.
    Returns the warning texts."""
    out: list[str] = []
    for f in frames:
        d = np.asarray(f.depth)
        valid = np.isfinite(d) & (d > 0)
        if not valid.any():
            continue
        med = float(np.median(d[valid]))
        lo, hi = PLAUSIBLE_DEPTH_M
        if not lo <= med <= hi:
            hint = " (millimetres read as metres? set depth_scale 0.001)" if med > hi else " (depth_scale too small?)"
            out.append(
                f"{source}: camera {f.camera.name!r} has a median depth of {med:.3g} m, outside the plausible "
                f"{lo}-{hi} m of a tabletop scene{hint}"
            )
            continue
        if workspace is not None:
            v, u = np.nonzero(valid)
            step = max(1, len(u) // 4000)
            u, v, z = u[::step].astype(float), v[::step].astype(float), d[valid][::step].astype(float)
            K = f.camera.K
            x = (u - K[0, 2]) / K[0, 0] * z
            y = (v - K[1, 2]) / K[1, 1] * z
            pc = np.c_[x, y, z]
            T = f.camera.T_world_cam
            pw = pc @ T[:3, :3].T + T[:3, 3]
            grown = Bounds(lower=np.asarray(workspace.lower) - 0.25, upper=np.asarray(workspace.upper) + 0.25)
            frac = float(grown.contains(pw).mean())
            if frac < 0.05:
                out.append(
                    f"{source}: camera {f.camera.name!r}: only {100 * frac:.1f}% of its depth points fall near the workspace "
                    f"{np.round(workspace.lower, 2).tolist()}..{np.round(workspace.upper, 2).tolist()}; check the depth "
                    "scale and the extrinsics (T_world_cam is the camera's pose in the robot base frame)"
                )
    for msg in out:
        warnings.warn(msg, ObservationWarning, stacklevel=3)
    return out


# --------------------------------------------------------------------------- write


def _safe_name(name: str) -> str:
    s = "".join(ch if (ch.isalnum() or ch in "-_") else "_" for ch in str(name))
    return s or "camera"


def write_capture(
    obs: Observation,
    folder: str,
    *,
    instruction: str | None = None,
    task: str | None = None,
    seed: int | None = None,
    depth_scale: float = 0.001,
    write_detections: bool = True,
    depth_format: str = "png",
    extra: Mapping[str, Any] | None = None,
) -> str:
    """Write ``obs`` as a capture folder; returns the manifest's path.

    Depth is stored as 16-bit PNG with ``depth_scale`` metres per unit (0.001: 1 mm steps up
    to 65.5 m; 0.0001: 0.1 mm up to 6.55 m); depths beyond the range become missing (0).
    ``depth_format="npy"`` stores float32 metres instead (lossless, for exact round trips).
    """
    from PIL import Image

    from fgs_core.app.atomic import replace_with, write_json

    def save(image: Any, rel: str) -> None:  # every file whole: a full disk leaves no torn image
        replace_with(os.path.join(folder, rel), lambda tmp: image.save(tmp, format="PNG", optimize=True))

    if not (depth_scale > 0):
        raise ValueError(f"depth_scale must be positive, got {depth_scale}")
    if depth_format not in ("png", "npy"):
        raise ValueError(f"depth_format must be 'png' (16-bit, scaled) or 'npy' (float32 metres), got {depth_format!r}")
    os.makedirs(folder, exist_ok=True)
    with contextlib.suppress(FileNotFoundError):  # the manifest comes last: until then the folder is no capture (never old and new mixed)
        os.remove(os.path.join(folder, MANIFEST))
    cams = []
    names: set[str] = set()
    for i, f in enumerate(obs.frames):
        name = _safe_name(f.camera.name or f"cam{i}")
        while name in names:
            name = f"{name}_{i}"
        names.add(name)
        rgb_rel, depth_rel = f"rgb/{name}.png", f"depth/{name}.{depth_format}"
        os.makedirs(os.path.join(folder, "rgb"), exist_ok=True)
        os.makedirs(os.path.join(folder, "depth"), exist_ok=True)
        save(Image.fromarray(np.asarray(f.rgb, dtype=np.uint8)), rgb_rel)
        d = np.asarray(f.depth, dtype=np.float64)
        if depth_format == "npy":
            values = np.where(np.isfinite(d) & (d > 0), d, 0.0).astype(np.float32)
            replace_with(os.path.join(folder, depth_rel), lambda tmp, values=values: np.save(tmp, values))
        else:
            q = np.where(np.isfinite(d) & (d > 0), np.rint(d / depth_scale), 0.0)
            q[q > 65535] = 0.0
            save(Image.fromarray(q.astype(np.uint16)), depth_rel)
        entry: dict[str, Any] = {
            "name": name,
            "rgb": rgb_rel,
            "depth": depth_rel,
            "width": int(f.camera.width),
            "height": int(f.camera.height),
            "K": to_jsonable(np.asarray(f.camera.K, dtype=float)),
            "T_world_cam": to_jsonable(np.asarray(f.camera.T_world_cam, dtype=float)),
        }
        if write_detections and f.detections:
            mdir = os.path.join(folder, "masks", name)
            os.makedirs(mdir, exist_ok=True)
            dets = []
            for k, det in enumerate(f.detections):
                rel = f"masks/{name}/{k}.png"
                save(Image.fromarray(np.asarray(det.mask, dtype=bool)), rel)
                dets.append({"label": str(det.label), "confidence": float(det.confidence), "mask": rel})
            entry["detections"] = dets
        cams.append(entry)
    manifest: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "depth_scale": float(depth_scale),
        "cameras": cams,
        "robot": obs.robot.to_json() if obs.robot is not None else None,
        "workspace": obs.workspace.to_json() if obs.workspace is not None else None,
        "table_height": float(obs.table_height),
        "timestamp": float(obs.timestamp),
        "instruction": instruction,
        "task": task,
        "seed": seed,
    }
    meta = {}
    for k, v in dict(obs.metadata or {}).items():
        try:
            json.dumps(to_jsonable(v))
            meta[str(k)] = to_jsonable(v)
        except (TypeError, ValueError):
            continue
    manifest["metadata"] = meta
    manifest.update(dict(extra or {}))
    return write_json(os.path.join(folder, MANIFEST), manifest, indent=1)


# --------------------------------------------------------------------------- read


def is_capture(path: str) -> str | None:
    """The manifest path if ``path`` is a capture folder (or its ``capture.json``), else None."""
    if os.path.isdir(path) and os.path.isfile(os.path.join(path, MANIFEST)):
        return os.path.join(path, MANIFEST)
    if os.path.isfile(path) and os.path.basename(path) == MANIFEST:
        return path
    return None


def _bounds(d: Any, what: str) -> Bounds:
    try:
        lo, hi = np.asarray(d["lower"], dtype=float), np.asarray(d["upper"], dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise ObservationError(f"{what}: must be {{\"lower\": [x, y, z], \"upper\": [x, y, z]}} ({exc})") from None
    if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
        raise ObservationError(f"{what}: lower {lo.tolist()} must be below upper {hi.tolist()}, 3 values each")
    return Bounds(lower=lo, upper=hi)


def _validated(obs: Observation, source: str) -> None:
    """``fgs_core.validation.validate_observation`` on what a reader built (depth is checked
    later, by the representation): its error names the file."""
    from fgs_core.validation import validate_observation

    try:
        validate_observation(obs, need_depth=False)
    except ObservationError as exc:
        raise ObservationError(f"{source}: {exc}") from None


def one_line_errors(reader: Callable[..., Observation]) -> Callable[..., Observation]:
    """Wrap a reader ``reader(path, options)`` so that a value of a kind no check foresaw (a
    mapping where a number belongs) is still one ``ObservationError`` line naming the file."""

    @functools.wraps(reader)
    def read(path: str, options: Mapping[str, Any] | None = None) -> Observation:
        try:
            return reader(path, options)
        except ObservationError:
            raise
        except (TypeError, ValueError, KeyError, AttributeError, IndexError, OverflowError) as exc:
            from fgs_core.validation import printable

            raise ObservationError(printable(f"{path}: a field has a value of the wrong kind ({type(exc).__name__}: {exc}); "
                                             "see docs/real-robot.md for the format")) from None

    return read


@one_line_errors
def read_capture(path: str, options: Mapping[str, Any] | None = None) -> Observation:
    """Load a capture folder (or its ``capture.json``) as an ``Observation``.

    ``options``: ``depth_scale`` overrides the manifest's; ``check_depth`` (default True)
    warns on implausible depth. The manifest's ``instruction``, ``task`` and ``seed`` go into
    ``Observation.metadata`` (with ``source`` and ``format``). Raises ``ObservationError``
    naming the file and field for malformed input.
    """
    opts = dict(options or {})
    manifest_path = is_capture(path)
    if manifest_path is None:
        raise ObservationError(f"{path!r} is not a capture folder: it has no {MANIFEST}")
    root = os.path.dirname(os.path.abspath(manifest_path))
    inside_folder(root, MANIFEST, manifest_path)  # a capture.json that is a link out of its folder is refused too
    try:
        with open(manifest_path) as fh:
            m = json.load(fh)
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise ObservationError(f"{manifest_path}: not valid JSON ({exc})") from None
    if not isinstance(m, dict):
        raise ObservationError(f"{manifest_path}: must hold a JSON object")
    if m.get("format", FORMAT) != FORMAT:
        raise ObservationError(f"{manifest_path}: format {m.get('format')!r} is not {FORMAT!r}")
    if int(m.get("version", VERSION)) > VERSION:
        raise ObservationError(f"{manifest_path}: version {m.get('version')} is newer than this reader ({VERSION}); upgrade forecast-gs")
    cams = m.get("cameras")
    if not isinstance(cams, list) or not cams:
        raise ObservationError(f"{manifest_path}: \"cameras\" must be a non-empty list")
    base_scale = opts.get("depth_scale") or m.get("depth_scale", 0.001)
    frames = []
    for i, cam in enumerate(cams):
        if not isinstance(cam, dict):
            raise ObservationError(f"{manifest_path}: cameras[{i}] must be an object")
        name = str(cam.get("name", f"cam{i}"))
        what = f"{manifest_path}: cameras[{i}] ({name!r})"
        for key in ("rgb", "depth"):
            if key not in cam:
                raise ObservationError(f"{what}: missing \"{key}\" (a path relative to the capture folder)")
        rgb_path = inside_folder(root, cam["rgb"], f"{what}.rgb")
        depth_path = inside_folder(root, cam["depth"], f"{what}.depth")
        scale = float(opts.get("depth_scale") or cam.get("depth_scale", base_scale))
        rgb = read_rgb(rgb_path, what)
        depth = read_depth(depth_path, scale, what)
        if rgb.shape[:2] != depth.shape:
            raise ObservationError(
                f"{what}: the colour image {cam['rgb']!r} is {rgb.shape[1]}x{rgb.shape[0]} but the depth image "
                f"{cam['depth']!r} is {depth.shape[1]}x{depth.shape[0]} (WxH); register depth to colour first"
            )
        H, W = depth.shape
        w, h = int(cam.get("width", W)), int(cam.get("height", H))
        if (w, h) != (W, H):
            raise ObservationError(f"{what}: width/height say {w}x{h} but the images are {W}x{H}")
        K = _intrinsics(cam, what)
        if "T_world_cam" not in cam:
            raise ObservationError(f"{what}: missing \"T_world_cam\" (the camera's 4x4 pose in the world, OpenCV frame)")
        T = check_rigid(cam["T_world_cam"], f"{what}.T_world_cam")
        camera = CameraInfo(name=name, K=K, width=W, height=H, T_world_cam=T)
        dets = []
        for k, det in enumerate(cam.get("detections") or ()):
            dw = f"{what}.detections[{k}]"
            if not isinstance(det, dict) or "mask" not in det or "label" not in det:
                raise ObservationError(f"{dw}: needs \"label\" and \"mask\" (a 1-bit/8-bit PNG, non-zero = the object)")
            mask = _read_mask(inside_folder(root, det["mask"], f"{dw}.mask"), (H, W), dw)
            dets.append(Detection(mask=mask, label=str(det["label"]), confidence=float(det.get("confidence", 1.0))))
        frames.append(RGBDFrame(rgb=rgb, depth=depth, camera=camera, detections=tuple(dets)))
    robot = None
    r = m.get("robot")
    if r:
        try:
            names = tuple(str(n) for n in r["joint_names"])
            pos = np.asarray(r["positions"], dtype=float)
        except (KeyError, TypeError, ValueError) as exc:
            raise ObservationError(f"{manifest_path}: robot must have joint_names and positions ({exc})") from None
        if len(names) != len(pos):
            raise ObservationError(f"{manifest_path}: robot has {len(names)} joint names but {len(pos)} positions")
        robot = RobotState(joint_names=names, positions=pos, gripper=float(r.get("gripper", 0.0)))
    workspace = _bounds(m["workspace"], f"{manifest_path}: workspace") if m.get("workspace") else DEFAULT_WORKSPACE
    meta = dict(m.get("metadata") or {})
    meta.update(
        {
            "source": os.path.abspath(root),
            "format": FORMAT,
            "instruction": m.get("instruction"),
            "task": m.get("task"),
            "seed": m.get("seed"),
            "depth_scale": float(base_scale),
        }
    )
    frames_t = tuple(frames)
    obs = Observation(
        frames=frames_t,
        robot=robot,
        workspace=workspace,
        timestamp=float(m.get("timestamp", 0.0) or 0.0),
        table_height=float(m.get("table_height", 0.0) or 0.0),
        metadata=meta,
    )
    _validated(obs, manifest_path)
    if opts.get("check_depth", True):
        meta["warnings"] = check_depth_plausible(frames_t, workspace, manifest_path)
    return obs
