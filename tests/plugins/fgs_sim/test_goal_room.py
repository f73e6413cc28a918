"""A layout whose goal has no room is drawn again, and so is one in which an object finds no
place; every other seed keeps its first layout (fgs_sim.goal_room, fgs_sim.task.sample_layout)."""

from __future__ import annotations

import copy
import os

import numpy as np
import pytest
import yaml

from fgs_core.geometry.placement import footprint_clearance
from fgs_sim.task import _draw_layout, parse_task, placed_footprint, sample_layout

CONF = os.path.join(os.path.dirname(__file__), "..", "..", "..", "conf")


def _task_dict(name: str) -> dict:
    with open(os.path.join(CONF, "task", f"{name}.yaml"), encoding="utf-8") as f:
        return yaml.safe_load(f)


def _geometry(task):
    from fgs_sim.shapes import build_shape, footprint

    shapes = {o.name: build_shape(o.shape, o.color) for o in task.objects}
    return {n: footprint(g) for n, g in shapes.items()}, {n: g.hull for n, g in shapes.items()}


def _behind_the_cup(wall_at: tuple[float, float] | None) -> dict:
    """Apple-behind-Cup with a long box as its one distractor, standing at ``wall_at`` (x, y)."""
    t = copy.deepcopy(_task_dict("apple_behind_cup"))
    t["objects"] = {k: v for k, v in t["objects"].items() if k in ("apple", "cup")}
    t["objects"]["wall"] = {"role": "distractor", "shape": {"kind": "box", "size": [0.22, 0.5, 0.05]}, "mass": 0.5, "label": "wall",
                            "placement": {"x": [wall_at[0]] * 2, "y": [wall_at[1]] * 2, "yaw_deg": [0, 0]}}
    return t


@pytest.mark.parametrize("wall_x, room", [(0.57, False), (0.75, True)])
def test_a_box_across_the_band_behind_the_cup_leaves_no_room(wall_x, room):
    from fgs_sim.goal_room import goal_has_room

    task = parse_task(_behind_the_cup((wall_x, 0.0)))
    fps, hulls = _geometry(task)
    # the cup at x 0.40 (its back at 0.44), the apple beside it; a wall 22 cm deep and 50 cm
    # wide from x 0.46 fills the band behind the cup (behind: 1 to 20 cm beyond it along +x,
    # within 3 cm of its width sideways); from x 0.64, the band's first 19 cm are free
    layout = {"apple": (0.40, 0.25, 0.0), "cup": (0.40, 0.0, 0.0), "wall": (wall_x, 0.0, 0.0)}
    assert goal_has_room(task, layout, fps, hulls) is room
    # the test is the goal's: the same wall beside the cup (out of the band) leaves room
    assert goal_has_room(task, {**layout, "wall": (0.40, -0.35, 0.0)}, fps, hulls)


def test_a_layout_without_room_is_drawn_again_and_the_others_keep_their_first_draw():
    from fgs_sim.goal_room import goal_has_room

    task = parse_task(_task_dict("apple_behind_cup"))
    fps, hulls = _geometry(task)
    accept = lambda lay: goal_has_room(task, lay, fps, hulls)  # noqa: E731
    # seed 7: the bowl stands in the whole band behind the cup (its first trial was lost for it)
    first, _ = _draw_layout(task, fps, np.random.default_rng([7, 0]))
    assert not accept(first)
    again = sample_layout(task, fps, np.random.default_rng([7, 0]), accept=accept)
    assert again != first and accept(again)
    for seed in range(6):
        assert sample_layout(task, fps, np.random.default_rng([seed, 0]), accept=accept) == _draw_layout(task, fps, np.random.default_rng([seed, 0]))[0]


def test_a_layout_where_an_object_finds_no_place_is_drawn_again():
    task = parse_task(_task_dict("cutter_away_from_box"))
    fps, _ = _geometry(task)
    # seed 20: the cutter finds no place in its 200 tries beside the box (it raised before)
    first, why = _draw_layout(task, fps, np.random.default_rng([20, 0]))
    assert first is None and "cannot place 'cutter'" in why
    lay = sample_layout(task, fps, np.random.default_rng([20, 0]))
    assert sorted(lay) == sorted(o.name for o in task.objects)
    polys = {n: placed_footprint(fps[n], *lay[n]) for n in lay}
    names = sorted(polys)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert float(footprint_clearance(polys[a], polys[b])[0]) >= task.keep_out - 1e-9


def test_a_goal_no_layout_can_make_room_for_is_refused_naming_the_goal():
    from fgs_core.errors import ConfigError
    from fgs_sim.goal_room import goal_has_room

    t = _behind_the_cup((0.58, 0.0))  # the wall always in the band: the cup and the apple stay in front of it
    t["objects"]["cup"]["placement"] = {"x": [0.39, 0.39], "y": [-0.05, 0.05], "yaw_deg": [0, 0]}
    t["objects"]["apple"]["placement"] = {"x": [0.30, 0.38], "y": [0.15, 0.25], "yaw_deg": [0, 0]}
    task = parse_task(t)
    fps, hulls = _geometry(task)
    with pytest.raises(ConfigError) as e:
        sample_layout(task, fps, np.random.default_rng(0), accept=lambda lay: goal_has_room(task, lay, fps, hulls), max_layouts=5)
    msg = str(e.value)
    assert "none of 5 layouts" in msg and "'apple' behind 'cup'" in msg and "loosen the goal's gaps" in msg


def test_the_env_redraws_only_when_asked(robot_dict):
    from fgs_sim.env import SimEnv

    on = SimEnv(task=_task_dict("apple_behind_cup"), robot=robot_dict)
    off = SimEnv(task=_task_dict("apple_behind_cup"), robot=robot_dict, require_goal_room=False)
    try:
        on.reset(7), off.reset(7)
        at = lambda env: {n: np.round(env.object_pose(n)[:2, 3], 3).tolist() for n in ("cup", "bowl")}  # noqa: E731
        assert at(on) != at(off)
        on.reset(3), off.reset(3)
        assert at(on) == at(off)
    finally:
        on.close(), off.close()
