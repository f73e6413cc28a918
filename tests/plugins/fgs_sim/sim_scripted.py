"""A scripted pick-and-place for the sim env's tests: PyBullet's own IK on a separate, bare copy
of the arm (so the env's world is never touched) and joint-space interpolation."""

from __future__ import annotations

import numpy as np
import pybullet as pb
from pybullet_utils import bullet_client

from fgs_core.config import resolve_urdf
from fgs_core.types import JointTrajectory, Plan, PlanSegment

# tool0 pointing straight down, as at the UR5e's home configuration
DOWN = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


class ScriptedIK:
    """Position + orientation IK of the TCP with PyBullet (iterated to convergence)."""

    def __init__(self, env) -> None:
        self.env = env
        rc = env.robot
        self.p = bullet_client.BulletClient(connection_mode=pb.DIRECT)
        self.robot = self.p.loadURDF(resolve_urdf(rc.urdf), useFixedBase=True)
        names = {self.p.getJointInfo(self.robot, j)[1].decode(): j for j in range(self.p.getNumJoints(self.robot))}
        links = {self.p.getJointInfo(self.robot, j)[12].decode(): j for j in range(self.p.getNumJoints(self.robot))}
        self.arm = [names[n] for n in rc.arm_joints]
        self.movable = [j for j in range(self.p.getNumJoints(self.robot)) if self.p.getJointInfo(self.robot, j)[2] != pb.JOINT_FIXED]
        self.tool = links[rc.tool_frame]
        self.offset = np.asarray(rc.tcp_offset, float)

    def solve(self, tcp_pos, q_seed, R=DOWN) -> np.ndarray:
        from scipy.spatial.transform import Rotation

        tool_pos = np.asarray(tcp_pos, float) - R @ self.offset
        quat = Rotation.from_matrix(R).as_quat().tolist()
        for j, q in zip(self.arm, q_seed):
            self.p.resetJointState(self.robot, j, float(q))
        for _ in range(60):
            sol = self.p.calculateInverseKinematics(self.robot, self.tool, tool_pos.tolist(), quat, maxNumIterations=100, residualThreshold=1e-6)
            full = dict(zip(self.movable, sol))
            for j in self.arm:
                self.p.resetJointState(self.robot, j, full[j])
            st = self.p.getLinkState(self.robot, self.tool, computeForwardKinematics=True)
            if np.linalg.norm(np.asarray(st[4]) - tool_pos) < 1e-4:
                break
        return np.array([full[j] for j in self.arm])

    def close(self) -> None:
        self.p.disconnect()


def segment(name, q0, q1, gripper, speed=0.8, min_time=0.4, n=12) -> PlanSegment:
    d = float(np.abs(np.asarray(q1) - np.asarray(q0)).max())
    T = max(min_time, d / speed)
    s = np.linspace(0.0, 1.0, n)
    s = 3 * s**2 - 2 * s**3  # smooth start and stop
    pos = np.asarray(q0)[None] + s[:, None] * (np.asarray(q1) - np.asarray(q0))[None]
    return PlanSegment(name, JointTrajectory(("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"), np.linspace(0, T, n), pos), gripper)


def pick_place_plan(env, ik: ScriptedIK, grasp_tcp, place_tcp, lift=0.22, grasp_depth=0.002) -> Plan:
    """home -> above the grasp -> down (suction on) -> lift -> above the place -> down -> release -> up."""
    q = env.joint_positions()
    g = np.asarray(grasp_tcp, float)
    pl = np.asarray(place_tcp, float)
    q_pre = ik.solve([g[0], g[1], lift], q)
    q_grasp = ik.solve([g[0], g[1], g[2] - grasp_depth], q_pre)
    q_up = ik.solve([g[0], g[1], lift], q_grasp)
    q_pre_place = ik.solve([pl[0], pl[1], lift], q_up)
    q_place = ik.solve(pl, q_pre_place)
    segs = [
        segment("approach", q, q_pre, "open"),
        segment("descend", q_pre, q_grasp, "closed", speed=0.3),
        segment("lift", q_grasp, q_up, "closed", speed=0.4),
        segment("transport", q_up, q_pre_place, "closed"),
        segment("lower", q_pre_place, q_place, "closed", speed=0.3),
        segment("release", q_place, q_place, "open", min_time=0.3, n=2),
        segment("retreat", q_place, q_pre_place, "open", speed=0.4),
    ]
    return Plan(status="ok", segments=tuple(segs))


def grasp_point(env, name: str) -> np.ndarray:
    """The top of object ``name``'s collision shape above its centre (ground truth)."""
    T = env.object_pose(name)
    top = T[:3, 3].copy()
    top[2] = env._p.getAABB(env._objects[name].body)[1][2]
    return top


def place_point(env, obj: str, ref: str, drop: float = 0.02, offset_xy=(0.0, 0.0)) -> np.ndarray:
    """TCP position that holds ``obj`` (grasped at its top) ``drop`` m above ``ref``'s floor."""
    aabb = env._p.getAABB(env._objects[obj].body)
    h = aabb[1][2] - aabb[0][2]
    T = env.object_pose(ref)
    interior = env._objects[ref].geom.interior
    floor = T[2, 3] + (interior["z_floor"] if interior else env._objects[ref].geom.z_max)
    return np.array([T[0, 3] + offset_xy[0], T[1, 3] + offset_xy[1], floor + h + drop])


def run_pick_place(env, ik, seed: int, obj=None, ref=None, place=None):
    """Reset to ``seed``, pick the task object and put it at ``place`` (default: into the
    reference); returns (initial Observation, Outcome)."""
    obs = env.reset(seed)
    obj = obj or env.task.target_object
    ref = ref or env.task.reference
    target = place_point(env, obj, ref) if place is None else np.asarray(place, float)
    env.execute(pick_place_plan(env, ik, grasp_point(env, obj), target))
    return obs, env.evaluate()
