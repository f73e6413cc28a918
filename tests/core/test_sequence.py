"""fgs_core.taskplan and fgs_core.sequence: plan checks, ordering, measuring a moved object."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.interfaces import GroundingError
from fgs_core.sequence import buffer_task, measure_moved, order_goals
from fgs_core.taskplan import TaskPlan, check_plan, dependencies
from fgs_core.testing.scenes import WORKSPACE, _obj, box_points, circle_polygon, look_at_camera
from fgs_core.types import Detection, Observation, RGBDFrame, Relation, Scene, SupportSurface, TaskSpec


def _on(obj, ref, kind="on"):
    return TaskSpec(instruction=f"put {obj} {kind} {ref}", object_id=obj, reference_ids=(ref,),
                    relations=(Relation(kind=kind, subject=obj, reference=ref),))


def _square(x, y, h):
    return np.array([[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]])


def _scene(objects):
    rng = np.random.default_rng(0)
    out, off = [], 0
    for oid, center, size, sup in objects:
        pts = box_points(center, size, rng=rng)
        supports = [SupportSurface(polygon=_square(center[0], center[1], size[0] / 2), height=center[2] + size[2] / 2, kind="flat")] if sup else []
        out.append(_obj(oid, oid.split("_")[0], pts, [0.5, 0.5, 0.5], off, supports=supports))
        off += len(pts)
    return Scene(objects=out, background=None, workspace=WORKSPACE, table_height=0.0)


def test_contradictory_goals_and_cycles_are_refused():
    with pytest.raises(GroundingError, match="contradictory goals for apple"):
        check_plan(TaskPlan("x", (_on("apple", "bowl", "inside"), _on("apple", "tray"))))
    with pytest.raises(GroundingError, match=r"cycle \(a -> b -> a"):
        check_plan(TaskPlan("x", (_on("a", "b"), _on("b", "a"))))
    kept = check_plan(TaskPlan("x", (_on("a", "b"), _on("a", "b"), _on("c", "d"))))
    assert [g.object_id for g in kept.goals] == ["a", "c"] and "asked twice" in kept.notes[0]


def test_stack_is_built_bottom_up_whatever_the_stated_order():
    scene = _scene([("red_0", [0.4, 0.1, 0.025], [0.05] * 3, True), ("green_0", [0.4, -0.1, 0.025], [0.05] * 3, True),
                    ("blue_0", [0.55, 0.0, 0.025], [0.05] * 3, True)])
    goals = [_on("green_0", "red_0"), _on("red_0", "blue_0")]  # the top goal stated first
    assert dependencies(goals) == [(1, 0)]
    steps = order_goals(goals, [0, 1], scene)
    assert [s.goal for s in steps] == [1, 0] and "red_0 first" in steps[1].why


def test_a_blocker_moves_first_and_a_swap_gets_a_buffer():
    # the can stands on coaster B; the soap's goal is coaster B: the can's own goal comes first
    scene = _scene([("coasterA_0", [0.45, 0.15, 0.005], [0.11, 0.11, 0.01], True), ("coasterB_0", [0.45, -0.15, 0.005], [0.11, 0.11, 0.01], True),
                    ("can_0", [0.45, -0.15, 0.045], [0.05, 0.05, 0.07], False), ("soap_0", [0.3, 0.0, 0.015], [0.07, 0.05, 0.03], False)])
    steps = order_goals([_on("soap_0", "coasterB_0"), _on("can_0", "coasterA_0")], [0, 1], scene)
    assert [s.goal for s in steps] == [1, 0] and "stands where soap_0 must go" in steps[1].why
    # now the soap stands on coaster A as well: each blocks the other, one goes to a buffer spot
    scene = _scene([("coasterA_0", [0.45, 0.15, 0.005], [0.11, 0.11, 0.01], True), ("coasterB_0", [0.45, -0.15, 0.005], [0.11, 0.11, 0.01], True),
                    ("can_0", [0.45, -0.15, 0.045], [0.05, 0.05, 0.07], False), ("soap_0", [0.45, 0.15, 0.025], [0.07, 0.05, 0.03], False)])
    steps = order_goals([_on("soap_0", "coasterB_0"), _on("can_0", "coasterA_0")], [0, 1], scene)
    assert [s.goal for s in steps] == [None, 1, 0]
    buf = steps[0].task
    assert buf.object_id == "soap_0" and {r.kind for r in buf.relations} == {"away_from"}
    assert {"coasterA_0", "coasterB_0", "can_0"} <= set(buf.reference_ids) and "soap_0" not in buf.reference_ids


def test_a_blocker_without_a_goal_of_its_own_is_moved_to_a_buffer():
    scene = _scene([("coaster_0", [0.45, 0.0, 0.005], [0.11, 0.11, 0.01], True), ("cup_0", [0.45, 0.0, 0.045], [0.05, 0.05, 0.07], False),
                    ("soap_0", [0.3, 0.2, 0.015], [0.07, 0.05, 0.03], False), ("mug_0", [0.3, -0.2, 0.04], [0.05, 0.05, 0.08], False)])
    steps = order_goals([_on("soap_0", "coaster_0"), _on("mug_0", "soap_0")], [0, 1], scene)
    assert [(s.goal, s.task.object_id) for s in steps] == [(None, "cup_0"), (0, "soap_0"), (1, "mug_0")]


def test_buffer_task_avoids_each_reference_once():
    t = buffer_task("a", ["b", "c", "b", "a"], 0.05, "why")
    assert t.reference_ids == ("b", "c") and all(r.params["min_gap"] == 0.05 for r in t.relations)


def _frame_of(points: np.ndarray, label: str, cam) -> RGBDFrame:
    """A depth frame that sees ``points`` (z-buffered to pixels), their pixels a detection."""
    uv, z = cam.project(points)
    u, v = np.round(uv[:, 0]).astype(int), np.round(uv[:, 1]).astype(int)
    depth = np.zeros((cam.height, cam.width), np.float32)
    ok = (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height) & (z > 0)
    for uu, vv, zz in zip(u[ok], v[ok], z[ok]):
        if depth[vv, uu] == 0 or zz < depth[vv, uu]:
            depth[vv, uu] = zz
    return RGBDFrame(rgb=np.zeros((cam.height, cam.width, 3), np.uint8), depth=depth, camera=cam,
                     detections=(Detection(mask=depth > 0, label=label),))


def test_measure_moved_finds_the_residual_of_a_shifted_object():
    scene = _scene([("soap_0", [0.45, 0.0, 0.015], [0.07, 0.05, 0.03], False)])
    true_shift = np.array([0.025, -0.012, 0.0])
    dense = box_points([0.45 + true_shift[0], true_shift[1], 0.015], [0.07, 0.05, 0.03], n=20000, rng=np.random.default_rng(5))
    cams = [look_at_camera("a", [0.1, 0.3, 0.5], [0.45, 0.0, 0.0], width=320, height=240),
            look_at_camera("b", [0.8, -0.3, 0.5], [0.45, 0.0, 0.0], width=320, height=240)]
    obs = Observation(frames=tuple(_frame_of(dense, "soap", c) for c in cams), robot=None, workspace=WORKSPACE)
    m = measure_moved(scene, "soap_0", obs)
    assert m["ok"] and m["points"] > 100
    assert np.linalg.norm(np.asarray(m["residual"]) - true_shift) < 0.004
    # not seen (another label): no residual, and it says so
    assert measure_moved(scene, "soap_0", Observation(frames=(_frame_of(dense, "can", cams[0]),), robot=None, workspace=WORKSPACE))["ok"] is False
