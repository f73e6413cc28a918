"""Geometry helpers for RGB-D point clouds: input checks, back-projection, voxels, polygons.

Frames follow ``fgs_core.types``: depth in metres along the camera's optical axis (OpenCV
camera frame), 0 or NaN missing; ``T_world_cam`` maps camera points to the world.
"""

from __future__ import annotations

from fgs_core.geometry.points import backproject, depth_edge_mask, voxel_ids
from fgs_core.geometry.polygons import convex_hull_2d, points_in_polygon, pull_towards_centroid
from fgs_core.validation import validate_observation  # re-exported: the pointcloud's input checks are the shared ones

__all__ = [
    "validate_observation",
    "backproject",
    "depth_edge_mask",
    "voxel_ids",
    "convex_hull_2d",
    "pull_towards_centroid",
    "points_in_polygon",
]
