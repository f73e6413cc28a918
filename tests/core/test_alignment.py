"""fgs_core.geometry.alignment: each camera's x, y and yaw refined by aligning the views of the
objects with one another, the rig's average kept, corrections past the limits refused."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from fgs_core.geometry.alignment import align_cameras
from fgs_core.testing.frames import make_observation

PIVOT = np.array([0.525, 0.0, 0.0])  # the synthetic workspace's centre on the table


def _move(T: np.ndarray, dx: float, dy: float, yaw_deg: float) -> np.ndarray:
    """``T`` moved by (dx, dy) and turned by yaw about the vertical through PIVOT (world)."""
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    C = np.eye(4)
    C[:2, :2] = [[c, -s], [s, c]]
    C[:3, 3] = PIVOT - C[:3, :3] @ PIVOT + [dx, dy, 0.0]
    return C @ np.asarray(T, float)


@pytest.fixture(scope="module")
def truth():
    obs, _ = make_observation(depth_noise=0.001, seed=3)
    return obs


ERRORS = [(0.006, -0.004, 0.5), (-0.007, 0.003, -0.4), (0.002, 0.008, 0.3), (-0.001, -0.007, -0.4)]


def _miscalibrated(obs, errors=ERRORS):
    frames = [dataclasses.replace(f, camera=dataclasses.replace(f.camera, T_world_cam=_move(f.camera.T_world_cam, *e)))
              for f, e in zip(obs.frames, errors)]
    return dataclasses.replace(obs, frames=tuple(frames))


OBJECTS = np.array([[0.42, -0.12, 0.04], [0.58, 0.1, 0.03], [0.6, -0.15, 0.0125]])  # the shapes' centres


def _apart_mm(obs, truth) -> list[float]:
    """How far apart two cameras put each object's centre (what their views disagree by)."""
    out = []
    for p in OBJECTS:
        seen = []
        for f, t in zip(obs.frames, truth.frames):
            D = np.asarray(f.camera.T_world_cam) @ np.linalg.inv(np.asarray(t.camera.T_world_cam))
            seen.append(D[:3, :3] @ p + D[:3, 3])
        out += [1000 * float(np.linalg.norm(a - b)) for a, b in itertools.combinations(seen, 2)]
    return out


def test_the_views_are_brought_together_and_the_rig_stays_where_it_was(truth):
    bad = _miscalibrated(truth)
    before = _apart_mm(bad, truth)
    fixed, records = align_cameras(bad)
    after = _apart_mm(fixed, truth)
    assert all(r["applied"] and r["method"] == "align" for r in records), records
    assert max(before) > 10 and max(after) < 0.35 * max(before) and np.median(after) < 3.0, (before, after)
    # the corrections average to nothing: the rig as a whole is where its calibration put it
    assert np.allclose(np.mean([r["shift_xy_m"] for r in records], axis=0), 0.0, atol=1e-9)
    assert abs(np.mean([r["yaw_deg"] for r in records])) < 1e-9
    # only x, y and yaw move: heights and tilts are untouched
    for f0, f1 in zip(bad.frames, fixed.frames):
        T0, T1 = np.asarray(f0.camera.T_world_cam), np.asarray(f1.camera.T_world_cam)
        assert abs(T0[2, 3] - T1[2, 3]) < 1e-12 and np.allclose(T0[2, :3], T1[2, :3], atol=1e-12)
        assert f0.depth is f1.depth


def test_a_well_calibrated_rig_is_left_almost_alone(truth):
    fixed, records = align_cameras(truth)
    assert all(r["applied"] for r in records)
    assert max(_apart_mm(fixed, truth)) < 2.0


def test_a_correction_past_the_limits_is_refused_and_recorded(truth):
    bad = _miscalibrated(truth)
    fixed, records = align_cameras(bad, max_shift_m=0.002, max_yaw_deg=0.1)
    refused = [r for r in records if not r["applied"]]
    assert refused and all("exceeds max_shift_m=0.002 or max_yaw_deg=0.1" in r["reason"] for r in refused)
    for r, f0, f1 in zip(records, bad.frames, fixed.frames):
        if not r["applied"]:
            assert np.array_equal(f0.camera.T_world_cam, f1.camera.T_world_cam)


def test_with_one_camera_nothing_moves_and_the_record_says_why(truth):
    one = dataclasses.replace(truth, frames=truth.frames[:1])
    fixed, records = align_cameras(one)
    assert fixed is one and records[0]["applied"] is False and "no other camera" in records[0]["reason"]
    empty = dataclasses.replace(truth, frames=tuple(dataclasses.replace(f, depth=np.zeros_like(f.depth)) for f in truth.frames))
    _, records = align_cameras(empty)
    assert all(not r["applied"] and "object points seen, fewer than" in r["reason"] for r in records)


