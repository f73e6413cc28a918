"""The ChArUco calibration board of ``env.calibration_board``: its texture, mesh and pose.

OpenCV is imported here only, and only when a board is configured. The board frame is
OpenCV's (``cv2.aruco.CharucoBoard``): the origin at the top-left corner of the board's image,
x along the image's top edge, y down its left edge, z into the board. The mesh is a grid of
small triangles (so no renderer's texture interpolation can bend it) whose texture coordinates
put that image on it the right way round: PyBullet's texture v runs up from the image's
bottom row, which was checked by detecting the rendered board (``fgs calibrate``'s tests).
"""

from __future__ import annotations

import math
import os
from typing import Any, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from fgs_core.errors import ConfigError
from fgs_core.extras import CALIBRATE_EXTRA, import_cv2_aruco

__all__ = ["import_cv2", "check_board", "board_size", "write_texture", "table_pose", "tool_transform", "board_mesh"]

EXTRA = CALIBRATE_EXTRA


def import_cv2():
    """The cv2 module with its ArUco part, or a ``ConfigError`` naming the extra."""
    return import_cv2_aruco("env.calibration_board", "CharucoBoard")


def _numbers(value: Any, n: int, what: str) -> list[float]:
    try:
        vals = [float(v) for v in value]
    except (TypeError, ValueError):
        raise ConfigError(f"{what}: must be {n} numbers, got {value!r}") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise ConfigError(f"{what}: must be {n} finite numbers, got {value!r}")
    return vals


def check_board(cfg) -> Any:
    """The ``cv2.aruco.CharucoBoard`` of a ``CalibrationBoardConfig``; ``ConfigError`` naming the
    field for a board that cannot be drawn (too few squares, a marker not inside its square, a
    dictionary unknown or too small for the board's markers, a pose of the wrong length)."""
    cv2 = import_cv2()
    what = "env.calibration_board"
    if int(cfg.squares_x) < 2 or int(cfg.squares_y) < 2:
        raise ConfigError(f"{what}: squares_x and squares_y must be >= 2, got {cfg.squares_x}x{cfg.squares_y}")
    if not 0 < float(cfg.marker_length_m) < float(cfg.square_length_m):
        raise ConfigError(
            f"{what}: marker_length_m ({cfg.marker_length_m}) must be positive and smaller than square_length_m ({cfg.square_length_m})"
        )
    code = getattr(cv2.aruco, str(cfg.dictionary), None)
    if not str(cfg.dictionary).startswith("DICT_") or not isinstance(code, int):
        raise ConfigError(f"{what}.dictionary={cfg.dictionary!r}: not an OpenCV ArUco dictionary (e.g. DICT_4X4_50, DICT_5X5_100)")
    dictionary = cv2.aruco.getPredefinedDictionary(code)
    needed = (int(cfg.squares_x) * int(cfg.squares_y)) // 2
    if needed > dictionary.bytesList.shape[0]:
        raise ConfigError(
            f"{what}: a {cfg.squares_x}x{cfg.squares_y} board needs {needed} markers but {cfg.dictionary} has "
            f"{dictionary.bytesList.shape[0]}; take a larger dictionary"
        )
    _numbers(cfg.pose, 4, f"{what}.pose ([x, y, z, yaw_deg])")
    if cfg.tool_pose is not None:
        _numbers(cfg.tool_pose, 6, f"{what}.tool_pose ([x, y, z, roll_deg, pitch_deg, yaw_deg])")
    if float(cfg.texture_px_per_m) * float(cfg.square_length_m) < 8:
        raise ConfigError(f"{what}.texture_px_per_m={cfg.texture_px_per_m}: fewer than 8 texture pixels per square")
    return cv2.aruco.CharucoBoard((int(cfg.squares_x), int(cfg.squares_y)), float(cfg.square_length_m), float(cfg.marker_length_m), dictionary)


def board_size(cfg) -> tuple[float, float]:
    """The board's width (along its x) and height (along its y), metres."""
    return int(cfg.squares_x) * float(cfg.square_length_m), int(cfg.squares_y) * float(cfg.square_length_m)


def write_texture(cfg, folder: str) -> str:
    """Draw the board (whole squares of texture pixels, no margin) into a PNG in ``folder``."""
    cv2 = import_cv2()
    board = check_board(cfg)
    per_square = max(8, int(round(float(cfg.square_length_m) * float(cfg.texture_px_per_m))))
    size = (int(cfg.squares_x) * per_square, int(cfg.squares_y) * per_square)
    image = board.generateImage(size, marginSize=0, borderBits=1)
    path = os.path.join(folder, "calibration_board.png")
    if not cv2.imwrite(path, image):
        raise ConfigError(f"env.calibration_board: could not write its texture {path!r}")
    return path


def table_pose(pose: Sequence[float]) -> np.ndarray:
    """``T_world_board`` of a board lying face up: origin at (x, y, z), x axis at ``yaw_deg``
    from the world's +x about the vertical, z into the table."""
    x, y, z, yaw = _numbers(pose, 4, "env.calibration_board.pose")
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", yaw, degrees=True).as_matrix() @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [x, y, z]
    return T


def tool_transform(tool_pose: Sequence[float]) -> np.ndarray:
    """``T_tcp_board`` from ``[x, y, z, roll_deg, pitch_deg, yaw_deg]`` (extrinsic x-y-z)."""
    x, y, z, r, p, w = _numbers(tool_pose, 6, "env.calibration_board.tool_pose")
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [r, p, w], degrees=True).as_matrix()
    T[:3, 3] = [x, y, z]
    return T


def board_mesh(width: float, height: float, cells: int = 8) -> dict[str, list]:
    """Vertices (board frame, z = 0), triangle indices, texture coordinates and normals of a
    ``cells`` x ``cells`` grid over the board, its front (-z, the printed face) towards the viewer."""
    verts, uvs, idx = [], [], []
    for j in range(cells + 1):
        for i in range(cells + 1):
            u, v = i / cells, j / cells
            verts.append([u * width, v * height, 0.0])
            uvs.append([u, 1.0 - v])  # PyBullet's texture v = 0 is the image's bottom row
    for j in range(cells):
        for i in range(cells):
            a = j * (cells + 1) + i
            b, c = a + 1, a + cells + 1
            idx += [a, c, b, b, c, c + 1]
    return {"vertices": verts, "indices": idx, "uvs": uvs, "normals": [[0.0, 0.0, -1.0]] * len(verts)}
