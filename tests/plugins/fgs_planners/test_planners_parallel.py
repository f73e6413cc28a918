"""Parallel-jaw grasps (robot.gripper=parallel): across the narrow axis, within the opening."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fgs_core.testing import scenes
from fgs_core.types import Candidate, Relation, Scene, SceneObject, TaskSpec
from fgs_planners.grasps import parallel_grasps


def _bar_scene(yaw: float = 0.4):
    """A 7 x 3 x 3 cm bar turned by ``yaw`` at (0.5, 0.1) and the tabletop's bowl."""
    pts = scenes.box_points([0.0, 0.0, 0.015], [0.07, 0.03, 0.03], n=800)
    c, s = np.cos(yaw), np.sin(yaw)
    pts = pts @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + [0.5, 0.1, 0.0]
    bar = SceneObject("bar_0", "bar", pts, np.zeros_like(pts), np.arange(len(pts)))
    base = scenes.make_tabletop_scene(distractor=False)
    scene = Scene([bar, base.object("bowl_0")], None, base.workspace)
    task = TaskSpec("put the bar in the bowl", "bar_0", ("bowl_0",), (Relation("inside", "bar_0", "bowl_0"),))
    return scene, task, pts


def test_jaws_close_across_the_narrow_axis():
    _, _, pts = _bar_scene(yaw=0.4)
    grasps = parallel_grasps(pts, None, yaw=0.0, max_opening=0.08)
    g = grasps[0]
    closing = g.T_world_tcp[:3, 1]
    narrow = np.array([-np.sin(0.4), np.cos(0.4), 0.0])
    assert abs(closing @ narrow) > 0.99 and g.T_world_tcp[2, 2] < -0.999
    assert g.info["opening"] == pytest.approx(0.03 + 0.02, abs=0.006)
    assert 0.005 < g.T_world_tcp[2, 3] < 0.025  # between the jaws, below the top
    # the long axis does not fit a 6 cm opening, the narrow one does; nothing fits 2 cm
    kinds = {x.kind for x in parallel_grasps(pts, None, max_opening=0.06)}
    assert kinds and all(k.startswith("parallel_narrow") for k in kinds)
    assert parallel_grasps(pts, None, max_opening=0.02) == []


def test_panda_parallel_plan_and_too_wide_object(panda):
    pytest.importorskip("pybullet_data")
    from fgs_planners.ompl_planner import PlacoOmplPlanner

    cfg = dataclasses.asdict(panda)
    cfg["gripper"] = "parallel"
    cfg["tcp_offset"] = [0.0, 0.0, 0.105]  # the grasp target between the fingertips
    planner = PlacoOmplPlanner(robot=cfg, max_opening=0.08)
    scene, task, pts = _bar_scene()
    T = np.eye(4)
    T[:2, 3] = scene.object("bowl_0").centroid[:2] - pts.mean(axis=0)[:2]
    T[2, 3] = 0.015
    plan = planner.plan(scene, task, Candidate("bar_0", T), None)
    assert plan.ok, plan.diagnostics.get("message")
    assert plan.diagnostics["grasp"]["gripper"] == "parallel" and plan.diagnostics["grasp"]["opening_m"] < 0.08
    # no press for jaws: the grasp pose is the contact pose
    assert np.allclose(plan.grasp_pose, plan.diagnostics["grasp"]["T_world_tcp_contact"])
    # the apple (8 cm) does not fit the 8 cm opening with clearance: no grasp, as a status
    tab = scenes.make_tabletop_scene()
    apple_task = scenes.apple_in_bowl_task(tab)
    plan = planner.plan(tab, apple_task, Candidate("apple_0", np.eye(4)), None)
    assert plan.status == "no_grasp" and "opening" in plan.diagnostics["message"]
