"""Finding a ChArUco board in a colour image and the board's pose in the camera (OpenCV).

Pixels follow OpenCV (and the capture format): (0, 0) is the centre of the top-left pixel, so
the capture's ``K`` is used as it is. Images are taken as undistorted (the pinhole model of
the capture format): no distortion coefficients.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fgs_calibrate.config import BoardSpec
from fgs_core.errors import ConfigError
from fgs_core.extras import import_cv2_aruco

__all__ = ["import_cv2", "Board", "BoardView", "BoardPose", "project", "rigid"]

# A pose is refitted without the corners whose reprojection error exceeds this many robust
# standard deviations of all corners' errors, and at least OUTLIER_MIN_PX pixels (a corner
# half hidden by an object, or refined onto that object's edge).
OUTLIER_SIGMAS = 4.0
OUTLIER_MIN_PX = 1.0


def import_cv2():
    """The cv2 module with its ArUco part, or a ``ConfigError`` naming the extra."""
    return import_cv2_aruco("fgs calibrate", "CharucoDetector")


def rigid(rvec, tvec) -> np.ndarray:
    """4x4 from an OpenCV rotation vector and translation."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(np.asarray(rvec, dtype=float).reshape(3)).as_matrix()
    T[:3, 3] = np.asarray(tvec, dtype=float).reshape(3)
    return T


def project(T_cam_board: np.ndarray, points: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixels (N,2) of board points (N,3) seen through ``T_cam_board`` and intrinsics ``K``."""
    pc = np.asarray(points, dtype=float) @ T_cam_board[:3, :3].T + T_cam_board[:3, 3]
    uvw = pc @ np.asarray(K, dtype=float).T
    return uvw[:, :2] / uvw[:, 2:3]


@dataclass(frozen=True)
class BoardView:
    """The board as one camera saw it: chessboard corners by id, in pixels and on the board
    (metres, board frame), and how many markers were decoded."""

    ids: np.ndarray  # (N,) corner ids
    image_points: np.ndarray  # (N,2) pixels
    board_points: np.ndarray  # (N,3) metres, z = 0
    markers: int

    @property
    def corners(self) -> int:
        return int(len(self.ids))

    def width_m(self) -> float:
        """How far the corners spread across their narrowest direction on the board (the
        smaller principal standard deviation, metres): about 0 when they lie along a line,
        where no pose can be fitted."""
        if self.corners < 3:
            return 0.0
        xy = self.board_points[:, :2] - self.board_points[:, :2].mean(axis=0)
        return float(np.linalg.svd(xy, compute_uv=False)[-1] / np.sqrt(len(xy)))


@dataclass(frozen=True)
class BoardPose:
    """``T_cam_board`` (4x4) fitted to a view, the reprojection error of each corner used (px)
    and the corners left out as outliers (their ids)."""

    T_cam_board: np.ndarray
    residuals_px: np.ndarray
    used: np.ndarray  # (N,) bool over the view's corners
    dropped_ids: tuple[int, ...]

    @property
    def rms_px(self) -> float:
        return float(np.sqrt(np.mean(self.residuals_px**2)))


class Board:
    """A ChArUco board (``BoardSpec``) with its detector."""

    def __init__(self, spec: BoardSpec) -> None:
        cv2 = self.cv2 = import_cv2()
        spec.check()
        self.spec = spec
        code = getattr(cv2.aruco, spec.dictionary, None)
        if not isinstance(code, int):
            raise ConfigError(f"--board: {spec.dictionary!r} is not an OpenCV ArUco dictionary (e.g. DICT_4X4_50, DICT_5X5_100)")
        dictionary = cv2.aruco.getPredefinedDictionary(code)
        needed = (spec.squares_x * spec.squares_y) // 2
        if needed > dictionary.bytesList.shape[0]:
            raise ConfigError(
                f"--board: a {spec.squares_x}x{spec.squares_y} board has {needed} markers but {spec.dictionary} only "
                f"{dictionary.bytesList.shape[0]}; check the board's dictionary"
            )
        self.board = cv2.aruco.CharucoBoard((spec.squares_x, spec.squares_y), spec.square_length_m, spec.marker_length_m, dictionary)
        params = cv2.aruco.DetectorParameters()
        charuco = cv2.aruco.CharucoParameters()
        self.detector = cv2.aruco.CharucoDetector(self.board, charuco, params)
        self._corners = np.asarray(self.board.getChessboardCorners(), dtype=float).reshape(-1, 3)

    def detect(self, rgb: np.ndarray) -> BoardView:
        """The chessboard corners found in an (H,W,3) RGB uint8 image (maybe none)."""
        cv2 = self.cv2
        image = np.asarray(rgb)
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image.astype(np.uint8)
        corners, ids, _, marker_ids = self.detector.detectBoard(gray)
        markers = 0 if marker_ids is None else int(len(marker_ids))
        if ids is None or len(ids) == 0:
            return BoardView(np.zeros(0, dtype=int), np.zeros((0, 2)), np.zeros((0, 3)), markers)
        ids = np.asarray(ids, dtype=int).reshape(-1)
        return BoardView(ids, np.asarray(corners, dtype=float).reshape(-1, 2), self._corners[ids], markers)

    def pose(self, view: BoardView, K: np.ndarray) -> BoardPose:
        """``T_cam_board`` by PnP on the view's corners (IPPE for a plane, then Levenberg-Marquardt),
        refitted once without outliers (``OUTLIER_SIGMAS``, ``OUTLIER_MIN_PX``)."""
        used = np.ones(view.corners, dtype=bool)
        T = self._fit(view.board_points, view.image_points, K)
        r = np.linalg.norm(project(T, view.board_points, K) - view.image_points, axis=1)
        sigma = 1.4826 * float(np.median(r))
        limit = max(OUTLIER_SIGMAS * sigma, OUTLIER_MIN_PX)
        if np.any(r > limit) and int((r <= limit).sum()) >= 4:
            used = r <= limit
            T = self._fit(view.board_points[used], view.image_points[used], K)
        r = np.linalg.norm(project(T, view.board_points[used], K) - view.image_points[used], axis=1)
        if not (np.all(np.isfinite(T)) and np.all(np.isfinite(r))):
            r = np.full(int(used.sum()), np.inf)
        return BoardPose(T, r, used, tuple(int(i) for i in view.ids[~used]))

    def _fit(self, obj: np.ndarray, img: np.ndarray, K: np.ndarray) -> np.ndarray:
        cv2 = self.cv2
        obj = np.ascontiguousarray(obj, dtype=np.float64).reshape(-1, 1, 3)
        img = np.ascontiguousarray(img, dtype=np.float64).reshape(-1, 1, 2)
        K = np.asarray(K, dtype=np.float64)
        ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            ok, rvec, tvec = cv2.solvePnP(obj, img, K, None, flags=cv2.SOLVEPNP_ITERATIVE)
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, None, rvec, tvec)
        return rigid(rvec, tvec)
