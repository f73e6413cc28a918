import numpy as np
import pytest

from fgs_core.testing import SamplerSuite, ScorerSuite, scenes
from fgs_core.types import Relation, TaskSpec
from fgs_rekep.subgoal import ReKepCostScorer, ReKepSubgoalSampler, propose_keypoints


class TestReKepSampler(SamplerSuite):
    n = 2

    @pytest.fixture
    def component(self):
        return ReKepSubgoalSampler(global_iterations=20)


class TestReKepScorer(ScorerSuite):
    @pytest.fixture
    def component(self):
        return ReKepCostScorer()


def test_keypoints_lie_on_the_object():
    scene = scenes.make_tabletop_scene()
    apple = scene.object("apple_0")
    kp = propose_keypoints(apple, 4, 0.05)
    assert len(kp) == 4
    d = np.linalg.norm(apple.points[None] - kp[:, None], axis=-1).min(axis=1)
    assert np.all(d < 1e-9)  # snapped to observed points


def test_inside_compiles_to_data_and_the_subgoal_lands_in_the_bowl():
    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    sampler = ReKepSubgoalSampler()
    (cand,) = sampler.sample(scene, task, 1, np.random.default_rng(0))
    assert cand.provenance["constraints"] == ["xy_within", "z_at"]
    apple, bowl = scene.object("apple_0"), scene.object("bowl_0")
    moved = cand.T[:3, :3] @ apple.centroid + cand.T[:3, 3]
    assert np.linalg.norm(moved[:2] - bowl.centroid[:2]) < 0.06
    assert cand.provenance["keypoint_cost"] < 0.02


def test_directional_relation_moves_the_object_to_the_left():
    scene = scenes.make_tabletop_scene(distractor=False)
    task = TaskSpec("put the apple left of the bowl", "apple_0", ("bowl_0",), (Relation("left_of", "apple_0", "bowl_0"),))
    (cand,) = ReKepSubgoalSampler().sample(scene, task, 1, np.random.default_rng(1))
    moved = cand.T[:3, :3] @ scene.object("apple_0").centroid + cand.T[:3, 3]
    assert moved[1] > scene.object("bowl_0").centroid[1] + 0.05  # +y is the robot's left
