"""Pure helpers of the planners: time parameterisation, grasp geometry, voxel obstacles."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_planners.grasps import robust_top, suction_grasps, top_contact
from fgs_planners.timing import hold, time_parameterize, trapezoid


@pytest.mark.parametrize("length", [0.05, 0.5, 3.0])
def test_trapezoid_reaches_the_end_within_limits(length):
    path = np.array([[0.0, 0.0], [length, -0.5 * length]])
    tr = time_parameterize(path, ("a", "b"), 1.0, 2.0, dt=0.01)
    assert np.allclose(tr.positions[-1], path[-1]) and np.allclose(tr.velocities[[0, -1]], 0)
    assert np.max(np.abs(tr.velocities)) <= 1.0 + 1e-9
    acc = np.diff(tr.velocities, axis=0) / np.diff(tr.times)[:, None]
    assert np.max(np.abs(acc)) <= 2.0 * 1.001 + 1e-9
    duration, _, _ = trapezoid(length, 1.0, 2.0)
    assert tr.duration == pytest.approx(duration, rel=1e-6)
    # positions integrate the velocities (consistent derivative)
    integ = np.concatenate([[0.0], np.cumsum(0.5 * (tr.velocities[1:, 0] + tr.velocities[:-1, 0]) * np.diff(tr.times))])
    assert np.max(np.abs(integ - tr.positions[:, 0])) < 1e-3


def test_stop_at_vertices_and_corners():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])  # a right-angle corner
    tr = time_parameterize(path, ("a", "b"), 1.0, 2.0, dt=0.01, stop_at_vertices=True)
    at_corner = np.argmin(np.linalg.norm(tr.positions - path[1], axis=1))
    assert np.allclose(tr.velocities[at_corner], 0, atol=1e-9)
    through = time_parameterize(path, ("a", "b"), 1.0, 2.0, dt=0.01)  # passes the corner at speed: slowed to keep accelerations
    acc = np.diff(through.velocities, axis=0) / np.diff(through.times)[:, None]
    assert np.max(np.abs(acc)) <= 2.0 * 1.001 + 1e-9
    h = hold([1.0, 2.0], ("a", "b"), 0.3, 0.02)
    assert h.duration == pytest.approx(0.3) and np.all(h.velocities == 0)


def test_robust_top_ignores_flying_pixels():
    rng = np.random.default_rng(0)
    z = np.concatenate([0.05 + rng.normal(scale=0.0015, size=200), [0.09, 0.12, 0.2]])
    assert abs(robust_top(z) - 0.05) < 0.004


def test_top_contact_and_tilted_grasps():
    rng = np.random.default_rng(1)
    # a 6 x 4 x 3 cm box top face and sides (a sponge)
    top = np.column_stack([rng.uniform(0.47, 0.53, 300), rng.uniform(0.08, 0.12, 300), np.full(300, 0.03)])
    side = np.column_stack([np.full(100, 0.47), rng.uniform(0.08, 0.12, 100), rng.uniform(0, 0.03, 100)])
    pts = np.vstack([top, side])
    c, n = top_contact(pts)
    assert np.allclose(c, [0.5, 0.1, 0.03], atol=0.005)
    assert n[2] > 0.99
    grasps = suction_grasps(pts, None, yaw=0.3, tilts_deg=[15.0], tilt_directions=4)
    assert len(grasps) == 5 and grasps[0].kind == "top" and grasps[0].tilt == 0.0
    R = grasps[0].T_world_tcp[:3, :3]
    assert np.allclose(R[:, 2], [0, 0, -1]) and np.isclose(np.arctan2(R[1, 0], R[0, 0]), 0.3)
    for g in grasps[1:]:
        assert np.isclose(np.degrees(np.arccos(-g.T_world_tcp[2, 2])), 15.0)
    # an obstacle right beside the object lowers the clearance ranking term
    wall = np.column_stack([np.full(50, 0.555), rng.uniform(0.05, 0.15, 50), rng.uniform(0, 0.1, 50)])
    near = suction_grasps(pts, wall, yaw=0.3, tilts_deg=[], tilt_directions=0)
    assert near[0].clearance < 0.06 and near[0].cost > grasps[0].cost


def test_voxel_boxes_keep_a_bowl_hollow():
    from fgs_core.testing import scenes
    from fgs_planners.collision import voxel_boxes

    pts = scenes.bowl_points([0.5, 0.0], radius=0.08, height=0.06)
    boxes = voxel_boxes(pts, 0.02, 0.005)
    inside = [c for c, size in boxes if np.linalg.norm(c[:2] - [0.5, 0.0]) < 0.05 and c[2] + size[2] / 2 > 0.03]
    assert not inside  # nothing above the floor in the bowl's middle
    lo = np.min([c - s / 2 for c, s in boxes], axis=0)
    hi = np.max([c + s / 2 for c, s in boxes], axis=0)
    assert np.all(lo <= pts.min(axis=0)) and np.all(hi >= pts.max(axis=0))
