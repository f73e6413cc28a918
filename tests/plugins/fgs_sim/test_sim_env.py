"""The simulated world: conformance, seeding, suction, execution and the success test."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from sim_scripted import grasp_point, pick_place_plan, place_point, run_pick_place, segment

from fgs_core.testing import EnvSuite
from fgs_core.types import Candidate, JointTrajectory, Plan, PlanSegment

pytestmark = pytest.mark.sim


class TestSimEnvConformance(EnvSuite):
    @pytest.fixture
    def component(self, apple_env):
        return apple_env


def _frames_equal(a, b) -> bool:
    for fa, fb in zip(a.frames, b.frames, strict=True):
        if not (np.array_equal(fa.rgb, fb.rgb) and np.array_equal(fa.depth, fb.depth)):
            return False
        if [d.label for d in fa.detections] != [d.label for d in fb.detections]:
            return False
        if not all(np.array_equal(x.mask, y.mask) for x, y in zip(fa.detections, fb.detections)):
            return False
    return True


def test_same_seed_same_trial_and_result(apple_env, ik):
    obs_a, out_a = run_pick_place(apple_env, ik, 4)
    other = apple_env.reset(5)  # another trial in between must not leak into the replay
    obs_b, out_b = run_pick_place(apple_env, ik, 4)
    assert _frames_equal(obs_a, obs_b)
    assert not _frames_equal(obs_a, other)
    assert out_a.success == out_b.success
    np.testing.assert_array_equal(out_a.final_position, out_b.final_position)
    assert out_a.details["initial_poses"] == out_b.details["initial_poses"]
    assert out_a.details["seed"] == 4


def test_seeds_vary_the_initial_scene(apple_env):
    starts = []
    for seed in range(4):
        apple_env.reset(seed)
        starts.append(np.round(apple_env.object_pose("apple")[:2, 3], 4))
    assert len({tuple(s) for s in starts}) == 4
    for s in starts:  # inside the task's placement ranges
        assert 0.35 <= s[0] <= 0.62 and -0.25 <= s[1] <= 0.25


def test_instruction_is_seeded_from_templates(apple_env):
    texts = {apple_env.instruction(s) for s in range(12)}
    assert len(texts) > 1
    assert all("apple" in t and "bowl" in t for t in texts)
    assert apple_env.instruction(3) == apple_env.instruction(3)


def test_scripted_pick_and_place_succeeds(apple_env, ik):
    apple_env.reset(1)
    plan = pick_place_plan(apple_env, ik, grasp_point(apple_env, "apple"), place_point(apple_env, "apple", "bowl"))
    after = apple_env.execute(plan)
    assert len(after.frames) == 3 and after.timestamp > 5.0  # seconds of simulated motion
    np.testing.assert_allclose(after.robot.positions, apple_env.joint_positions())
    out = apple_env.evaluate()
    assert out.success, out.details
    assert out.failure_reason is None
    assert out.details["in_region"] and out.details["stable"]
    assert "apple" in out.details["attached_objects"]
    events = [e["event"] for e in out.details["events"]]
    assert events.index("attached") < events.index("released")
    assert out.target_error_cm < 5.0
    bowl = np.asarray(out.details["final_poses"]["bowl"]["position"])
    assert np.hypot(*(out.final_position[:2] - bowl[:2])) < 0.07


def test_drop_outside_fails_with_outside_target(apple_env, ik):
    apple_env.reset(2)
    apple = apple_env.object_pose("apple")[:3, 3]
    bowl = apple_env.object_pose("bowl")[:3, 3]
    # a free spot on the table, away from every object
    spot = None
    for x in np.linspace(0.3, 0.7, 9):
        for y in np.linspace(-0.3, 0.3, 13):
            d = [np.hypot(x - p[0, 3], y - p[1, 3]) for p in (apple_env.object_pose(n) for n in apple_env.object_names)]
            if min(d) > 0.14:
                spot = (x, y)
                break
        if spot:
            break
    assert spot is not None
    place = np.array([spot[0], spot[1], grasp_point(apple_env, "apple")[2] + 0.02])
    plan = pick_place_plan(apple_env, ik, grasp_point(apple_env, "apple"), place)
    apple_env.execute(plan)
    T = np.eye(4)
    T[:2, 3] = np.array(spot) - apple[:2]
    out = apple_env.evaluate(Candidate("apple", T))
    assert not out.success
    assert out.failure_reason == "outside_target"
    assert out.target_error_cm > 10.0
    assert np.hypot(*(out.final_position[:2] - bowl[:2])) > 0.1
    # forecast error: the candidate predicted the spot; the apple came to rest near it
    assert out.forecast_error_cm is not None and out.forecast_error_cm < 3.0


def _descend_plan(env, ik, stop_above: float, gripper_down: str) -> Plan:
    q0 = env.joint_positions()
    g = grasp_point(env, "apple")
    q_pre = ik.solve([g[0], g[1], 0.2], q0)
    q_low = ik.solve([g[0], g[1], g[2] + stop_above], q_pre)
    return Plan(
        status="ok",
        segments=(
            segment("approach", q0, q_pre, "open"),
            segment("descend", q_pre, q_low, gripper_down, speed=0.3),
            segment("lift", q_low, q_pre, gripper_down, speed=0.4),
        ),
    )


def test_suction_attaches_only_on_contact(apple_env, ik):
    # closed, but stopping 2 cm above the apple: no contact, no attachment
    apple_env.reset(0)
    start = apple_env.object_pose("apple")[:3, 3]
    apple_env.execute(_descend_plan(apple_env, ik, 0.02, "closed"))
    T = np.eye(4)
    T[0, 3] = 0.1
    out = apple_env.evaluate(Candidate("apple", T))
    assert out.details["attached_objects"] == []
    assert out.failure_reason == "grasp_failed"
    assert out.forecast_error_cm is None  # never picked, so never placed: no position error
    assert np.linalg.norm(apple_env.object_pose("apple")[:3, 3] - start) < 0.005
    # touching, but open: no attachment either
    apple_env.reset(0)
    apple_env.execute(_descend_plan(apple_env, ik, -0.002, "open"))
    assert apple_env.evaluate().details["attached_objects"] == []
    # touching and closed: attached, and the lift carries the apple up
    apple_env.reset(0)
    apple_env.execute(_descend_plan(apple_env, ik, -0.002, "closed"))
    assert apple_env._attached == "apple"
    assert apple_env.object_pose("apple")[2, 3] > start[2] + 0.08


def _probe_plan(env, ik, stop_above: float, probe: float) -> Plan:
    """Descend to ``stop_above`` m over the apple's top with the suction on, then a guarded
    probe ``probe`` m further down and back, then lift."""
    q0 = env.joint_positions()
    g = grasp_point(env, "apple")
    q_pre = ik.solve([g[0], g[1], 0.2], q0)
    q_low = ik.solve([g[0], g[1], g[2] + stop_above], q_pre)
    q_deep = ik.solve([g[0], g[1], g[2] + stop_above - probe], q_low)
    out = segment("probe", q_low, q_deep, "closed", speed=0.05, n=40).trajectory
    t, q = np.asarray(out.times), np.asarray(out.positions)
    back = JointTrajectory(out.joint_names, np.concatenate([t, t[-1] + (t[-1] - t[::-1])[1:]]), np.concatenate([q, q[::-1][1:]]))
    return Plan(
        status="ok",
        segments=(
            segment("approach", q0, q_pre, "open"),
            segment("descend", q_pre, q_low, "closed", speed=0.3),
            PlanSegment("probe", back, "closed", until_contact=True),
            segment("lift", q_low, q_pre, "closed", speed=0.4),
        ),
    )


def test_guarded_probe_finds_the_surface_and_turns_back(apple_env, ik):
    # the descent stops 1 cm above the apple (a grasp planned from a surface seen too high):
    # the probe goes on down, the cup seals, the probe turns back and the lift carries the apple
    apple_env.reset(0)
    start = apple_env.object_pose("apple")[:3, 3]
    apple_env.execute(_probe_plan(apple_env, ik, 0.01, 0.03))
    events = apple_env.evaluate().details["events"]
    contact = [e for e in events if e["event"] == "probe_contact"]
    assert len(contact) == 1 and 0.003 < contact[0]["depth_m"] < 0.012, events  # sealed about 1 cm down, not 3
    assert apple_env._attached == "apple"
    assert apple_env.object_pose("apple")[2, 3] > start[2] + 0.08
    # sealed already when the probe starts: it is skipped
    apple_env.reset(0)
    apple_env.execute(_probe_plan(apple_env, ik, -0.002, 0.03))
    events = apple_env.evaluate().details["events"]
    assert [e["event"] for e in events if "probe" in e["event"]] == ["probe_skipped"]
    assert apple_env._attached == "apple"


def test_arm_hitting_the_table_is_a_collision(apple_env, ik):
    apple_env.reset(0)
    q0 = apple_env.joint_positions()
    # a free spot away from the objects, pushed 3 cm into the table
    xy = None
    for x, y in [(0.3, -0.3), (0.3, 0.3), (0.7, -0.3), (0.7, 0.3), (0.25, 0.0)]:
        if min(np.hypot(x - apple_env.object_pose(n)[0, 3], y - apple_env.object_pose(n)[1, 3]) for n in apple_env.object_names) > 0.12:
            xy = (x, y)
            break
    q_pre = ik.solve([xy[0], xy[1], 0.15], q0)
    q_in = ik.solve([xy[0], xy[1], -0.03], q_pre)
    plan = Plan(status="ok", segments=(segment("approach", q0, q_pre, "open"), segment("into_table", q_pre, q_in, "open", speed=0.3)))
    apple_env.execute(plan)
    out = apple_env.evaluate()
    assert out.failure_reason == "collision_during_motion"
    assert out.details["collisions"] and out.details["collisions"][0]["other"] == "table"
    assert out.details["aborted"]


def test_refuses_bad_plans_without_moving(apple_env, ik):
    from fgs_sim.env import ExecutionRefused

    apple_env.reset(0)
    q0 = apple_env.joint_positions()
    with pytest.raises(ExecutionRefused, match="status 'no_ik'"):
        apple_env.execute(Plan(status="no_ik"))
    far = q0 + np.array([1.0, 0, 0, 0, 0, 0])
    with pytest.raises(ExecutionRefused, match="rad/s"):  # a 1 rad jump in 0.1 s
        apple_env.execute(Plan("ok", (PlanSegment("fast", JointTrajectory(("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"), np.array([0.0, 0.1]), np.stack([q0, far]))),)))
    with pytest.raises(ExecutionRefused, match="starts"):
        apple_env.execute(Plan("ok", (segment("elsewhere", far, far, "open"),)))
    with pytest.raises(ExecutionRefused, match="arm_joints"):
        apple_env.execute(Plan("ok", (PlanSegment("x", JointTrajectory(("a", "b"), np.array([0.0, 1.0]), np.zeros((2, 2)))),)))
    np.testing.assert_allclose(apple_env.joint_positions(), q0, atol=1e-9)


def test_check_candidate_is_ground_truth_and_restores_the_world(apple_env):
    obs0 = apple_env.reset(3)
    before = apple_env.ground_truth()
    apple = apple_env.object_pose("apple")[:3, 3]
    bowl = apple_env.object_pose("bowl")[:3, 3]
    T_in = np.eye(4)
    T_in[:3, 3] = bowl - apple + [0.0, 0.0, 0.02]
    good = apple_env.check_candidate(Candidate("apple", T_in))
    assert good["success"] and good["in_region"]
    stay = apple_env.check_candidate(Candidate("apple", np.eye(4)))
    assert not stay["success"] and stay["failure_reason"] == "outside_target"
    assert apple_env.ground_truth() == before
    # the trial continues exactly as if nothing had happened
    obs1 = apple_env._observe()
    assert all(np.array_equal(a.rgb, b.rgb) for a, b in zip(obs0.frames, obs1.frames))


def test_concave_bowl_keeps_a_dropped_apple(apple_env):
    apple_env.reset(6)
    apple = apple_env.object_pose("apple")[:3, 3]
    bowl = apple_env.object_pose("bowl")[:3, 3]
    for dx, dy in [(0.0, 0.0), (0.03, 0.0), (0.0, -0.03)]:  # dropped 6 cm above, off-centre too
        T = np.eye(4)
        T[:3, 3] = bowl - apple + [dx, dy, 0.06]
        res = apple_env.check_candidate(Candidate("apple", T))
        assert res["in_region"] and res["stable"], res
        # resting on the floor of the bowl, below its rim: really inside, not on a lid
        assert res["final_position"][2] < bowl[2] + 0.03
    # the same drop 12 cm beside the bowl stays outside
    T = np.eye(4)
    T[:3, 3] = bowl - apple + [0.0, 0.12, 0.03]
    assert not apple_env.check_candidate(Candidate("apple", T))["in_region"]


@pytest.mark.parametrize("task_name", ["cutter_to_box", "sponge_to_tray"])
def test_other_tasks_scripted_success(task_dicts, robot_dict, task_name):
    from sim_scripted import ScriptedIK

    from fgs_sim.env import SimEnv

    with SimEnv(task=copy.deepcopy(task_dicts[task_name]), robot=robot_dict) as env:
        ik = ScriptedIK(env)
        try:
            obs, out = run_pick_place(env, ik, 0)
        finally:
            ik.close()
        assert out.success, (out.failure_reason, out.details["notes"], out.details["events"])
        labels = {d.label for f in obs.frames for d in f.detections}
        assert env.task.object(env.task.target_object).label in labels


def test_eval_image_is_separate_and_changes(apple_env, ik):
    apple_env.reset(1)
    before = apple_env.eval_image()
    cams = apple_env.cameras
    assert before.shape == (apple_env.eval_camera.height, apple_env.eval_camera.width, 3) and before.dtype == np.uint8
    assert all(not np.allclose(c.T_world_cam, apple_env.eval_camera.T_world_cam) for c in cams)
    _, out = run_pick_place(apple_env, ik, 1)
    after = apple_env.eval_image()
    assert np.abs(after.astype(int) - before.astype(int)).mean() > 0.5


def test_registered_and_built_by_hydra(task_dicts, robot_dict):
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from fgs_core.registry import build_plugin_system
    from fgs_sim.config import SimEnvConfig
    from fgs_sim.env import SimEnv

    system = build_plugin_system(extra_modules=["fgs_sim.plugin"], autoload=False)
    assert system.registry.get("env", "sim").config_class is SimEnvConfig
    cfg = OmegaConf.merge(OmegaConf.structured(SimEnvConfig), OmegaConf.from_dotlist(["num_cameras=2", "detection_noise_model.miss_prob=0.5"]))
    env = instantiate(cfg, _convert_="all", task=copy.deepcopy(task_dicts["sponge_to_tray"]), robot=robot_dict)
    try:
        assert isinstance(env, SimEnv)
        assert env.cfg.detection_noise_model.miss_prob == 0.5
        obs = env.reset(0)
        assert len(obs.frames) == 2
    finally:
        env.close()
    env = instantiate(OmegaConf.merge(OmegaConf.structured(SimEnvConfig), OmegaConf.from_dotlist(["num_cameras=4"])), _convert_="all", task=copy.deepcopy(task_dicts["sponge_to_tray"]), robot=robot_dict)
    try:
        obs = env.reset(0)
        assert len(obs.frames) == 4 and len({f.camera.name for f in obs.frames}) == 4
        assert env.instruction(0).split()[-1] == "tray"
    finally:
        env.close()


def test_other_robot_by_config(apple_task, panda_dict):
    from fgs_sim.env import SimEnv

    panda = panda_dict
    with SimEnv(task=apple_task, robot=panda) as env:
        obs = env.reset(0)
        assert obs.robot.joint_names == tuple(panda["arm_joints"])
        np.testing.assert_allclose(obs.robot.positions, panda["home"], atol=1e-3)
        # the cup's tip hangs above the table, pointing down
        T = env.tcp_pose()
        assert 0.1 < T[2, 3] < 0.8 and T[2, 2] < -0.9


def test_weak_suction_slips_in_transport(apple_task, robot_dict):
    from sim_scripted import ScriptedIK

    from fgs_sim.env import SimEnv

    # a cup that holds at most 1 N cannot carry a 0.18 kg apple (1.8 N)
    with SimEnv(task=apple_task, robot=robot_dict, suction_max_force_n=1.0) as env:
        ik = ScriptedIK(env)
        try:
            _, out = run_pick_place(env, ik, 1)
        finally:
            ik.close()
    events = [e["event"] for e in out.details["events"]]
    assert "attached" in events and "slipped" in events
    assert not out.success and out.failure_reason == "grasp_slipped"


def test_motion_in_the_window_is_unstable(apple_task, robot_dict):
    from fgs_sim.env import SimEnv

    # no free settling before the window: an apple still falling into the bowl is not resting
    with SimEnv(task=apple_task, robot=robot_dict, release_settle_s=0.0, settle_time_s=0.5) as env:
        env.reset(0)
        apple = env.object_pose("apple")[:3, 3]
        bowl = env.object_pose("bowl")[:3, 3]
        T = np.eye(4)
        T[:3, 3] = bowl - apple + [0.0, 0.0, 0.1]
        res = env.check_candidate(Candidate("apple", T))
    assert res["in_region"] and not res["stable"] and res["failure_reason"] == "unstable_placement"
    assert res["displacement_m"] > 0.05


def test_sponge_on_tray_relation(task_dicts, robot_dict):
    from fgs_sim.env import SimEnv

    with SimEnv(task=copy.deepcopy(task_dicts["sponge_to_tray"]), robot=robot_dict) as env:
        env.reset(0)
        sponge = env.object_pose("sponge")[:3, 3]
        tray = env.object_pose("tray")[:3, 3]
        T = np.eye(4)
        T[:3, 3] = tray - sponge + [0.02, -0.01, 0.03]
        on = env.check_candidate(Candidate("sponge", T))
        assert on["success"], on
        T[:3, 3] = tray - sponge + [0.0, 0.16, 0.03]  # beside the tray
        off = env.check_candidate(Candidate("sponge", T))
        assert not off["success"] and off["failure_reason"] == "outside_target"


def test_suction_needs_a_square_contact(apple_env, ik):
    # pressing down on the apple's flank (normal about 70 degrees from the cup's axis) does not seal
    apple_env.reset(0)
    q0 = apple_env.joint_positions()
    c = apple_env.object_pose("apple")[:3, 3]
    r = 0.04
    side = c + np.array([0.0, r * np.sin(np.radians(72)), r * np.cos(np.radians(72))])
    q_pre = ik.solve([side[0], side[1], 0.2], q0)
    q_touch = ik.solve(side, q_pre)
    apple_env.execute(Plan("ok", (segment("approach", q0, q_pre, "open"), segment("touch", q_pre, q_touch, "closed", speed=0.3), segment("up", q_touch, q_pre, "closed"))))
    out = apple_env.evaluate()
    assert "apple" not in out.details["attached_objects"]
    # the same press on the top seals (see test_suction_attaches_only_on_contact)


def test_outcome_is_json_ready(apple_env, ik):
    import json

    from fgs_core.types import to_jsonable

    _, out = run_pick_place(apple_env, ik, 2)
    text = json.dumps(to_jsonable(dict(out.details)))
    back = json.loads(text)
    assert back["seed"] == 2 and back["object"] == "apple" and "initial_poses" in back and "region" in back
    assert set(back["initial_poses"]) == set(apple_env.object_names)


@pytest.mark.sim
@pytest.mark.parametrize("success, other_beside, tilt_deg, expect, note", [
    ({}, True, 0.0, True, None),
    ({"exclusive": True}, True, 0.0, False, "lemon also ended meeting the goal"),
    ({"exclusive": True}, False, 0.0, True, None),
    ({"max_tilt_deg": 10}, False, 40.0, False, "tilted"),
])
def test_the_goal_test_judges_only_this_object_and_upright_when_asked(task_dicts, robot_dict, success, other_beside, tilt_deg, expect, note):
    """A next_to goal, objects put by hand where the test needs them (the judge only; no arm moves)."""
    from scipy.spatial.transform import Rotation

    from fgs_sim.env import SimEnv

    task = copy.deepcopy(task_dicts["apple_to_bowl"])
    task["target"] = {"object": "apple", "relation": "next_to", "reference": "bowl"}
    task["success"] = {**(task.get("success") or {}), **success}
    env = SimEnv(task=task, robot=robot_dict)
    try:
        env.reset(0)
        p, bowl = env._p, env.object_pose("bowl")[:3, 3]
        for name in ("cup", "lemon"):  # out of the way
            p.resetBasePositionAndOrientation(env._objects[name].body, [0.3, -0.4 if name == "cup" else 0.4, 0.05], [0, 0, 0, 1])
        q = Rotation.from_euler("x", tilt_deg, degrees=True).as_quat()
        p.resetBasePositionAndOrientation(env._objects["apple"].body, [bowl[0], bowl[1] + 0.13, 0.045], q)
        if other_beside:
            p.resetBasePositionAndOrientation(env._objects["lemon"].body, [bowl[0], bowl[1] - 0.12, 0.03], [0, 0, 0, 1])
        m = env._settle_and_measure("apple")
        if tilt_deg:  # the tilt test reads the settled pose: check it is still tilted
            z = env.object_pose("apple")[:3, 2]
            assert np.degrees(np.arccos(z[2])) > 10
        assert m["in_region"] == expect, m
        assert (note is None and not m["notes"]) or any(note in n for n in m["notes"]), m["notes"]
    finally:
        env.close()
