"""The robot model: IK round trips, agreement with PyBullet's forward kinematics, a second arm."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fgs_core.config import resolve_urdf
from fgs_planners.grasps import tool_down_rotation
from fgs_planners.robot_model import RobotModel, pose_error


@pytest.fixture(scope="module")
def ur5e_model(ur5e):
    return RobotModel(ur5e)


def _targets(n: int, rng: np.random.Generator):
    """TCP poses over the table workspace: tool down with random yaw and up to 30 deg tilt."""
    for _ in range(n):
        p = [rng.uniform(0.3, 0.7), rng.uniform(-0.3, 0.3), rng.uniform(0.03, 0.35)]
        tilt = Rotation.from_rotvec(np.r_[rng.normal(size=2), 0.0] / np.sqrt(2) * rng.uniform(0, np.deg2rad(30))).as_matrix()
        T = np.eye(4)
        T[:3, :3] = tilt @ tool_down_rotation(rng.uniform(-np.pi, np.pi))
        T[:3, 3] = p
        yield T


def test_home_points_the_tool_down(ur5e_model):
    T = ur5e_model.fk(ur5e_model.home)
    assert T[2, 2] < -0.999  # TCP z axis along world -z
    assert 0.3 < T[0, 3] < 0.6 and T[2, 3] > 0.3  # above the front of the table


def test_ik_round_trip_within_1mm_1deg(ur5e_model):
    rng = np.random.default_rng(0)
    times = []
    for T in _targets(40, rng):
        res = ur5e_model.ik(T, ur5e_model.home, rng=rng)
        assert res.ok, (T, res)
        assert ur5e_model.within_limits(res.q)
        dp, dr = pose_error(ur5e_model.fk(res.q), T)
        assert dp < 1e-3 and dr < np.deg2rad(1.0)
        times.append(res.time_s)
    assert np.median(times) < 0.002  # the 2 ms a waypoint budget, with room on a loaded machine


def test_ik_unreachable_reports_not_ok(ur5e_model):
    T = np.eye(4)
    T[:3, :3] = tool_down_rotation(0.0)
    T[:3, 3] = [1.6, 0.0, 0.2]
    res = ur5e_model.ik(T, ur5e_model.home)
    assert not res.ok and res.position_error > 0.3


@pytest.mark.sim
def test_fk_matches_pybullet(ur5e):
    pybullet = pytest.importorskip("pybullet")
    cfg = vars(ur5e).copy()
    cfg["base_xyz"] = [0.1, -0.2, 0.05]
    cfg["base_rpy"] = [0.0, 0.0, 0.5]
    model = RobotModel(cfg)
    cid = pybullet.connect(pybullet.DIRECT)
    try:
        quat = pybullet.getQuaternionFromEuler(cfg["base_rpy"])
        body = pybullet.loadURDF(resolve_urdf(cfg["urdf"]), cfg["base_xyz"], quat, useFixedBase=True, physicsClientId=cid)
        joints, links = {}, {}
        for j in range(pybullet.getNumJoints(body, physicsClientId=cid)):
            info = pybullet.getJointInfo(body, j, physicsClientId=cid)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
        rng = np.random.default_rng(1)
        for _ in range(5):
            q = model.home + rng.uniform(-1.0, 1.0, size=len(model.home))
            for name, v in zip(model.joint_names, q):
                pybullet.resetJointState(body, joints[name], float(v), physicsClientId=cid)
            for frame in ("tool0", "wrist_2_link", "forearm_link"):
                st = pybullet.getLinkState(body, links[frame], computeForwardKinematics=True, physicsClientId=cid)
                T_pb = np.eye(4)
                T_pb[:3, :3] = np.array(pybullet.getMatrixFromQuaternion(st[5])).reshape(3, 3)
                T_pb[:3, 3] = st[4]
                dp, dr = pose_error(model.fk(q, frame), T_pb)
                assert dp < 1e-5 and dr < 1e-5, frame
            # and the TCP is tool0 moved by tcp_offset along tool0's axes
            T_tool = model.fk(q, "tool0")
            assert np.allclose(model.fk(q)[:3, 3], T_tool[:3, 3] + T_tool[:3, :3] @ np.asarray(cfg["tcp_offset"]), atol=1e-9)
    finally:
        pybullet.disconnect(cid)


def test_second_arm_by_config_panda(panda, tabletop, into_bowl):
    """Any URDF with a named tool frame works by config: the Panda from pybullet_data."""
    pytest.importorskip("pybullet_data")
    from fgs_planners.placo_planner import PlacoPlanner

    planner = PlacoPlanner(robot=vars(panda).copy())
    assert planner.joint_names == tuple(panda.arm_joints) and len(planner.joint_names) == 7
    assert planner.model.fk(planner.model.home)[2, 2] < -0.999  # its home points the tool down
    rng = np.random.default_rng(2)
    for T in _targets(10, rng):
        res = planner.model.ik(T, planner.model.home, rng=rng)
        if res.ok:
            dp, dr = pose_error(planner.model.fk(res.q), T)
            assert dp < 1e-3 and dr < np.deg2rad(1.0)
    scene, task = tabletop
    plan = planner.plan(scene, task, into_bowl, None)
    assert plan.ok, plan.diagnostics.get("message")
    assert plan.segments[0].trajectory.joint_names == tuple(panda.arm_joints)
    assert np.linalg.norm(planner.model.fk(plan.segments[-1].trajectory.positions[0])[:3, 3] - plan.place_pose[:3, 3]) < 1e-3
