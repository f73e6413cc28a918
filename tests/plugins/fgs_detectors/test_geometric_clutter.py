"""detector=geometric on rendered scenes of the simulated world, masks withheld: the cases of
env=sim_clutter that the splits and the fixture test are for, each object matched against the
simulator's own segmentation, and a miscalibrated rig (env=sim_hard) where a cup stays whole."""

from __future__ import annotations

import importlib.resources

import pytest

pytestmark = pytest.mark.sim

pytest.importorskip("pybullet")
yaml = pytest.importorskip("yaml")


def _conf(*parts: str) -> dict:
    return yaml.safe_load(importlib.resources.files("fgs_conf").joinpath(*parts).read_text())


def _env_options(name: str) -> dict:
    node = _conf("env", f"{name}.yaml")
    node.pop("defaults", None)
    node["provide_masks"] = False
    return node


def _found(seg, truth) -> dict[str, int]:
    """How many instances each object is the match of (``match_instances``)."""
    from fgs_detectors.evaluation import match_instances

    counts: dict[str, int] = {}
    for name, _ in match_instances(seg.instances, truth):
        if name is not None:
            counts[name] = counts.get(name, 0) + 1
    return counts


@pytest.mark.parametrize(
    "env_name, task, seed, names, why",
    [
        ("sim_clutter", "cutter_to_box", 12, ["soda_can", "soda_can_2"], "two cans of one colour and height: the footprint's waist"),
        ("sim_clutter", "cutter_to_box", 10, ["book", "toy_block_2"], "a block on a book at the workspace's edge: the height step, no fixture"),
        ("sim_clutter", "cutter_to_box", 0, ["mug", "toy_block", "cutter"], "a yellow block beside a yellow mug: the height step; the flat cutter stays one"),
        ("sim_clutter", "cutter_to_box", 2, ["tin", "jar"], "a jar on a tin: it stands on it, no layer of it"),
        ("sim_clutter", "apple_to_bowl", 2, ["tea_box"], "a box across the workspace's edge, the table going on: no fixture"),
        ("sim_clutter", "apple_to_bowl", 6, ["tin", "soda_can"], "a can on a tin: cut where the stack narrows"),
        ("sim_clutter", "cutter_to_box", 9, ["book", "tin", "soda_can"], "a tin one step above the book against it: the level cut"),
        ("sim_clutter", "sponge_to_tray", 16, ["tray", "pan", "soda_can_2"], "a pan beside a tray keeps its floor, a can in it"),
        ("sim_clutter", "sponge_to_tray", 7, ["soap", "clear_bottle"], "a clear bottle's sparse, noisy heights are no two levels"),
        ("sim_hard", "apple_to_bowl", 3, ["cup", "apple", "bowl", "lemon"], "a cup seen by views 5 mm and 0.5 degrees off stays one"),
        ("sim_hard", "apple_to_bowl", 4, ["lemon"], "a lemon's top at two heights, one per miscalibrated view, is no two levels"),
    ],
)
def test_each_object_once(env_name, task, seed, names, why):
    from fgs_core.testing.presets import preset
    from fgs_detectors.geometric import GeometricDetector
    from fgs_sim.env import SimEnv

    env = SimEnv(task=_conf("task", f"{task}.yaml"), robot=preset("robot", "ur5e"), **_env_options(env_name))
    try:
        obs = env.reset(seed)
        seg = GeometricDetector().segment(obs)
        found = _found(seg, env.true_instance_masks(obs))
    finally:
        env.close()
    assert all(found.get(n, 0) == 1 for n in names), (why, {n: found.get(n, 0) for n in names})


def _ious(task: str, seed: int) -> tuple[dict[str, float], list]:
    """Per object matched once, the IoU of its instance's masks (all views together) with the
    simulator's; and the matches."""
    import numpy as np

    from fgs_core.testing.presets import preset
    from fgs_detectors.evaluation import match_instances
    from fgs_detectors.geometric import GeometricDetector
    from fgs_sim.env import SimEnv

    env = SimEnv(task=_conf("task", f"{task}.yaml"), robot=preset("robot", "ur5e"), **_env_options("sim_clutter"))
    try:
        obs = env.reset(seed)
        seg = GeometricDetector().segment(obs)
        truth = env.true_instance_masks(obs)
    finally:
        env.close()
    matches = match_instances(seg.instances, truth)
    out = {}
    for inst, (name, _) in zip(seg.instances, matches):
        if name is None:
            continue
        inter = union = 0
        for fi, frame_truth in enumerate(truth):
            t = frame_truth[name][1]
            m = inst.masks[fi] if inst.masks[fi] is not None else np.zeros_like(t)
            inter += int((m & t).sum())
            union += int((m | t).sum())
        out[name] = inter / max(union, 1)
    return out, matches


@pytest.mark.parametrize(
    "task, seed, name, least, why",
    [
        # a red apple against a book's red spine: colour gave the spine to the apple (its
        # instance was half spine, its masks' IoU 0.48, now 0.86), which widened its footprint past what the bowl
        # could take; the spine continues the book's flat top, so coplanar_strip hands it back
        ("apple_to_bowl", 17, "apple", 0.8, "the book's spine is the book's"),
        ("apple_to_bowl", 17, "book", 0.85, "the book's spine is the book's"),
        # a mug whose rim is at the height of the jar's top beside it keeps its rim (an arc of
        # it went to the jar without the hull-gap test: the mug's IoU 0.92 fell to 0.75)
        ("cutter_to_box", 16, "mug", 0.9, "a rim beside a jar's top of its height is no strip of the jar"),
    ],
)
def test_a_strip_goes_to_the_top_it_continues_and_nothing_else(task, seed, name, least, why):
    ious, matches = _ious(task, seed)
    assert [n for n, _ in matches].count(name) == 1, why
    assert ious[name] > least, (why, ious[name])
