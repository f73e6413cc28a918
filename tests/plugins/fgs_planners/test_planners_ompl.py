"""planner=ompl / placo_ompl: conformance, planning around an obstacle, dense validity, bad config."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.errors import ConfigError
from fgs_core.testing import scenes
from fgs_core.testing.suites import PlannerSuite
from fgs_core.types import Scene, SceneObject

# the collision mode each executed segment is checked under (see fgs_planners.collision)
SEGMENT_MODES = {
    "approach": "free",
    "descend": "approach_object",
    "grasp": "approach_object",
    "probe": "approach_object",
    "lift": "lift_object",
    "transport": "carry",
    "lower": "lower_object",
    "release": "release_object",
    "retreat": "release_object",
}


class TestOmplConformance(PlannerSuite):
    @pytest.fixture(params=["placo_ompl_planner", "ompl_planner"])
    def component(self, request):
        return request.getfixturevalue(request.param)


@pytest.fixture(scope="module")
def walled(placo_planner):
    """The tabletop scene plus a box standing on the straight joint-space transport path of the
    unobstructed plan (found by planning once without it)."""
    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    cand = scenes.over_reference(scene, task)
    plan = placo_planner.plan(scene, task, cand, None)
    assert plan.ok
    q = plan.diagnostics["waypoint_q"]
    mid = placo_planner.model.fk(0.5 * (q["lift"] + q["pre_place"]))[:3, 3]
    pts = scenes.box_points([mid[0], mid[1], mid[2] / 2], [0.06, 0.06, mid[2]], n=900)
    wall = SceneObject("wall_0", "box", pts, np.zeros_like(pts), np.arange(len(pts)))
    return Scene(list(scene.objects) + [wall], None, scene.workspace), task, cand, q


def _check_plan(planner, scene, task, plan, resolution=0.005):
    """Densely recheck every executed segment with a fresh checker; returns the first collision."""
    from fgs_planners.collision import RobotGeometry, SceneCollisionChecker

    checker = SceneCollisionChecker(RobotGeometry(planner.model), scene, task)
    checker.set_grasp(plan.grasp_pose)
    checker.set_place(plan.place_pose)
    for seg in plan.segments:
        bad = checker.first_invalid(seg.trajectory.positions, SEGMENT_MODES[seg.name], resolution)
        if bad is not None:
            return seg.name, bad
    return None


def test_straight_line_collides_and_ompl_path_does_not(placo_planner, placo_ompl_planner, walled):
    scene, task, cand, q = walled
    from fgs_planners.collision import RobotGeometry, SceneCollisionChecker

    checker = SceneCollisionChecker(RobotGeometry(placo_planner.model), scene, task)
    checker.set_grasp(placo_planner.model.fk(q["grasp"]))
    line = np.array([q["lift"], q["pre_place"]])
    assert checker.first_invalid(line, "carry") is not None  # the straight joint path hits the box
    # the IK-only planner never returns a colliding plan as ok
    plain = placo_planner.plan(scene, task, cand, None)
    assert plain.status == "collision" or _check_plan(placo_planner, scene, task, plain) is None
    plan = placo_ompl_planner.plan(scene, task, cand, None)
    assert plan.ok, plan.diagnostics.get("message")
    assert plan.diagnostics["transport"]["method"] == "RRTConnect"
    assert _check_plan(placo_ompl_planner, scene, task, plan) is None
    transport = next(s for s in plan.segments if s.name == "transport").trajectory
    assert len(transport.times) > 2 and np.max(np.abs(transport.velocities)) <= placo_ompl_planner.vmax + 1e-9


def test_ompl_always_plans_and_stays_valid(ompl_planner, tabletop, into_bowl):
    scene, task = tabletop
    plan = ompl_planner.plan(scene, task, into_bowl, None)
    assert plan.ok, plan.diagnostics.get("message")
    assert plan.diagnostics["approach"]["method"] == "RRTConnect"
    assert _check_plan(ompl_planner, scene, task, plan) is None


def test_placo_ompl_keeps_free_straight_lines(placo_ompl_planner, tabletop, into_bowl):
    scene, task = tabletop
    plan = placo_ompl_planner.plan(scene, task, into_bowl, None)
    assert plan.ok
    assert plan.diagnostics["approach"]["method"] == "joint_line"
    assert plan.diagnostics["planning_time_s"] < 2.0


def test_start_in_collision_is_a_status_and_self_filter(placo_ompl_planner, tabletop, into_bowl, ur5e):
    from fgs_planners.ompl_planner import PlacoOmplPlanner

    scene, task = tabletop
    home_tcp = placo_ompl_planner.model.fk(ur5e.home)[:3, 3]
    pts = scenes.sphere_points(home_tcp + [0, 0, 0.03], 0.03)  # points right on the tool at the start
    blob = SceneObject("blob_0", "ball", pts, np.zeros_like(pts), np.arange(len(pts)))
    s2 = Scene(list(scene.objects) + [blob], None, scene.workspace)
    # without the self-filter the start configuration collides: a status, not an exception
    raw = PlacoOmplPlanner(robot=vars(ur5e).copy(), self_filter=-1.0)
    plan = raw.plan(s2, task, into_bowl, None)
    assert plan.status == "start_in_collision"
    assert "collision_pair" in plan.diagnostics
    # by default, scene points on the arm at its start configuration are the arm itself
    plan = placo_ompl_planner.plan(s2, task, into_bowl, None)
    assert plan.ok, plan.diagnostics.get("message")
    assert plan.diagnostics["self_filtered_boxes"].get("blob_0", 0) > 0


def test_tiny_time_limit_gives_timeout_status(ur5e, walled):
    from fgs_planners.ompl_planner import PlacoOmplPlanner

    scene, task, cand, _ = walled
    planner = PlacoOmplPlanner(robot=vars(ur5e).copy(), time_limit_s=1e-6, max_grasps=1)
    plan = planner.plan(scene, task, cand, None)
    assert plan.status in ("timeout", "ok")  # a planner may get lucky, but never raises
    if plan.ok:
        assert _check_plan(planner, scene, task, plan) is None


@pytest.mark.parametrize(
    "options, match",
    [
        ({"time_limit_s": 0.0}, "time_limit_s"),
        ({"ompl_planner": "NoSuchPlanner"}, "RRTConnect"),
        ({"check_collisions": False}, "check_collisions"),
    ],
)
def test_bad_config_is_a_clear_error(ur5e, options, match):
    from fgs_planners.ompl_planner import OmplPlanner

    with pytest.raises(ConfigError, match=match):
        OmplPlanner(robot=vars(ur5e).copy(), **options)
