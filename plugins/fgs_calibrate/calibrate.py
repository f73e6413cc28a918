"""``fgs calibrate``: the cameras' ``T_world_cam`` written into a capture's manifest.

Three ways, for cameras fixed to the table (world = the robot base frame, metres, z up;
cameras in the OpenCV convention):

- **board at a known pose** (``board_pose``): each camera finds the ChArUco board lying at a
  pose given in the world; PnP on its corners gives ``T_cam_board`` and
  ``T_world_cam = T_world_board @ inv(T_cam_board)``.
- **hand-eye** (``hand_eye``): the board is fixed to the gripper and captured at several arm
  poses, each capture carrying the gripper's pose in the world (``metadata.T_world_gripper``,
  4x4, or ``metadata.tcp_pose``, UR's ``[x, y, z, rx, ry, rz]``). Per camera,
  ``T_cam_board_i = T_cam_world @ T_world_gripper_i @ T_gripper_board`` is solved for the two
  constant transforms with OpenCV's ``calibrateRobotWorldHandEye`` (Shah), then refined by
  least squares on the reprojection error of every corner of every pose.
- **table plane** (``table_plane``, one camera, no board): the table plane fitted to the
  camera's depth gives its height above the table and its tilt (two rotations); its x, y and
  heading (yaw) are the user's numbers, and only as good as those.

Any camera that fails (board not found, too few corners, reprojection error above the limit,
too few hand-eye poses) is named and nothing at all is written. The manifest is replaced
atomically; the previous one is kept beside it as ``capture.json.bak`` and each calibrated
camera records its previous pose (``calibration.previous_T_world_cam``).
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from fgs_calibrate.board import Board, BoardView, project, rigid
from fgs_calibrate.config import BoardSpec, CalibrateRequest, board_pose_matrix
from fgs_core.app.atomic import write_bytes, write_json
from fgs_core.errors import ConfigError, ObservationError
from fgs_core.geometry.points import backproject
from fgs_core.types import Observation, RGBDFrame

__all__ = ["CalibrationError", "CameraResult", "calibrate", "calibrate_board_pose", "calibrate_hand_eye", "calibrate_table_plane",
           "write_extrinsics", "gripper_pose", "MANIFEST"]

MANIFEST = "capture.json"
Loader = Callable[[str], Observation]


class CalibrationError(ObservationError):
    """Cameras that could not be calibrated: ``lines`` holds one message per problem, each
    naming its camera (or capture). Nothing was written."""

    def __init__(self, lines: Sequence[str]) -> None:
        self.lines = [str(x) for x in lines]
        super().__init__("; ".join(self.lines))


@dataclass
class CameraResult:
    """One camera's new pose and how it was found."""

    camera: str
    method: str  # board_pose, hand_eye, table_plane
    T_world_cam: np.ndarray
    previous: np.ndarray
    rms_px: float | None = None  # RMS reprojection error of the corners used
    max_px: float | None = None
    corners: int = 0  # corners used (all poses, for hand-eye)
    dropped: int = 0  # corners left out as outliers
    poses: int = 0  # hand-eye captures used
    details: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def moved(self) -> tuple[float, float]:
        """Distance (mm) and rotation (deg) between the previous and the new pose."""
        d = float(np.linalg.norm(self.T_world_cam[:3, 3] - self.previous[:3, 3]) * 1000.0)
        a = float(np.degrees(Rotation.from_matrix(self.previous[:3, :3].T @ self.T_world_cam[:3, :3]).magnitude()))
        return d, a

    def record(self) -> dict[str, Any]:
        """The ``calibration`` entry written beside the camera's ``T_world_cam``."""
        out: dict[str, Any] = {"method": self.method, "date": datetime.datetime.now().isoformat(timespec="seconds")}
        if self.rms_px is not None:
            out.update(rms_px=round(self.rms_px, 4), max_px=round(float(self.max_px or 0.0), 4), corners=self.corners)
        if self.dropped:
            out["dropped_corners"] = self.dropped
        if self.poses:
            out["poses"] = self.poses
        out.update(self.details)
        out["previous_T_world_cam"] = np.asarray(self.previous, dtype=float).tolist()
        return out


# --------------------------------------------------------------------------- helpers


