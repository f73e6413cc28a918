"""The Gaussians' support surfaces on the closed-box scene of ``tests/test_closed_box.py``
(issue 18): a standing 16 x 6 x 21 cm cracker box offers its top, measured from its
Gaussians' means (the old Gaussian rule offered a flat top only under 4 cm tall, so the
word "box" made it a container). A shortened fit (30 iterations) keeps the test fast; the
default fit gives the same surfaces."""

from __future__ import annotations

import os

import numpy as np
import pytest

from fgs_core.testing.presets import preset

pytestmark = pytest.mark.sim

pytest.importorskip("pybullet")
yaml = pytest.importorskip("yaml")

TASK_FILE = os.path.join(os.path.dirname(__file__), "..", "..", "data", "banana_on_closed_box.yaml")


@pytest.fixture(scope="module")
def scene_and_truth():
    from fgs_gaussian.representation import GaussianRepresentation
    from fgs_sim.env import SimEnv

    with open(TASK_FILE, encoding="utf-8") as f:
        task = yaml.safe_load(f)
    robot = preset("robot", "ur5e")
    env = SimEnv(task=task, robot=robot)
    try:
        obs = env.reset(0)
        scene = GaussianRepresentation(text_encoder="hash", num_threads=1, iterations=30).build(obs)
        return scene, env.ground_truth()
    finally:
        env.close()


def test_the_closed_box_offers_its_top_from_its_gaussians(scene_and_truth):
    from fgs_core.geometry.polygons import points_in_polygon

    scene, truth = scene_and_truth
    box = scene.object("box_0")
    assert box.support_evidence == "geometry"
    (top,) = box.supports
    assert top.kind == "flat" and abs(top.height - 0.21) < 0.005, top
    assert points_in_polygon(np.asarray(truth["box"]["position"])[None, :2], top.polygon)[0]
    for other in ("banana_0", "apple_0"):  # round tops: none, and the shape said so
        assert scene.object(other).supports == () and scene.object(other).support_evidence == "geometry"


def test_the_grounder_reads_the_gaussian_box_as_a_surface(scene_and_truth):
    from fgs_core.types import Scene
    from fgs_grounders.rule import RuleGrounder

    # the Gaussian objects in a plain Scene (its query matches words: this fit has no text features)
    scene = scene_and_truth[0]
    plain = Scene(scene.objects, scene.background, scene.workspace, scene.table_height)
    spec = RuleGrounder(preload=False).ground("put the banana on the box", plain)
    assert [(r.kind, r.reference) for r in spec.relations] == [("on", "box_0")]
    assert "box (box_0): a flat top, from its shape" in spec.notes, spec.notes
