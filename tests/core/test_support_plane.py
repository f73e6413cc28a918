"""fgs_core.geometry.support_plane: the table chosen among the planes of a view (over a wider floor,
furniture behind, a camera rolled 10 degrees), with or without gravity, and its one-line
refusals: no plane that could be the table, depth in the wrong unit, the table above the camera,
two tables equally likely."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fgs_core.geometry.points import backproject
from fgs_core.geometry.support_plane import SupportPlaneError, SupportPlaneOptions, check_scene_below_camera, choose_support_plane, outside_polygon
from fgs_core.testing.tables import FLOOR_Z, TABLE_XY, oblique_cameras, rolled, room_observation, room_shapes

UP = np.array([0.0, 0.0, 1.0])


def _world_points(frame):
    return backproject(frame.depth, frame.camera)[0]


def _camera_points(frame):
    return backproject(frame.depth, dataclasses.replace(frame.camera, T_world_cam=np.eye(4)))[0]


@pytest.fixture(scope="module")
def room():
    return room_observation(oblique_cameras())


def test_the_table_not_the_wider_floor_is_chosen_and_its_extent_is_the_table(room):
    obs, truth = room
    for f, t in zip(obs.frames, truth):
        assert (t == 3).sum() > 0.5 * (t == -1).sum()  # the floor is a large part of the view
        sp = choose_support_plane(_world_points(f), up=UP, eye=f.camera.T_world_cam[:3, 3])
        assert abs(sp.height) < 0.003 and sp.chosen.tilt_deg < 0.5 and sp.chosen.objects >= 2
        floors = [c for c in sp.candidates if abs(c.height - FLOOR_Z) < 0.02]
        assert floors and all(c.score < sp.chosen.score for c in floors)
        lo, hi = sp.polygon_xy.min(axis=0), sp.polygon_xy.max(axis=0)
        (x0, x1), (y0, y1) = TABLE_XY
        assert lo[0] > x0 - 0.03 and hi[0] < x1 + 0.03 and lo[1] > y0 - 0.03 and hi[1] < y1 + 0.03
        assert hi[0] - lo[0] > 0.8  # most of the table's depth seen
        # the cabinet behind and the chair beside stand beyond its edge
        assert outside_polygon(np.array([[1.35, 0.0], [0.5, 0.95]]), sp.polygon_xy, 0.02).all()
        assert not outside_polygon(np.array([[0.5, 0.0]]), sp.polygon_xy, 0.02).any()
        assert len(sp.lines()) == len(sp.candidates) and sp.lines()[0].startswith("chosen")


def test_without_gravity_the_table_is_chosen_by_parallel_planes_and_objects(room):
    obs, _ = room
    for f in obs.frames:
        sp = choose_support_plane(_camera_points(f))
        T = f.camera.T_world_cam
        assert abs(sp.height - T[2, 3]) < 0.003  # the camera's height above the table
        up_cam = T[:3, :3].T @ UP
        assert np.degrees(np.arccos(sp.normal @ up_cam)) < 0.3 and not sp.ambiguous


def test_a_camera_rolled_ten_degrees_still_finds_its_table(room):
    cam = oblique_cameras()[0]
    obs, _ = room_observation([rolled(cam, 10.0)], reported=[cam])  # the pose reported level
    f = obs.frames[0]
    sp = choose_support_plane(_world_points(f), up=UP, eye=cam.T_world_cam[:3, 3])
    assert 5.0 < sp.chosen.tilt_deg < 12.0 and abs(sp.height) < 0.03 and sp.chosen.objects >= 2
    strict = SupportPlaneOptions(max_tilt_deg=3.0)
    with pytest.raises(SupportPlaneError, match="no plane could be the table; candidates: plane at z") as e:
        choose_support_plane(_world_points(f), strict, up=UP, eye=cam.T_world_cam[:3, 3], camera="cam0")
    assert "tilted" in str(e.value) and "\n" not in str(e.value)


def test_two_tables_with_objects_on_each_are_ambiguous():
    cam = oblique_cameras()[0]
    cam = dataclasses.replace(cam, T_world_cam=cam.T_world_cam)
    from fgs_core.testing.scenes import look_at_camera

    wide = look_at_camera("cam0", [-0.6, -0.6, 0.9], [0.5, -0.6, -0.1], width=320, height=240, fov_deg=75)
    obs, _ = room_observation([wide], shapes=room_shapes(second_table_objects=3))
    sp = choose_support_plane(_camera_points(obs.frames[0]))
    top2 = [c for c in sp.candidates if not c.rejected][:2]
    assert sp.ambiguous and all(c.objects >= 2 for c in top2), sp.lines()
    # with a prior of the table's height (world frame) the tie is broken
    spw = choose_support_plane(_world_points(obs.frames[0]), up=UP, eye=wide.T_world_cam[:3, 3], prior_height=0.0)
    assert abs(spw.height) < 0.005


def test_depth_in_the_wrong_unit_names_depth_scale(room):
    obs, _ = room
    pts = _camera_points(obs.frames[0])
    for scale in (1e-3, 1e3):
        with pytest.raises(SupportPlaneError, match="depth_scale") as e:
            choose_support_plane(pts * scale, camera="cam0")
        assert e.value.kind == "units" and "\n" not in str(e.value)


def test_a_pose_that_puts_the_table_above_the_camera_is_refused(room):
    obs, _ = room
    f = obs.frames[0]
    flip = np.diag([1.0, -1.0, -1.0, 1.0]) @ f.camera.T_world_cam  # the world turned upside down
    cam = dataclasses.replace(f.camera, T_world_cam=flip)
    pts = backproject(f.depth, cam)[0]
    with pytest.raises(SupportPlaneError, match="puts the table above the camera") as e:
        check_scene_below_camera(pts, flip[:3, 3], "cam0")
    assert e.value.kind == "above"
    with pytest.raises(SupportPlaneError, match="above the camera"):
        choose_support_plane(pts, up=UP, eye=flip[:3, 3], camera="cam0")


def test_refine_plane_finds_the_table_under_a_plane_that_leans_through_the_objects():
    # a RANSAC plane found on a sample can lean by a degree: through the table at one end and
    # the tops of the boxes on it (3 cm) at the other; refitted on every point within 2 cm it
    # is the table again, and the two are then one surface
    from fgs_core.geometry.support_plane import SupportPlaneOptions, refine_plane, same_surface

    rng = np.random.default_rng(0)
    table = np.c_[rng.uniform(0, 1.0, 40000), rng.uniform(-0.4, 0.4, 40000), rng.normal(0, 0.001, 40000)]
    boxes = np.c_[rng.uniform(0.7, 1.0, 3000), rng.uniform(-0.4, 0.4, 3000), 0.03 + rng.normal(0, 0.001, 3000)]
    pts = np.concatenate([table, boxes])
    lean = np.radians(1.0)
    normal = np.array([-np.sin(lean), 0.0, np.cos(lean)])  # rises 1.7 cm over the metre, towards the boxes
    c, n, kept = refine_plane(pts, np.array([0.0, 0.0, 0.0]), normal, band_m=0.02, inlier_m=0.005)
    assert np.degrees(np.arccos(n[2])) < 0.05 and abs(c[2]) < 0.001
    assert kept.max() < len(table)  # the boxes' tops are not in it
    opts = SupportPlaneOptions(inlier_m=0.005)
    assert not same_surface(np.zeros(3), normal, np.array([0.0, 0.0, 0.03]), np.array([0.0, 0.0, 1.0]), opts)
    assert same_surface(c, n, np.array([0.5, 0.1, 0.002]), np.array([0.0, 0.0, 1.0]), opts)


def test_merge_pairs_joins_until_no_pair_joins_and_keeps_the_order():
    from fgs_core.geometry.grouping import merge_pairs

    # numbers join when they differ by 1: 1+2 -> 3 (first pair first), then 3+4 -> 7; 10 stays
    joined = merge_pairs([1, 2, 10, 4], lambda a, b: a + b if abs(a - b) == 1 else None)
    assert joined == [7, 10]
    assert merge_pairs([5, 9], lambda a, b: None) == [5, 9]
    assert merge_pairs([], lambda a, b: a) == []
