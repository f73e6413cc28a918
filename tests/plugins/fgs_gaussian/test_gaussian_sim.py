"""representation=gaussian on real observations of the PyBullet world (env=sim, seed 0 of each
paper task, default options): every object, distractors included, is found once with its
label, and its Gaussians cover the object's true surface (simulator segmentation and
noise-free depth) with a surface IoU of at least 0.9 within 1 cm. The 25-seed figures come
from ``bench/bench_gaussian.py``."""

from __future__ import annotations

import importlib.resources

import pytest

from fgs_core.testing.presets import preset

pytestmark = [pytest.mark.sim, pytest.mark.slow]

pytest.importorskip("pybullet")
yaml = pytest.importorskip("yaml")


def _conf(*parts) -> dict:
    return yaml.safe_load(importlib.resources.files("fgs_conf").joinpath(*parts).read_text())


@pytest.mark.parametrize("task", ["apple_to_bowl", "cutter_to_box", "sponge_to_tray"])
def test_gaussian_objects_cover_the_true_objects(task):
    from fgs_gaussian.representation import GaussianRepresentation
    from fgs_pointcloud.evaluation import object_ious
    from fgs_sim.env import SimEnv

    env = SimEnv(task=_conf("task", f"{task}.yaml"), robot=preset("robot", "ur5e"))
    try:
        obs = env.reset(0)
        scene = GaussianRepresentation(text_encoder="hash", num_threads=1).build(obs)
        labels = sorted(o.label for o in env._objects.values())
        assert sorted(o.label for o in scene.objects) == labels, [o.id for o in scene.objects]
        for name, (iou, P, R) in object_ious(scene, env).items():
            assert iou >= 0.9, f"{task}: {name} IoU {iou:.2f} (precision {P:.2f}, recall {R:.2f})"
    finally:
        env.close()
