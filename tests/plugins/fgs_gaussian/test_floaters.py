"""Floaters: Gaussians outside the workspace that no view's depth supports are found; those on
an observed surface, and everything inside the workspace, are kept."""

from __future__ import annotations

import numpy as np

from fgs_core.types import Bounds, RGBDFrame
from fgs_gaussian.floaters import depth_supported, floater_mask
from fgs_gaussian.synthetic import look_at


def _frame_of_plane(z_plane: float = 0.0, hole: bool = False) -> RGBDFrame:
    """A camera 1 m above the plane z = z_plane looking straight down; depth is that plane,
    with the left half missing when ``hole``."""
    cam = look_at("top", eye=[0.0, 0.0, z_plane + 1.0], target=[0.0, 0.001, z_plane], width=64, height=48, fov_deg=90.0)
    depth = np.full((48, 64), 1.0, dtype=np.float32)
    if hole:
        depth[:, :32] = 0.0
    return RGBDFrame(rgb=np.zeros((48, 64, 3), np.uint8), depth=depth, camera=cam)


WS = Bounds(lower=np.array([-0.1, -0.1, 0.0]), upper=np.array([0.1, 0.1, 0.3]))


def test_on_the_surface_is_supported_in_front_or_behind_is_not():
    f = _frame_of_plane()
    means = np.array([[0.3, 0.2, 0.0], [0.3, 0.2, 0.3], [0.3, 0.2, -0.3], [5.0, 5.0, 0.0]])
    got = depth_supported(means, np.full(4, 0.001), [f], tolerance_m=0.02)
    # on the plane; 30 cm in front of it (free space); 30 cm behind it (never seen); outside the image
    assert got.tolist() == [True, False, False, False]


def test_a_large_gaussian_gets_a_wider_tolerance():
    f = _frame_of_plane()
    means = np.array([[0.3, 0.2, 0.05]])
    assert not depth_supported(means, np.array([0.01]), [f], 0.02)[0]
    assert depth_supported(means, np.array([0.03]), [f], 0.02)[0]


def test_floaters_are_outside_the_workspace_and_unsupported():
    f = _frame_of_plane(hole=True)
    means = np.array([
        [0.0, 0.0, 0.2],    # inside the workspace, in free space: kept (never a floater)
        [0.3, 0.2, 0.0],    # outside, on the observed plane: kept
        [0.3, 0.2, 0.25],   # outside, floating above the plane: floater
        [-0.3, 0.2, 0.0],   # outside, where the view has no depth: floater
        [0.12, 0.0, 0.2],   # within the margin of the workspace: kept
    ])
    got = floater_mask(means, np.full(len(means), 0.001), [f], WS, margin_m=0.05, tolerance_m=0.02)
    assert got.tolist() == [False, False, True, True, False]


def test_one_supporting_view_is_enough():
    seen, unseen = _frame_of_plane(), _frame_of_plane(hole=True)
    means = np.array([[-0.3, 0.2, 0.0]])
    assert floater_mask(means, np.array([0.001]), [unseen], WS, 0.05, 0.02)[0]
    assert not floater_mask(means, np.array([0.001]), [unseen, seen], WS, 0.05, 0.02)[0]


def test_no_workspace_no_floaters():
    assert not floater_mask(np.array([[9.0, 9.0, 9.0]]), np.array([0.01]), [_frame_of_plane()], None, 0.05, 0.02).any()
