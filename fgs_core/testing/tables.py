"""Synthetic RGB-D frames of a finite table over a wider floor, with furniture behind and beside
it and objects on it, seen by oblique cameras that may be rolled: the scenes the support-plane
chooser (``fgs_core.geometry.support_plane``) must get right. Built on ``fgs_core.testing.frames``."""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from fgs_core.testing.frames import Shape, default_shapes, render_frame
from fgs_core.testing.scenes import look_at_camera
from fgs_core.types import Bounds, CameraInfo, Observation, RGBDFrame

TABLE_XY = ((-0.1, 1.1), (-0.7, 0.7))  # the table top: this rectangle of z = 0
FLOOR_Z = -0.75
BIG_WORKSPACE = Bounds(lower=np.array([-1.5, -1.5, -1.0]), upper=np.array([2.0, 1.5, 0.6]))


def room_shapes(second_table_objects: int = 0) -> list[Shape]:
    """The default objects on the table (indices 0-2), then a floor of another colour 75 cm
    below it, a cabinet behind the far edge standing 35 cm above the table, a chair seat
    beside it; with ``second_table_objects``, a second, lower table beyond the cabinet's side
    with that many boxes on it."""
    shapes = default_shapes() + [
        Shape("box", "floor", (0.5, 0.0, FLOOR_Z - 0.005), (8.0, 8.0, 0.01), (0.35, 0.35, 0.42)),
        Shape("box", "cabinet", (1.35, 0.0, (FLOOR_Z + 0.35) / 2), (0.3, 1.2, 0.35 - FLOOR_Z), (0.6, 0.6, 0.65)),
        Shape("box", "chair", (0.5, 0.95, -0.3), (0.4, 0.4, 0.05), (0.2, 0.5, 0.3)),
    ]
    if second_table_objects:
        shapes.append(Shape("box", "table2", (0.5, -1.25, -0.21), (1.2, 0.8, 0.02), (0.5, 0.4, 0.3)))
        for k in range(second_table_objects):
            shapes.append(Shape("box", f"thing{k}", (0.2 + 0.3 * k, -1.25, -0.2 + 0.03), (0.08, 0.08, 0.06), (0.2, 0.3 + 0.2 * k, 0.8)))
    return shapes


def rolled(cam: CameraInfo, roll_deg: float) -> CameraInfo:
    """``cam`` turned about its optical axis by ``roll_deg``."""
    T = np.array(cam.T_world_cam, float)
    T[:3, :3] = T[:3, :3] @ Rotation.from_euler("z", roll_deg, degrees=True).as_matrix()
    return dataclasses.replace(cam, T_world_cam=T)


def oblique_cameras(width: int = 320, height: int = 240) -> list[CameraInfo]:
    """Two cameras 0.8-0.9 m above the table looking down about 30 degrees from its near
    side: the floor fills as much of the image as the table does."""
    return [look_at_camera("cam0", [-0.9, -0.3, 0.8], [0.5, 0.0, 0.0], width=width, height=height, fov_deg=65),
            look_at_camera("cam1", [-0.7, 0.6, 0.9], [0.5, 0.0, 0.0], width=width, height=height, fov_deg=65)]


def room_observation(cameras, shapes=None, reported=None, depth_noise: float = 0.002, seed: int = 0,
                     workspace: Bounds = BIG_WORKSPACE, table_height: float = 0.0) -> tuple[Observation, list[np.ndarray]]:
    """Frames of ``shapes`` (``room_shapes()``) by ``cameras``; each frame reports the pose in
    ``reported`` (default: the true one). Returns the observation and the true instance images
    (shape index; -1 table; -2 nothing)."""
    shapes = room_shapes() if shapes is None else shapes
    rng = np.random.default_rng(seed)
    frames, truth = [], []
    for i, cam in enumerate(cameras):
        rgb, depth, inst = render_frame(shapes, cam, rng, depth_noise, table_xy=TABLE_XY)
        shown = cam if reported is None else reported[i]
        frames.append(RGBDFrame(rgb=rgb, depth=depth, camera=shown, detections=()))
        truth.append(inst)
    return Observation(frames=tuple(frames), robot=None, workspace=workspace, table_height=table_height), truth
