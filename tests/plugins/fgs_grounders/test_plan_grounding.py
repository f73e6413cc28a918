"""grounder=rule, instructions with several goals: TaskPlan (fgs_grounders.plan)."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.errors import GroundingError
from fgs_core.taskplan import PlansGoals, TaskPlan
from fgs_core.testing.scenes import WORKSPACE, _obj, bowl_points, box_points, circle_polygon, make_tabletop_scene, sphere_points
from fgs_core.types import Scene, SupportSurface


def _pad(x, y):
    return [SupportSurface(polygon=circle_polygon([x, y], 0.05), height=0.01, kind="flat")]


@pytest.fixture(scope="module")
def kitchen():
    """apple, lemon, sponge, bowl (container), tray (flat), three blocks, a bin."""
    rng = np.random.default_rng(0)
    parts = [
        ("apple_0", "apple", sphere_points([0.45, 0.2, 0.04], 0.04, rng=rng), [0.8, 0.1, 0.1], ()),
        ("lemon_0", "lemon", sphere_points([0.35, 0.25, 0.03], 0.03, rng=rng), [0.9, 0.9, 0.1], ()),
        ("sponge_0", "sponge", box_points([0.6, 0.25, 0.015], [0.08, 0.05, 0.03], rng=rng), [0.2, 0.7, 0.2], ()),
        ("bowl_0", "bowl", bowl_points([0.5, -0.12], rng=rng), [0.9, 0.9, 0.85],
         [SupportSurface(polygon=circle_polygon([0.5, -0.12], 0.07), height=0.008, wall_height=0.052, kind="container")]),
        ("tray_0", "tray", box_points([0.65, -0.05, 0.01], [0.2, 0.14, 0.02], rng=rng), [0.5, 0.3, 0.1],
         [SupportSurface(polygon=np.array([[0.56, -0.11], [0.74, -0.11], [0.74, 0.01], [0.56, 0.01]]), height=0.02, kind="flat")]),
        ("red_block_0", "red block", box_points([0.3, -0.2, 0.02], [0.04, 0.04, 0.04], rng=rng), [0.9, 0.1, 0.1], _pad(0.3, -0.2)),
        ("blue_block_0", "blue block", box_points([0.3, -0.05, 0.02], [0.04, 0.04, 0.04], rng=rng), [0.1, 0.1, 0.9], _pad(0.3, -0.05)),
        ("green_block_0", "green block", box_points([0.3, 0.08, 0.02], [0.04, 0.04, 0.04], rng=rng), [0.1, 0.8, 0.1], _pad(0.3, 0.08)),
    ]
    objs, off = [], 0
    for oid, label, pts, rgb, sup in parts:
        objs.append(_obj(oid, label, pts, rgb, off, supports=sup))
        off += len(pts)
    return Scene(objects=objs, background=None, workspace=WORKSPACE, table_height=0.0)


def _goals(plan: TaskPlan):
    out = []
    for g in plan.goals:
        placement = [r for r in g.relations if r.reference is not None][0]
        out.append((g.object_id, placement.kind, placement.reference))
    return out


def test_rule_grounder_plans_goals(rule_grounder):
    assert isinstance(rule_grounder, PlansGoals)


@pytest.mark.parametrize("instruction", [
    "put the apple in the bowl",
    "Could you drop the fruit into the dish?",
    "pick up the apple and put it in the bowl",
    "place the apple next to the bowl, near its left side",
    "put the cube on the left of the bowl",
])
def test_single_goal_plan_is_exactly_ground(rule_grounder, instruction):
    scene = make_tabletop_scene()
    plan = rule_grounder.ground_plan(instruction, scene)
    assert plan.single and plan.goals[0] == rule_grounder.ground(instruction, scene)


def test_single_goal_errors_unchanged(rule_grounder):
    scene = make_tabletop_scene()
    for text in ("put the banana in the bowl", "put the apple", ""):
        with pytest.raises(GroundingError) as a:
            rule_grounder.ground(text, scene)
        with pytest.raises(GroundingError) as b:
            rule_grounder.ground_plan(text, scene)
        assert str(a.value) == str(b.value)


def test_two_objects_two_places(rule_grounder, kitchen):
    plan = rule_grounder.ground_plan("put the apple in the bowl and the sponge on the tray", kitchen)
    assert _goals(plan) == [("apple_0", "inside", "bowl_0"), ("sponge_0", "on", "tray_0")]
    plan = rule_grounder.ground_plan("put the apple in the bowl, then put the sponge on the tray", kitchen)
    assert _goals(plan) == [("apple_0", "inside", "bowl_0"), ("sponge_0", "on", "tray_0")]
    assert plan.connectors == ("", "then")


def test_conjoined_moved_objects(rule_grounder, kitchen):
    plan = rule_grounder.ground_plan("put the apple and the lemon in the bowl", kitchen)
    assert _goals(plan) == [("apple_0", "inside", "bowl_0"), ("lemon_0", "inside", "bowl_0")]


def test_plural_over_a_category(rule_grounder, kitchen):
    plan = rule_grounder.ground_plan("put all the fruit in the bowl", kitchen)
    assert _goals(plan) == [("apple_0", "inside", "bowl_0"), ("lemon_0", "inside", "bowl_0")]
    assert any("apple_0, lemon_0" in n for n in plan.notes)
    plan = rule_grounder.ground_plan("put every block on the tray", kitchen)
    assert [g[0] for g in _goals(plan)] == ["red_block_0", "blue_block_0", "green_block_0"]


def test_clear_the_table_leaves_the_container_out(rule_grounder, kitchen):
    plan = rule_grounder.ground_plan("put everything in the bowl", kitchen)
    moved = [g[0] for g in _goals(plan)]
    assert "bowl_0" not in moved and "apple_0" in moved and len(moved) == len(kitchen.objects) - 1


def test_dependent_goal_stacks_on_the_previous_object(rule_grounder, kitchen):
    plan = rule_grounder.ground_plan("stack the red block on the blue block, then the green one on top", kitchen)
    assert _goals(plan) == [("red_block_0", "on", "blue_block_0"), ("green_block_0", "on", "red_block_0")]


def test_plural_with_nothing_it_covers_is_refused(rule_grounder, kitchen):
    with pytest.raises(GroundingError, match="covers no object"):
        rule_grounder.ground_plan("put all the bananas in the bowl", kitchen)


def test_contradictory_goals_refused(rule_grounder, kitchen):
    with pytest.raises(GroundingError, match="contradictory goals for apple_0"):
        rule_grounder.ground_plan("put the apple in the bowl and the apple on the tray", kitchen)


def test_cycle_refused(rule_grounder, kitchen):
    with pytest.raises(GroundingError, match="cycle"):
        rule_grounder.ground_plan("put the red block on the blue block and the blue block on the red block", kitchen)


def _reply(obj, kind, ref):
    return {"object": obj, "object_phrase": obj, "relations": [{"kind": kind, "reference": ref, "reference_phrase": ref, "side": None,
                                                                  "frame": None, "weight": None}], "error": None}


def test_llm_plan_schema_accepts_plans_and_single_replies(kitchen):
    from fgs_grounders.llm import InvalidReply
    from fgs_grounders.llm_plan import plan_schema, validate_plan_reply

    assert plan_schema()["properties"]["goals"]["items"]["required"] == ["object", "object_phrase", "relations", "error"]
    goals = validate_plan_reply({"goals": [_reply("apple_0", "inside", "bowl_0"), _reply("sponge_0", "on", "tray_0")], "error": None},
                                kitchen, "put the apple in the bowl and the sponge on the tray")
    assert [(g.object_id, g.relations[0].kind, g.reference_id) for g in goals] == [("apple_0", "inside", "bowl_0"), ("sponge_0", "on", "tray_0")]
    one = validate_plan_reply(_reply("apple_0", "inside", "bowl_0"), kitchen, "put the apple in the bowl")  # the old form
    assert len(one) == 1 and one[0].object_id == "apple_0"
    with pytest.raises(InvalidReply, match=r"goals\[1\]"):
        validate_plan_reply({"goals": [_reply("apple_0", "inside", "bowl_0"), _reply("pear_0", "on", "tray_0")], "error": None}, kitchen, "x")
    with pytest.raises(GroundingError, match="could not ground"):
        validate_plan_reply({"goals": [], "error": "no such object"}, kitchen, "x")