def _absolute_mm(obs, truth) -> list[float]:
    """How far each camera puts each object's centre from where it is."""
    out = []
    for p in OBJECTS:
        for f, t in zip(obs.frames, truth.frames):
            D = np.asarray(f.camera.T_world_cam) @ np.linalg.inv(np.asarray(t.camera.T_world_cam))
            out.append(1000 * float(np.linalg.norm(D[:3, :3] @ p + D[:3, 3] - p)))
    return out


@pytest.fixture(scope="module")
def model():
    """A known surface to align with (here the objects, as the arm's URDF is for a real rig):
    the noise-free points of every true view above the table, outward normals."""
    from fgs_core.geometry.alignment import _normals
    from fgs_core.geometry.points import backproject

    exact, _ = make_observation(depth_noise=0.0, seed=3)
    pts, towards = [], []
    for f in exact.frames:
        p, _ = backproject(np.asarray(f.depth, float), f.camera)
        p = p[p[:, 2] > 0.01]
        pts.append(p)
        towards.append(np.broadcast_to(np.asarray(f.camera.T_world_cam)[:3, 3], p.shape))
    pts, towards = np.concatenate(pts), np.concatenate(towards)
    n = _normals(pts)[0]
    n *= np.sign(np.einsum("ij,ij->i", n, towards - pts))[:, None]  # towards the cameras: outward
    return pts, n


def test_each_camera_aligned_with_a_known_surface_lands_where_it_is(truth, model):
    from fgs_core.geometry.alignment import align_to_robot

    bad = _miscalibrated(truth)
    fixed, records = align_to_robot(bad, *model)
    assert all(r["method"] == "robot" and r["applied"] and r["seen_through"] < 0.05 for r in records), records
    before, after = _absolute_mm(bad, truth), _absolute_mm(fixed, truth)
    # absolute, not only relative: unlike align_cameras, the rig's placement is corrected too
    assert min(before) > 2.0 and max(after) < 2.0, (before, after)


def test_a_surface_that_is_not_where_the_camera_sees_it_is_refused(truth, model):
    from fgs_core.geometry.alignment import align_to_robot

    pts, n = model
    elsewhere = pts + np.array([0.0, 0.0, 0.05])  # 5 cm up: the camera sees the table through it
    fixed, records = align_to_robot(truth, elsewhere, n)
    assert not any(r["applied"] for r in records), records
    assert all(r["reason"] for r in records)
    for f0, f1 in zip(truth.frames, fixed.frames):
        assert np.array_equal(f0.camera.T_world_cam, f1.camera.T_world_cam)
    _, records = align_to_robot(truth, np.zeros((0, 3)), np.zeros((0, 3)))
    assert all("no surface" in r["reason"] for r in records)


def test_cameras_placed_already_stay_and_the_others_are_aligned_to_them(truth):
    errors = [(0.0, 0.0, 0.0)] + ERRORS[1:]
    bad = _miscalibrated(truth, errors)
    fixed, records = align_cameras(bad, fixed=[bad.frames[0].camera.name])
    assert np.array_equal(fixed.frames[0].camera.T_world_cam, bad.frames[0].camera.T_world_cam)
    assert records[0]["applied"] is False and "fixed" in records[0]["reason"]
    assert all(r["applied"] for r in records[1:]), records
    # the rig's average is not held at the miscalibration: the others come to the placed one
    before, after = _absolute_mm(bad, truth), _absolute_mm(fixed, truth)
    assert max(after) < 0.5 * max(before) and np.median(after) < 3.0, (before, after)


def test_refine_cameras_says_why_the_arm_could_not_place_a_camera_and_aligns_the_views(truth):
    import types

    from fgs_core.app.pipeline import _refine_cameras
    from fgs_core.errors import ConfigError

    bad = _miscalibrated(truth)
    no_model = types.SimpleNamespace(planner=object(), env=object())
    _, recs = _refine_cameras({"enabled": True}, no_model, bad)
    robot, views = recs[: len(bad.frames)], recs[len(bad.frames):]
    assert all(r["method"] == "robot" and not r["applied"] for r in robot), robot
    assert ("no joint state" in robot[0]["reason"]) if bad.robot is None else ("no model of the arm" in robot[0]["reason"])
    assert [r["method"] for r in views] == ["align"] * len(bad.frames) and all(r["applied"] for r in views)

    class OtherArm:
        def robot_surface(self, robot, spacing_m=0.01, geometry="visual"):
            raise ConfigError("robot_state lacks joint(s) ['elbow_joint']")

    from fgs_core.types import RobotState

    with_state = dataclasses.replace(bad, robot=RobotState(joint_names=("a",), positions=np.zeros(1)))
    _, recs = _refine_cameras({"enabled": True, "views": False}, types.SimpleNamespace(planner=OtherArm(), env=object()), with_state)
    assert len(recs) == len(bad.frames) and all("lacks joint" in r["reason"] for r in recs)