def _frames(obs: Observation, names: Sequence[str], what: str) -> list[RGBDFrame]:
    by_name = {f.camera.name: f for f in obs.frames}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise ConfigError(f"{what}: no camera named {', '.join(map(repr, unknown))}; its cameras: {', '.join(by_name)}")
    return [by_name[n] for n in names] if names else list(obs.frames)


def _view_problem(view: BoardView, camera: str, board: BoardSpec, min_corners: int, where: str = "") -> str | None:
    at = f"camera {camera!r}{where}"
    if view.markers == 0:
        return (f"{at}: board not found (no {board.dictionary} marker decoded); check that the board is in view and "
                f"--board's dictionary and squares ({board.squares_x}x{board.squares_y})")
    if view.corners == 0:
        return f"{at}: board not found: {view.markers} marker(s) decoded but no chessboard corner between them; check --board's squares"
    if view.corners < min_corners:
        return (f"{at}: too few board corners: {view.corners} found, at least {min_corners} needed (--min-corners); "
                f"show more of the board to this camera (the board has {board.num_corners})")
    if view.width_m() < 0.25 * board.square_length_m:
        return (f"{at}: the {view.corners} board corners found lie along a line, which fixes no pose; "
                "show more of the board to this camera")
    return None


def _inverse(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _rigid_or_none(M: Any) -> np.ndarray | None:
    try:
        T = np.asarray(M, dtype=float)
    except (TypeError, ValueError):
        return None
    if T.shape == (3, 4):
        T = np.vstack([T, [0.0, 0.0, 0.0, 1.0]])
    if T.shape != (4, 4) or not np.all(np.isfinite(T)) or not np.allclose(T[3], [0, 0, 0, 1]):
        return None
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-3 or np.linalg.det(R) < 0:
        return None
    U, _, Vt = np.linalg.svd(R)
    T = T.copy()
    T[:3, :3] = U @ Vt
    return T


def gripper_pose(obs: Observation, where: str) -> np.ndarray:
    """The gripper's world pose of a hand-eye capture, from its metadata: ``T_world_gripper``
    (4x4) or ``tcp_pose`` (``[x, y, z, rx, ry, rz]``, metres and a rotation vector in radians,
    as UR's ``getActualTCPPose``). Any frame fixed to the gripper will do, the same in every
    capture. ``CalibrationError`` naming the capture when it has neither."""
    meta = dict(obs.metadata or {})
    if meta.get("T_world_gripper") is not None:
        T = _rigid_or_none(meta["T_world_gripper"])
        if T is None:
            raise CalibrationError([f"hand-eye capture {where}: metadata.T_world_gripper is not a rigid 4x4 transform"])
        return T
    if meta.get("tcp_pose") is not None:
        try:
            v = np.asarray(meta["tcp_pose"], dtype=float).reshape(6)
        except (TypeError, ValueError):
            raise CalibrationError([f"hand-eye capture {where}: metadata.tcp_pose must be 6 numbers [x, y, z, rx, ry, rz]"]) from None
        return rigid(v[3:], v[:3])
    raise CalibrationError([
        f"hand-eye capture {where}: no gripper pose; record it in its capture.json as metadata.T_world_gripper (4x4, the "
        "gripper in the robot base frame) or metadata.tcp_pose ([x, y, z, rx, ry, rz], as UR's getActualTCPPose)"
    ])


def _pose_words(T: np.ndarray) -> str:
    f = T[:3, 2]
    heading = math.degrees(math.atan2(f[1], f[0]))
    down = math.degrees(math.asin(max(-1.0, min(1.0, -f[2]))))
    p = T[:3, 3]
    return f"position [{p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}] m, looking {down:.2f} deg below horizontal at heading {heading:.2f} deg"


# --------------------------------------------------------------------------- the three modes


def calibrate_board_pose(obs: Observation, board: Board, T_world_board: np.ndarray, cameras: Sequence[str] = (),
                         min_corners: int = 8, max_error_px: float = 1.0, what: str = "capture") -> list[CameraResult]:
    """Every (named) camera from the board lying at ``T_world_board``; ``CalibrationError``
    listing every camera that fails."""
    results, errors = [], []
    for frame in _frames(obs, cameras, what):
        name = frame.camera.name
        view = board.detect(frame.rgb)
        problem = _view_problem(view, name, board.spec, min_corners)
        if problem:
            errors.append(problem)
            continue
        pose = board.pose(view, frame.camera.K)
        if int(pose.used.sum()) < min_corners:
            errors.append(f"camera {name!r}: too few board corners: {int(pose.used.sum())} consistent ones of {view.corners} found, "
                          f"at least {min_corners} needed (--min-corners)")
            continue
        if pose.rms_px > max_error_px:
            errors.append(f"camera {name!r}: reprojection error {pose.rms_px:.3f} px RMS over {int(pose.used.sum())} corners is above "
                          f"--max-error-px {max_error_px:g}; check --board (the printed lengths, the dictionary), the intrinsics K "
                          "and that the image is undistorted")
            continue
        results.append(CameraResult(
            camera=name, method="board_pose", T_world_cam=T_world_board @ _inverse(pose.T_cam_board),
            previous=np.asarray(frame.camera.T_world_cam, dtype=float), rms_px=pose.rms_px, max_px=float(pose.residuals_px.max()),
            corners=int(pose.used.sum()), dropped=len(pose.dropped_ids),
            details={"markers": view.markers, "T_world_board": T_world_board.tolist()},
        ))
    if errors:
        raise CalibrationError(errors)
    return results


def _rotation_spread_deg(Ts: Sequence[np.ndarray]) -> tuple[float, float]:
    """The largest rotation between any gripper pose and the first, and the largest angle
    between the axes of those relative rotations (deg): both must be large for hand-eye."""
    R0 = Rotation.from_matrix(Ts[0][:3, :3])
    rel = [R0.inv() * Rotation.from_matrix(T[:3, :3]) for T in Ts[1:]]
    angles = [math.degrees(r.magnitude()) for r in rel]
    axes = [r.as_rotvec() / r.magnitude() for r in rel if r.magnitude() > math.radians(3)]
    spread = 0.0
    for i in range(len(axes)):
        for j in range(i + 1, len(axes)):
            c = abs(float(np.dot(axes[i], axes[j])))
            spread = max(spread, math.degrees(math.acos(min(1.0, c))))
    return (max(angles) if angles else 0.0), spread


def _refine_hand_eye(T_cam_world: np.ndarray, T_gripper_board: np.ndarray, samples: list[tuple]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least squares on the reprojection error of every corner of every pose; returns the two
    transforms and the per-corner errors (px)."""
    from scipy.optimize import least_squares

    def unpack(x):
        return rigid(x[:3], x[3:6]), rigid(x[6:9], x[9:12])

    def residuals(x):
        A, B = unpack(x)
        return np.concatenate([(project(A @ Tg @ B, pts, K) - img).reshape(-1) for Tg, pts, img, K in samples])

    x0 = np.concatenate([Rotation.from_matrix(T_cam_world[:3, :3]).as_rotvec(), T_cam_world[:3, 3],
                         Rotation.from_matrix(T_gripper_board[:3, :3]).as_rotvec(), T_gripper_board[:3, 3]])
    sol = least_squares(residuals, x0, method="lm", x_scale="jac")
    A, B = unpack(sol.x)
    r = residuals(sol.x).reshape(-1, 2)
    return A, B, np.linalg.norm(r, axis=1)


def calibrate_hand_eye(target: Observation, poses: Sequence[tuple[str, Observation]], board: Board, cameras: Sequence[str] = (),
                       min_corners: int = 8, max_error_px: float = 1.0, min_poses: int = 5, what: str = "capture") -> list[CameraResult]:
    """Every (named) camera of ``target`` from the hand-eye captures ``poses`` ((where, obs)
    pairs, each with the gripper's pose in its metadata); cameras are matched by name."""
    cv2 = board.cv2
    grippers = [gripper_pose(obs, where) for where, obs in poses]
    results, errors = [], []
    for frame in _frames(target, cameras, what):
        name = frame.camera.name
        samples, skipped = [], []
        for (where, obs), T_wg in zip(poses, grippers):
            seen = {f.camera.name: f for f in obs.frames}.get(name)
            if seen is None:
                skipped.append(f"{os.path.basename(os.path.normpath(where))}: no camera {name!r}")
                continue
            view = board.detect(seen.rgb)
            problem = _view_problem(view, name, board.spec, min_corners)
            if problem:
                skipped.append(f"{os.path.basename(os.path.normpath(where))}: {view.corners} corners")
                continue
            pose = board.pose(view, seen.camera.K)
            if pose.rms_px > max_error_px:
                skipped.append(f"{os.path.basename(os.path.normpath(where))}: {pose.rms_px:.2f} px")
                continue
            u = pose.used
            samples.append((T_wg, pose.T_cam_board, view.board_points[u], view.image_points[u], np.asarray(seen.camera.K, float)))
        if len(samples) < min_poses:
            errors.append(f"camera {name!r}: the board was found in {len(samples)} of {len(poses)} hand-eye captures, at least "
                          f"{min_poses} needed (--min-poses)" + (f"; not usable: {', '.join(skipped)}" if skipped else ""))
            continue
        turn, axes = _rotation_spread_deg([s[0] for s in samples])
        if turn < 10.0 or axes < 10.0:
            errors.append(f"camera {name!r}: the gripper poses it saw turn by at most {turn:.1f} deg, about axes at most {axes:.1f} deg "
                          "apart; hand-eye needs rotations of 10 deg or more about at least two different axes (tilt the wrist both ways)")
            continue
        R_b2w, t_b2w, R_g2c, t_g2c = cv2.calibrateRobotWorldHandEye(
            [s[1][:3, :3] for s in samples], [s[1][:3, 3].reshape(3, 1) for s in samples],
            [s[0][:3, :3] for s in samples], [s[0][:3, 3].reshape(3, 1) for s in samples],
            method=cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH,
        )
        # OpenCV's frames map onto ours as: its "world" is our board, its "base" our gripper,
        # its "gripper" our world (robot base): "gripper2cam" is T_cam_world and "base2world"
        # is T_gripper_board.
        T_cam_world = np.eye(4)
        T_cam_world[:3, :3], T_cam_world[:3, 3] = R_g2c, np.asarray(t_g2c).reshape(3)
        T_gripper_board = np.eye(4)
        T_gripper_board[:3, :3], T_gripper_board[:3, 3] = R_b2w, np.asarray(t_b2w).reshape(3)
        T_cam_world, T_gripper_board, r = _refine_hand_eye(T_cam_world, T_gripper_board, [(s[0], s[2], s[3], s[4]) for s in samples])
        rms = float(np.sqrt(np.mean(r**2)))
        if rms > max_error_px:
            errors.append(f"camera {name!r}: hand-eye reprojection error {rms:.3f} px RMS over {len(samples)} poses is above "
                          f"--max-error-px {max_error_px:g}; check that the board is rigid on the gripper and that each capture's "
                          "gripper pose was recorded at the moment of its images")
            continue
        notes = [f"not usable: {', '.join(skipped)}"] if skipped else []
        results.append(CameraResult(
            camera=name, method="hand_eye", T_world_cam=_inverse(T_cam_world), previous=np.asarray(frame.camera.T_world_cam, float),
            rms_px=rms, max_px=float(r.max()), corners=int(len(r)), poses=len(samples),
            details={"T_gripper_board": T_gripper_board.tolist(), "captures": len(poses)}, notes=notes,
        ))
    if errors:
        raise CalibrationError(errors)
    return results


def calibrate_table_plane(obs: Observation, camera: str | None, base_xy: Sequence[float], heading_deg: float,
                          inlier_m: float = 0.005, seed: int = 0, what: str = "capture") -> list[CameraResult]:
    """One camera without a board: its height above the table and its tilt from the table's
    plane in its depth (``fgs_core.geometry.support_plane``: among the planes its depth holds, the one
    that objects stand on, parallel to the floor below it; refused when two are equally likely),
    its x, y (``base_xy``, the optical centre in the world)
    and heading (``heading_deg``: the direction of the optical axis seen from above, from the
    world's +x counter-clockwise; of the image's up direction when the camera looks within
    10 degrees of straight down) as given by the user."""
    if camera is None and len(obs.frames) != 1:
        raise ConfigError(f"--table-fallback calibrates one camera: name it with --camera ({', '.join(f.camera.name for f in obs.frames)})")
    frame = _frames(obs, [camera] if camera else [], what)[0]
    name = frame.camera.name
    cam0 = dataclasses.replace(frame.camera, T_world_cam=np.eye(4))
    pts, _ = backproject(frame.depth, cam0)
    if len(pts) < 1000:
        raise CalibrationError([f"camera {name!r}: only {len(pts)} pixels with depth; the table fallback needs the table in view with depth"])
    from fgs_core.geometry.support_plane import SupportPlaneError, SupportPlaneOptions, choose_support_plane

    opts = SupportPlaneOptions(inlier_m=inlier_m, seed=seed, sample_points=40000)
    try:
        sp = choose_support_plane(pts, opts, camera=name, depth_hint='the capture\'s "depth_scale" (capture.json)')
    except SupportPlaneError as exc:
        raise CalibrationError([str(exc)]) from None
    from fgs_core.geometry.support_plane import refine_plane, same_surface

    frame_lines = [f"camera {name!r}: " + line for line in sp.lines()]
    # the chosen plane refitted on every depth point near it (the choice ran on a sample)
    chosen = sp.chosen
    centre, normal, kept = refine_plane(pts, chosen.point, chosen.normal, inlier_m=inlier_m)
    if sp.ambiguous:
        a, b = [c for c in sp.candidates if not c.rejected][:2]
        other = b if a is chosen else a
        o_centre, o_normal, _ = refine_plane(pts, other.point, other.normal, inlier_m=inlier_m)
        if not same_surface(centre, normal, o_centre, o_normal, opts):
            raise CalibrationError([f"camera {name!r}: two planes are equally likely to be the table: {a.describe('camera')} and "
                                    f"{b.describe('camera')}; move the camera (or clear the other surface) so that one table holds the objects in view "
                                    "and run again"])
        # refitted on all the points, the two are one surface (a plane found on the sample
        # leaned through the table and the tops of the objects on it)
        frame_lines.append(f"camera {name!r}: the best two candidates refitted on every point are one surface: the table")
    near_pts = pts[kept]
    if normal @ centre < 0:  # point it from the camera to the table: down
        normal = -normal
    d = (near_pts - centre) @ normal
    near = np.ones(len(near_pts), bool)
    height = float(normal @ centre)  # the camera (at the origin) to the plane, along its normal
    up = -normal  # the table's up direction, in the camera frame
    R0 = Rotation.align_vectors([[0.0, 0.0, 1.0]], [up])[0].as_matrix()
    f = R0 @ np.array([0.0, 0.0, 1.0])
    if math.hypot(f[0], f[1]) < math.sin(math.radians(10.0)):
        f = R0 @ np.array([0.0, -1.0, 0.0])
    turn = math.radians(float(heading_deg)) - math.atan2(f[1], f[0])
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", turn).as_matrix() @ R0
    T[:3, 3] = [float(base_xy[0]), float(base_xy[1]), float(obs.table_height) + height]
    down = math.degrees(math.asin(max(-1.0, min(1.0, -T[2, 2]))))
    roll = math.degrees(math.asin(max(-1.0, min(1.0, T[2, 0]))))
    return [CameraResult(
        camera=name, method="table_plane", T_world_cam=T, previous=np.asarray(frame.camera.T_world_cam, float),
        details={"height_above_table_m": round(height, 5), "tilt_below_horizontal_deg": round(down, 4), "roll_deg": round(roll, 4),
                 "plane_points": int(near.sum()), "plane_rms_mm": round(float(np.sqrt(np.mean(d**2))) * 1000.0, 3),
                 "base_xy_given": [float(base_xy[0]), float(base_xy[1])], "heading_deg_given": float(heading_deg),
                 "plane_candidates": frame_lines},
        notes=["x, y and yaw are the given --base-xy and --heading-deg: only as good as those numbers; "
               "the height and tilt come from the table plane"],
    )]


# --------------------------------------------------------------------------- writing


def capture_folder(path: str) -> str:
    """The folder of a capture (the folder itself, or the folder of its ``capture.json``)."""
    path = os.path.abspath(os.path.expanduser(path))
    return os.path.dirname(path) if os.path.basename(path) == MANIFEST and os.path.isfile(path) else path


def write_extrinsics(folder: str, results: Sequence[CameraResult]) -> tuple[str, str]:
    """Put each result's ``T_world_cam`` (and its ``calibration`` record) into the camera of
    the same name in ``folder/capture.json``: the old manifest is copied to
    ``capture.json.bak``, the new one written to a temporary file and moved over the old one
    in one step. Returns (manifest, backup)."""
    manifest = os.path.join(folder, MANIFEST)
    with open(manifest) as fh:
        data = json.load(fh)
    entries = {str(c.get("name", f"cam{i}")): c for i, c in enumerate(data.get("cameras") or []) if isinstance(c, dict)}
    missing = [r.camera for r in results if r.camera not in entries]
    if missing:
        raise ObservationError(f"{manifest}: no camera named {', '.join(map(repr, missing))} to write")
    for r in results:
        entries[r.camera]["T_world_cam"] = np.asarray(r.T_world_cam, dtype=float).tolist()
        entries[r.camera]["calibration"] = r.record()
    backup = manifest + ".bak"
    with open(manifest, "rb") as fh:
        write_bytes(backup, fh.read())  # each whole, through the one atomic writer (fgs_core.app.atomic)
    write_json(manifest, data, indent=1)
    return manifest, backup


# --------------------------------------------------------------------------- the command


def _lines(results: Sequence[CameraResult]) -> list[str]:
    out = []
    for r in results:
        moved_mm, moved_deg = r.moved()
        if r.method == "table_plane":
            d = r.details
            head = (f"{r.camera}: from the table plane ({d['plane_points']} points, {d['plane_rms_mm']:.2f} mm RMS): "
                    f"{d['height_above_table_m']:.4f} m above the table, {d['tilt_below_horizontal_deg']:.2f} deg below "
                    f"horizontal, roll {d['roll_deg']:.2f} deg; reprojection error: none (no board)")
            head += "".join(f"\n  {line.split(': ', 1)[1]}" for line in d.get("plane_candidates", ()))
        else:
            how = "board at the given pose" if r.method == "board_pose" else f"hand-eye, {r.poses} poses"
            drop = f", {r.dropped} dropped as outliers" if r.dropped else ""
            head = f"{r.camera}: {how}, {r.corners} corners{drop}: reprojection error {r.rms_px:.3f} px RMS (max {r.max_px:.3f} px)"
        out.append(head)
        out.append(f"  T_world_cam: {_pose_words(r.T_world_cam)}; {moved_mm:.1f} mm and {moved_deg:.2f} deg from its previous pose")
        out.extend(f"  note: {n}" for n in r.notes)
    return out


def calibrate(request: CalibrateRequest, load: Loader) -> list[str]:
    """Run one ``fgs calibrate`` request; ``load(path)`` reads a capture as an Observation.
    Returns the lines to print; writes the manifest unless ``request.dry_run``. Raises
    ``CalibrationError`` (one line per failing camera, nothing written) or ``ConfigError``."""
    folder = capture_folder(request.capture)
    if not request.dry_run and not os.path.isfile(os.path.join(folder, MANIFEST)):
        raise ConfigError(f"{request.capture!r} is not a capture folder (no {MANIFEST}); fgs calibrate writes T_world_cam into one "
                          "(--dry-run only prints)")
    obs = load(request.capture)
    what = f"capture {request.capture}"
    if request.mode == "table_plane":
        if len(request.cameras) > 1:
            raise ConfigError("--table-fallback calibrates one camera: give one --camera")
        results = calibrate_table_plane(obs, request.cameras[0] if request.cameras else None, request.base_xy, request.heading_deg,
                                        inlier_m=request.plane_inlier_m, what=what)
    else:
        board = Board(request.board)
        if request.mode == "board_pose":
            results = calibrate_board_pose(obs, board, board_pose_matrix(*request.board_pose), request.cameras,
                                           request.min_corners, request.max_error_px, what)
        else:
            poses = [(d, load(d)) for d in request.hand_eye]
            results = calibrate_hand_eye(obs, poses, board, request.cameras, request.min_corners, request.max_error_px,
                                         request.min_poses, what)
    lines = _lines(results)
    if request.dry_run:
        for r in results:
            lines.append(f"{r.camera}: T_world_cam = {json.dumps(np.round(r.T_world_cam, 6).tolist())}")
        lines.append("dry run: nothing written")
        return lines
    manifest, backup = write_extrinsics(folder, results)
    lines.append(f"wrote T_world_cam of {', '.join(r.camera for r in results)} into {manifest} (the previous manifest: {backup})")
    return lines
