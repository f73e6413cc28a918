"""planner=placo: conformance, waypoints, segments, timing limits and failure statuses."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.errors import ConfigError
from fgs_core.testing.suites import PlannerSuite
from fgs_core.types import Candidate, Scene, SceneObject

SEGMENTS = ["approach", "descend", "grasp", "probe", "lift", "transport", "lower", "release", "retreat"]
GRIPPER = ["open", "open", "closed", "closed", "closed", "closed", "closed", "open", "open"]


class TestPlacoConformance(PlannerSuite):
    @pytest.fixture
    def component(self, placo_planner):
        return placo_planner


def test_plan_segments_waypoints_and_limits(placo_planner, tabletop, ur5e, into_bowl, home):
    scene, task = tabletop
    cand = into_bowl
    plan = placo_planner.plan(scene, task, cand, home)
    assert plan.status == "ok", plan.diagnostics
    assert [s.name for s in plan.segments] == SEGMENTS
    assert [s.gripper for s in plan.segments] == GRIPPER
    # continuity: each segment starts where the previous ended, the first at the start state
    q_prev = np.asarray(ur5e.home)
    for seg in plan.segments:
        tr = seg.trajectory
        assert tr.joint_names == tuple(ur5e.arm_joints)
        assert np.allclose(tr.positions[0], q_prev, atol=1e-6), seg.name
        q_prev = tr.positions[-1]
        # velocity and acceleration limits (finite differences of the sampled trajectory)
        assert np.max(np.abs(tr.velocities)) <= ur5e.max_joint_velocity + 1e-6, seg.name
        if len(tr.times) > 2:
            acc = np.diff(tr.velocities, axis=0) / np.diff(tr.times)[:, None]
            assert np.max(np.abs(acc)) <= ur5e.max_joint_acceleration * 1.05 + 1e-6, seg.name
    # the grasp presses into the top of the apple from above; the place is the grasp carried by T
    apple = scene.object(task.object_id)
    top = apple.points[:, 2].max()
    g = plan.grasp_pose
    assert g[2, 2] < -0.99  # tool axis straight down
    assert top - 0.012 < g[2, 3] < top
    expected_place = cand.T @ plan.grasp_pose  # the held (pressed) grasp carried by T
    assert np.allclose(plan.place_pose[:3, :3], expected_place[:3, :3], atol=1e-9)
    assert plan.place_pose[2, 3] - expected_place[2, 3] == pytest.approx(placo_planner.place_gap)
    # FK of the waypoint solutions reaches the waypoint poses
    for name, q in plan.diagnostics["waypoint_q"].items():
        T = placo_planner.model.fk(q)
        assert np.linalg.norm(T[:3, 3] - plan.diagnostics["waypoints"][name][:3, 3]) < 1e-3, name


def test_descend_is_a_straight_line(placo_planner, tabletop, ur5e, into_bowl, home):
    scene, task = tabletop
    plan = placo_planner.plan(scene, task, into_bowl, home)
    seg = next(s for s in plan.segments if s.name == "descend")
    p = np.array([placo_planner.model.fk(q)[:3, 3] for q in seg.trajectory.positions[::5]])
    a, b = p[0], p[-1]
    d = (b - a) / np.linalg.norm(b - a)
    off = np.linalg.norm(np.cross(p - a, d), axis=1)
    assert off.max() < 2e-3
    assert abs(d[2]) > 0.99


def test_probe_goes_down_the_approach_and_back(placo_planner, tabletop, into_bowl, home):
    scene, task = tabletop
    plan = placo_planner.plan(scene, task, into_bowl, home)
    probes = [s for s in plan.segments if s.until_contact]
    assert [s.name for s in probes] == ["probe"]
    seg = probes[0]
    q = np.asarray(seg.trajectory.positions)
    assert np.allclose(q[0], q[-1], atol=1e-9)  # back where it started: the lift starts there
    tips = np.array([placo_planner.model.fk(x)[:3, 3] for x in q])
    g = plan.grasp_pose[:3, 3]
    depth = np.linalg.norm(tips - g, axis=1)
    assert depth.max() == pytest.approx(plan.diagnostics["probe_depth_m"], abs=1e-3)
    assert plan.diagnostics["probe_depth_m"] == pytest.approx(placo_planner.probe_depth)
    deepest = tips[int(np.argmax(depth))]
    assert deepest[2] < g[2] - 0.9 * placo_planner.probe_depth  # straight down, as the descent
    # slow: at most probe_velocity_scale of the joint speed limits
    assert np.abs(seg.trajectory.velocities).max() <= np.max(placo_planner.vmax) * placo_planner.probe_velocity_scale + 1e-9
    # the out and back halves are mirror images, so a turn at any sample retraces the path
    from fgs_core.app.trajectory import retrace_index

    k = len(q) // 4
    assert np.allclose(q[retrace_index(q, k)], q[k], atol=1e-9)


def test_probe_depth_zero_plans_no_probe(ur5e, tabletop, into_bowl, home):
    from fgs_planners.placo_planner import PlacoPlanner

    scene, task = tabletop
    plan = PlacoPlanner(robot=vars(ur5e).copy(), probe_depth=0.0).plan(scene, task, into_bowl, home)
    assert plan.ok and [s.name for s in plan.segments] == [n for n in SEGMENTS if n != "probe"]


def test_probe_stops_at_a_thin_objects_mid_height(placo_planner, tabletop, into_bowl, home):
    scene, task = tabletop
    apple = scene.object(task.object_id)
    flat = apple.points.copy()
    bottom = np.percentile(flat[:, 2], 5)
    flat[:, 2] = bottom + 0.15 * (flat[:, 2] - bottom)  # the apple squashed to about 1.2 cm
    obj = SceneObject(apple.id, apple.label, flat, np.zeros_like(flat), np.arange(len(flat)))
    thin = Scene([obj] + [o for o in scene.objects if o.id != apple.id], None, scene.workspace)
    plan = placo_planner.plan(thin, task, into_bowl, home)
    assert plan.ok, plan.diagnostics.get("message")
    top = float(np.percentile(flat[:, 2], 99))
    limit = 0.5 * (top - bottom) - placo_planner.press_depth
    assert plan.diagnostics.get("probe_depth_m", 0.0) <= max(limit, 0.0) + 2e-3
    assert plan.diagnostics.get("probe_depth_m", 0.0) < placo_planner.probe_depth


def test_grasp_height_robust_to_outliers(placo_planner, tabletop, ur5e, into_bowl, home):
    scene, task = tabletop
    apple = scene.object(task.object_id)
    rng = np.random.default_rng(3)
    noisy = apple.points + rng.normal(scale=0.002, size=apple.points.shape)
    # flying pixels: a few isolated points above the object's top
    outliers = np.column_stack([np.tile(apple.centroid[:2], (6, 1)) + rng.normal(scale=0.005, size=(6, 2)), np.linspace(0.1, 0.3, 6)])
    pts = np.vstack([noisy, outliers])
    obj = SceneObject(apple.id, apple.label, pts, np.zeros_like(pts), np.arange(len(pts)))
    s2 = Scene([obj] + [o for o in scene.objects if o.id != apple.id], None, scene.workspace)
    plan = placo_planner.plan(s2, task, into_bowl, home)
    assert plan.ok, plan.diagnostics
    assert abs(plan.diagnostics["grasp"]["contact"][2] - 0.08) < 0.006


def test_empty_points_and_bad_inputs_are_statuses(placo_planner, tabletop, ur5e, into_bowl, home):
    scene, task = tabletop
    apple = scene.object(task.object_id)
    empty = SceneObject(apple.id, apple.label, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, int))
    s2 = Scene([empty] + [o for o in scene.objects if o.id != apple.id], None, scene.workspace)
    plan = placo_planner.plan(s2, task, into_bowl, home)
    assert plan.status == "invalid_input" and "no reconstructed points" in plan.diagnostics["message"]
    bad_T = np.eye(4)
    bad_T[:3, :3] *= 2.0
    plan = placo_planner.plan(scene, task, Candidate(task.object_id, bad_T), home)
    assert plan.status == "invalid_input" and "rigid" in plan.diagnostics["message"]
    plan = placo_planner.plan(scene, task, Candidate("ghost", np.eye(4)), home)
    assert plan.status == "invalid_input"


def test_unreachable_is_reported_with_diagnostics(placo_planner, tabletop, ur5e, into_bowl, home):
    scene, task = tabletop
    T = np.eye(4)
    T[:3, 3] = [1.5, 0.0, 0.3]
    plan = placo_planner.plan(scene, task, Candidate(task.object_id, T), home)
    assert plan.status == "unreachable"
    assert plan.diagnostics["attempts"] and all(a["status"] in ("unreachable", "no_ik") for a in plan.diagnostics["attempts"])
    assert plan.segments == ()


def test_bad_options_raise_config_error(ur5e):
    from fgs_planners.placo_planner import PlacoPlanner

    with pytest.raises(ConfigError, match="dt"):
        PlacoPlanner(robot=vars(ur5e).copy(), dt=0.0)
    with pytest.raises(ConfigError, match="unknown option"):
        PlacoPlanner(robot=vars(ur5e).copy(), not_an_option=1)


def test_missing_tool_frame_is_a_clear_error(ur5e):
    from fgs_planners.robot_model import RobotModel

    cfg = vars(ur5e).copy()
    cfg["tool_frame"] = "no_such_link"
    with pytest.raises(ConfigError, match=r"tool_frame='no_such_link'.*links are: .*tool0"):
        RobotModel(cfg)


def test_planning_time_limit_is_a_timeout_status(ur5e, tabletop, into_bowl):
    from fgs_planners.placo_planner import PlacoPlanner

    scene, task = tabletop
    planner = PlacoPlanner(robot=vars(ur5e).copy(), max_planning_time_s=1e-9)
    plan = planner.plan(scene, task, into_bowl, None)
    assert plan.status == "timeout" and "time limit" in plan.diagnostics["message"]
