"""env=sim with several goals (fgs_sim.goals): task files with goals, start_on, the judgement."""

from __future__ import annotations

import os

import numpy as np
import pytest
import yaml

from fgs_core.app.sequence import JudgesGoals, ReobservesSteps
from fgs_core.errors import ConfigError

TASKS = os.path.join(os.path.dirname(__file__), "..", "..", "..", "conf", "task")


def _task(name: str) -> dict:
    with open(os.path.join(TASKS, name + ".yaml")) as f:
        return yaml.safe_load(f)


@pytest.mark.parametrize("name", ["multi_two_places", "multi_fruit_to_bowl", "multi_block_stack", "multi_swap_coasters",
                                  "multi_clear_to_bin", "multi_order_infeasible"])
def test_the_multi_goal_tasks_load(name):
    from fgs_sim.task import load_task_file

    t = load_task_file(os.path.join(TASKS, name + ".yaml"))
    assert len(t.goals) >= 2 and t.target_object == t.goals[0]["object"]


def test_a_bad_goal_is_named_by_its_index():
    from fgs_sim.task import parse_task

    d = _task("multi_two_places")
    d["goals"][1] = {**d["goals"][1], "reference": "plate"}
    with pytest.raises(ConfigError, match=r"field 'goals\[1\]\.reference'"):
        parse_task(d)
    d = _task("multi_two_places")
    d["goals"].append({"object": "apple", "relation": "on", "reference": "tray"})
    with pytest.raises(ConfigError, match="apple has more than one goal"):
        parse_task(d)
    d = _task("multi_swap_coasters")
    d["start_on"] = {"soap": "saucer"}
    with pytest.raises(ConfigError, match="start_on"):
        parse_task(d)


def test_single_goal_tasks_have_no_goals():
    from fgs_sim.task import load_task_file

    t = load_task_file(os.path.join(TASKS, "apple_to_bowl.yaml"))
    assert t.goals == () and dict(t.start_on) == {}


def test_start_on_and_judging_every_goal():
    from fgs_sim.env import SimEnv

    env = SimEnv(task=_task("multi_swap_coasters"), depth_noise=False, detection_noise=False)
    try:
        assert isinstance(env, ReobservesSteps) and isinstance(env, JudgesGoals)
        env.reset(0)
        gt = env.ground_truth()
        for top, below in (("soap", "red_coaster"), ("can", "blue_coaster")):
            assert np.hypot(*(np.subtract(gt[top]["position"], gt[below]["position"])[:2])) < 0.01
            assert gt[top]["position"][2] > gt[below]["position"][2] + 0.01  # resting on it, not in it
        out = env.evaluate_goals()  # nothing moved: the soap is on the red coaster, its goal the blue one
        assert not out.success and out.details["goals_met"] == 0 and out.details["goals_total"] == 2
        # put each where the other was: both goals hold
        p = env._p
        for top, below in (("soap", "blue_coaster"), ("can", "red_coaster")):
            pos = env.ground_truth()[below]["position"]
            body = env._objects[top].body
            _, q = p.getBasePositionAndOrientation(body)
            p.resetBasePositionAndOrientation(body, [pos[0], pos[1], 0.01 - env._objects[top].geom.z_min + 0.002], q)
        out = env.evaluate_goals()
        assert out.success and out.details["goals_met"] == 2, out.details["goals"]
        assert set(env.true_positions()) == {"soap", "can", "red coaster", "blue coaster"}
    finally:
        env.close()


def test_no_goal_holds_for_an_object_on_the_floor():
    """An object below the table top (it fell off a finite table) meets no relation to the
    table's objects, whatever its x, y: "away from the box" was met by cutters on the floor."""
    from fgs_sim.env import SimEnv
    from fgs_sim.judge import off_the_table

    T = np.eye(4)
    T[2, 3] = -0.3
    assert off_the_table(T) and not off_the_table(np.eye(4))
    env = SimEnv(task=_task("multi_swap_coasters"), depth_noise=False, detection_noise=False)
    try:
        env.reset(0)
        p = env._p
        body = env._objects["soap"].body
        pos = env.ground_truth()["blue_coaster"]["position"]
        _, q = p.getBasePositionAndOrientation(body)
        p.resetBasePositionAndOrientation(body, [pos[0], pos[1], 0.01 - env._objects["soap"].geom.z_min + 0.002], q)
        goal = next(g for g in env.task.goals if g["object"] == "soap")
        assert env._goal_holds(goal)
        p.resetBasePositionAndOrientation(body, [pos[0], pos[1], -0.5], q)  # the same x, y, on the floor
        assert not env._goal_holds(goal)
    finally:
        env.close()


def test_a_block_on_a_turned_over_block_is_on_it():
    """A cube that fell onto a side offers its top region on the face now up: the green block
    resting on the red block that tumbled 90 degrees is on it (it was judged against the red
    block's old top, now a side)."""
    from scipy.spatial.transform import Rotation

    from fgs_sim.env import SimEnv
    from fgs_sim.judge import face_up_frame

    for ax, ang in (("x", 90), ("y", -90), ("x", 180), ("z", 30)):
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler(ax, ang, degrees=True).as_matrix()
        F = face_up_frame(T)
        assert np.allclose(F[:3, 2], [0, 0, 1], atol=1e-9) and np.isclose(np.linalg.det(F[:3, :3]), 1.0)
        P = T[:3, :3].T @ F[:3, :3]  # the turn in the body's frame: quarter turns only
        assert np.allclose(P, np.round(P), atol=1e-9) and np.allclose(F[:3, 3], T[:3, 3])
    env = SimEnv(task=_task("multi_block_stack"), depth_noise=False, detection_noise=False)
    try:
        env.reset(0)
        p = env._p
        goal = next(g for g in env.task.goals if g["object"] == "green")
        red, green = env._objects["red"].body, env._objects["green"].body
        (x, y, _), _ = p.getBasePositionAndOrientation(red)
        q_turned = Rotation.from_euler("x", 90, degrees=True).as_quat()  # x, y, z, w
        p.resetBasePositionAndOrientation(red, [x, y, 0.025], q_turned.tolist())
        p.resetBasePositionAndOrientation(green, [x + 0.004, y - 0.003, 0.075], [0, 0, 0, 1])
        assert env._goal_holds(goal)
        p.resetBasePositionAndOrientation(green, [x + 0.06, y, 0.025], [0, 0, 0, 1])  # beside it on the table
        assert not env._goal_holds(goal)
    finally:
        env.close()


def test_reobserve_from_home_drives_the_arm_home_through_the_motors_before_observing():
    from fgs_sim.env import SimEnv

    env = SimEnv(task=_task("multi_two_places"), depth_noise=False, detection_noise=False, reobserve_from_home=True)
    try:
        env.reset(0)
        home = np.asarray(env._home, float)
        away = home + np.array([0.3, -0.2, 0.2, 0.0, 0.1, 0.0])[: len(home)]
        env._set_arm(away)  # where a step's retreat might leave it
        obs = env.observe_after_step()
        assert np.abs(env.joint_positions() - home).max() < 0.02
        assert np.abs(np.asarray(obs.robot.positions) - home).max() < 0.02
        homed = [e for e in env._events if e.get("event") == "homed"]
        assert len(homed) == 1 and homed[0]["seconds"] >= 0.5
    finally:
        env.close()
