"""sampler=cem: the conformance suite, and refinement that improves the best score."""

import numpy as np
import pytest

from fgs_core.testing import scenes
from fgs_core.testing.suites import SamplerSuite
from fgs_core.types import Relation, TaskSpec
from fgs_samplers.cem import CemSampler
from fgs_samplers.samplers import SobolSampler
from fgs_scorers.composite import CompositeScorer
from fgs_scorers.constraints import ConstraintsScorer


class TestCemSuite(SamplerSuite):
    @pytest.fixture
    def component(self):
        return CemSampler(rounds=2, scorer=ConstraintsScorer())


def _left_edge_task():
    return TaskSpec(
        "put the apple in the bowl near its left edge", "apple_0", ("bowl_0",),
        (Relation("inside", "apple_0", "bowl_0"), Relation("near", "apple_0", "bowl_0", {"side": "left", "max_gap": 0.0})),
    )


def test_cem_refines_towards_lower_scores():
    scene = scenes.make_tabletop_scene()
    task = _left_edge_task()
    scorer = CompositeScorer(scorers=["constraints", "workspace", "support"])
    cem = CemSampler(rounds=4, scorer=scorer)
    cands = cem.sample(scene, task, 32, np.random.default_rng(0))
    first = SobolSampler().sample(scene, task, 32, np.random.default_rng(0))
    best = lambda cs: min(s.total for s in scorer.score(scene, task, cs))
    assert best(cands) < best(first)
    hist = cem.last_history
    assert len(hist) == 4 and hist[-1]["elite_mean"] < hist[0]["elite_mean"]
    assert [c.provenance["cem_score"] for c in cands] == sorted(c.provenance["cem_score"] for c in cands)
    # refined candidates stay in the region: inside the bowl
    c = scene.object("apple_0").centroid
    p = np.array([x.T[:3, :3] @ c + x.T[:3, 3] for x in cands])
    assert np.all(np.linalg.norm(p[:, :2] - [0.5, -0.12], axis=1) <= 0.07)


def test_cem_takes_a_scorer_by_name_or_config():
    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    by_name = CemSampler(rounds=2, scorer="constraints")
    by_cfg = CemSampler(rounds=2, scorer={"_target_": "fgs_scorers.workspace.WorkspaceScorer", "max_reach": 0.7})
    assert len(by_name.sample(scene, task, 8, np.random.default_rng(0))) == 8
    assert len(by_cfg.sample(scene, task, 8, np.random.default_rng(0))) == 8
    assert by_cfg.scorer.max_reach == 0.7


def test_cem_bad_options():
    with pytest.raises(ValueError, match="rounds"):
        CemSampler(rounds=0)
    with pytest.raises(ValueError, match="init"):
        CemSampler(init="grid")


def test_the_pipeline_binds_its_configured_scorer_into_cem():
    """``sampler=cem`` ranks its rounds with the scorer the config chose, not one of its own."""
    from hydra import compose, initialize_config_module

    from fgs_core.app.pipeline import build_components
    from fgs_core.registry import get_plugin_system, register_configs

    register_configs(get_plugin_system())
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        cfg = compose("config", overrides=["sampler=cem", "scorer=constraints", "representation=pointcloud", "env=sim"])
    comps = build_components(cfg)
    try:
        assert comps.sampler.scorer is comps.scorer and isinstance(comps.scorer, ConstraintsScorer)
    finally:
        comps.close()
    alone = CemSampler(rounds=2)  # outside a pipeline: a composite with its config's defaults
    assert type(alone.scorer).__name__ == "CompositeScorer"
