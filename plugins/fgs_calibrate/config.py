"""What ``fgs calibrate`` is asked to do: the board, the mode and the limits (dataclasses and
parsing only; no OpenCV here).

Frames: the world is the robot base frame (z up, metres); cameras use the OpenCV convention
(x right, y down, z forward); ``T_world_cam`` maps camera to world coordinates. The board frame
is OpenCV's ``CharucoBoard`` frame: the origin at the top-left corner of the board's image (as
``CharucoBoard.generateImage`` draws it: a black square there, marker 0 in the square to its
right), x along the image's top edge, y down its left edge, z into the board.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from fgs_core.errors import ConfigError
from fgs_core.options import finite, non_negative, positive

__all__ = ["BoardSpec", "CalibrateRequest", "parse_numbers", "board_pose_matrix", "MODES", "EXTRA"]

EXTRA = "pip install 'forecast-gs[calibrate]'"
MODES = ("board_pose", "hand_eye", "table_plane")


def parse_numbers(text: str, n: int, what: str) -> list[float]:
    """``n`` comma-separated finite numbers; ``ConfigError`` naming ``what`` otherwise."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise ConfigError(f"{what}: {text!r} is not {n} comma-separated numbers") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise ConfigError(f"{what}: needs {n} comma-separated finite numbers, got {text!r}")
    return vals


@dataclass(frozen=True)
class BoardSpec:
    """A ChArUco board: ``squares_x`` x ``squares_y`` chessboard squares of ``square_length_m``,
    ArUco markers of ``marker_length_m`` (inside the white squares) from ``dictionary``
    (an OpenCV name: ``DICT_4X4_50``, ``DICT_5X5_100``, ...). Measure the printed lengths: a
    board printed 2% too small makes every camera 2% too close."""

    squares_x: int
    squares_y: int
    square_length_m: float
    marker_length_m: float
    dictionary: str = "DICT_4X4_50"

    @classmethod
    def parse(cls, text: str) -> "BoardSpec":
        """``SQUARES_X,SQUARES_Y,SQUARE_M,MARKER_M[,DICTIONARY]``, e.g. ``9,7,0.06,0.045,DICT_4X4_50``."""
        what = "--board (SQUARES_X,SQUARES_Y,SQUARE_M,MARKER_M[,DICTIONARY])"
        parts = [p.strip() for p in str(text).split(",")]
        if len(parts) not in (4, 5):
            raise ConfigError(f"{what}: got {text!r}")
        try:
            sx, sy = int(parts[0]), int(parts[1])
            sq, mk = float(parts[2]), float(parts[3])
        except ValueError:
            raise ConfigError(f"{what}: {text!r} has a value that is not a number") from None
        spec = cls(sx, sy, sq, mk, parts[4] if len(parts) == 5 else "DICT_4X4_50")
        spec.check()
        return spec

    def check(self) -> None:
        if self.squares_x < 2 or self.squares_y < 2:
            raise ConfigError(f"--board: needs at least 2x2 squares, got {self.squares_x}x{self.squares_y}")
        if not (math.isfinite(self.square_length_m) and self.square_length_m > 0):
            raise ConfigError(f"--board: the square length must be a positive number of metres, got {self.square_length_m}")
        if not 0 < self.marker_length_m < self.square_length_m:
            raise ConfigError(
                f"--board: the marker length ({self.marker_length_m} m) must be positive and smaller than the square ({self.square_length_m} m)"
            )
        if not self.dictionary.startswith("DICT_"):
            raise ConfigError(f"--board: {self.dictionary!r} is not an ArUco dictionary name (e.g. DICT_4X4_50, DICT_5X5_100)")

    @property
    def num_corners(self) -> int:
        """Inner chessboard corners: the points a camera can find."""
        return (self.squares_x - 1) * (self.squares_y - 1)

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def board_pose_matrix(x: float, y: float, z: float, yaw_deg: float) -> np.ndarray:
    """``T_world_board`` of a board lying face up on the table: its origin at (x, y, z) (z: the
    printed face's height), its x axis turned ``yaw_deg`` about the vertical from the world's
    +x (counter-clockwise seen from above), so its y axis points at yaw - 90 degrees and its z
    axis down into the table."""
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    T = np.eye(4)
    T[:3, 0] = [c, s, 0.0]
    T[:3, 1] = [s, -c, 0.0]
    T[:3, 2] = [0.0, 0.0, -1.0]
    T[:3, 3] = [x, y, z]
    return T


@dataclass(frozen=True)
class CalibrateRequest:
    """One ``fgs calibrate`` call.

    ``capture``: the capture folder whose ``capture.json`` gets the new ``T_world_cam``.
    ``mode``: ``board_pose`` (``board_pose`` = x, y, z, yaw_deg of the board in the world),
    ``hand_eye`` (``hand_eye`` = capture folders of the board held by the arm, each with the
    gripper's pose in its metadata) or ``table_plane`` (one camera: ``base_xy`` and
    ``heading_deg`` of the camera, given by the user). ``cameras``: the cameras to calibrate
    (empty: all of the capture's; ``table_plane`` needs exactly one when there are several).
    A camera fails when it finds fewer than ``min_corners`` board corners, when its RMS
    reprojection error exceeds ``max_error_px``, or (hand-eye) when fewer than ``min_poses``
    captures show it the board; then nothing is written. ``dry_run``: print, write nothing.
    """

    capture: str
    mode: str
    board: Optional[BoardSpec] = None
    board_pose: Optional[tuple[float, float, float, float]] = None
    hand_eye: tuple[str, ...] = ()
    base_xy: Optional[tuple[float, float]] = None
    heading_deg: Optional[float] = finite(None)
    cameras: tuple[str, ...] = ()
    max_error_px: float = non_negative(1.0)
    min_corners: int = positive(8)
    min_poses: int = positive(5)
    plane_inlier_m: float = non_negative(0.005)
    dry_run: bool = False

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError(f"calibration mode {self.mode!r}: valid are {', '.join(MODES)}")
        if self.mode in ("board_pose", "hand_eye") and self.board is None:
            raise ConfigError("--board is needed to find the board (SQUARES_X,SQUARES_Y,SQUARE_M,MARKER_M[,DICTIONARY])")
        if self.mode == "board_pose" and self.board_pose is None:
            raise ConfigError("--board-pose X,Y,Z,YAW_DEG is needed: where the board lies in the robot base frame")
        if self.mode == "hand_eye" and not self.hand_eye:
            raise ConfigError("--hand-eye needs capture folders of the board held by the arm")
        if self.mode == "table_plane" and (self.base_xy is None or self.heading_deg is None):
            raise ConfigError("--table-fallback needs --base-xy X,Y and --heading-deg DEG (the camera's position and heading)")
        if not (self.max_error_px > 0):
            raise ConfigError(f"--max-error-px must be positive, got {self.max_error_px}")
        if self.min_corners < 4:
            raise ConfigError(f"--min-corners must be at least 4 (a pose needs 4 points), got {self.min_corners}")
        if self.min_poses < 3:
            raise ConfigError(f"--min-poses must be at least 3 (hand-eye needs 3 poses), got {self.min_poses}")
        if not (self.plane_inlier_m > 0):
            raise ConfigError(f"--plane-inlier-mm must be positive, got {1000 * self.plane_inlier_m}")
