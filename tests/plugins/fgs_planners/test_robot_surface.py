"""The arm's surface from its URDF (``PlacoPlanner.robot_surface``) and the cameras refined
against it (``fgs_core.geometry.alignment.align_to_robot``) on the real simulator: the surface lies on
the arm the simulator renders, and on ``env=sim_hard`` (each camera's calibration off by
5 mm and 0.5 degrees an axis) levelling and then the arm bring each camera's error at the
objects down, measured against the simulator's true camera poses."""

from __future__ import annotations

import importlib.resources
import statistics

import numpy as np
import pytest

from fgs_core.testing.presets import preset

pytestmark = [pytest.mark.sim]

pytest.importorskip("pybullet")
pytest.importorskip("trimesh")
yaml = pytest.importorskip("yaml")


def _conf(*parts) -> dict:
    return yaml.safe_load(importlib.resources.files("fgs_conf").joinpath(*parts).read_text())


@pytest.fixture(scope="module")
def planner():
    from fgs_planners.placo_planner import PlacoPlanner

    return PlacoPlanner(robot=preset("robot", "ur5e"))


def _env(**options):
    from fgs_sim.env import SimEnv

    return SimEnv(task=_conf("task", "apple_to_bowl.yaml"), robot=preset("robot", "ur5e"), **options)


def test_the_surface_lies_on_the_arm_the_simulator_draws(planner):
    from scipy.spatial import cKDTree

    from fgs_core.geometry.points import backproject

    env = _env()
    try:
        obs = env.reset(0)
        points, normals = planner.robot_surface(obs.robot, 0.005, env.robot_geometry)
        assert env.robot_geometry == "collision" and len(points) > 10000
        assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)
        tree = cKDTree(points)
        for cam in env.cameras:
            _, depth, seg = env._render(cam)
            p, _ = backproject(depth, cam, seg == env.robot_id)
            d, _ = tree.query(p)
            # the suction cup the simulator adds is not in the URDF: a few pixels lie off it
            assert len(p) > 1000 and np.median(d) < 0.004 and np.mean(d < 0.01) > 0.85, (cam.name, np.median(d))
        # the other geometry of the URDF is not what the simulator draws: measurably off
        visual, _ = planner.robot_surface(obs.robot, 0.005, "visual")
        _, depth, seg = env._render(env.cameras[1])
        p, _ = backproject(depth, env.cameras[1], seg == env.robot_id)
        assert np.median(cKDTree(visual).query(p)[0]) > 2 * np.median(tree.query(p)[0])
    finally:
        env.close()


def _error_at_objects_mm(obs, env) -> list[float]:
    out = []
    for f, cam in zip(obs.frames, env.cameras):
        D = np.asarray(f.camera.T_world_cam) @ np.linalg.inv(np.asarray(cam.T_world_cam))
        for name in env.object_names:
            q = np.asarray(env.object_pose(name))[:3, 3]
            out.append(1000 * float(np.linalg.norm(D[:3, :3] @ q + D[:3, 3] - q)))
    return out


def test_levelled_then_refined_against_the_arm_each_camera_is_within_millimetres(planner):
    from fgs_core.geometry.alignment import align_to_robot
    from fgs_core.geometry.extrinsics import level_cameras_on_table

    env = _env(calibration_noise_m=0.005, calibration_noise_deg=0.5)
    levelled, refined = [], []
    try:
        for seed in (1, 4, 7):
            obs, _ = level_cameras_on_table(env.reset(seed))
            levelled += _error_at_objects_mm(obs, env)
            points, normals = planner.robot_surface(obs.robot, 0.005, env.robot_geometry)
            fixed, records = align_to_robot(obs, points, normals)
            assert [r["camera"] for r in records] == [f.camera.name for f in obs.frames]
            assert all(r["method"] == "robot" and r["applied"] and r["pairs"] > 500 for r in records), records
            refined += _error_at_objects_mm(fixed, env)
            # only x, y and yaw move
            for f0, f1 in zip(obs.frames, fixed.frames):
                T0, T1 = np.asarray(f0.camera.T_world_cam), np.asarray(f1.camera.T_world_cam)
                assert abs(T0[2, 3] - T1[2, 3]) < 1e-12 and np.allclose(T0[2, :3], T1[2, :3], atol=1e-12)
    finally:
        env.close()
    assert statistics.median(levelled) > 5.0, levelled  # the rig is off: the test means something
    assert statistics.median(refined) < 0.5 * statistics.median(levelled) and max(refined) < 8.0, (levelled, refined)


def test_a_joint_state_the_arm_was_not_in_is_refused_not_forced(planner):
    """Frames captured with the shoulder lifted 0.3 rad from where the joint state says: the
    cameras that see the upper arm see through the arm's model where it should be, and
    keep their poses. (A camera that sees only the base and the shoulder, round about the
    pan axis, cannot tell; docs/real-robot.md says so.)"""
    import dataclasses

    from fgs_core.geometry.alignment import align_to_robot

    env = _env()
    try:
        obs = env.reset(0)
        points, normals = planner.robot_surface(obs.robot, 0.005, env.robot_geometry)
        _, right = align_to_robot(obs, points, normals)
        assert all(r["applied"] and r["seen_through"] < 0.06 for r in right), right
        wrong = dataclasses.replace(obs.robot, positions=np.asarray(obs.robot.positions) + np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0]))
        points, normals = planner.robot_surface(wrong, 0.005, env.robot_geometry)
        fixed, records = align_to_robot(obs, points, normals)
        refused = [r for r in records if not r["applied"]]
        assert len(refused) >= 2 and all("is the joint state the one" in r["reason"] or "exceeds" in r["reason"] for r in refused), records
        for r, f0, f1 in zip(records, obs.frames, fixed.frames):
            if not r["applied"]:
                assert np.array_equal(f0.camera.T_world_cam, f1.camera.T_world_cam)
    finally:
        env.close()
