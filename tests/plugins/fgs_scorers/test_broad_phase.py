"""scorer=fcl's broad phase (a candidate whose box, grown by the clearance, meets no obstacle's
box is not passed to fcl) changes no score: on the simulator's reconstructed scenes of the
three paper tasks (seed 0, the point cloud), every candidate's score is the same with it as with
fcl asked for every candidate and obstacle, for candidates turned about z and tilted ones."""

from __future__ import annotations

import importlib.resources

import numpy as np
import pytest

pytestmark = pytest.mark.sim

pytest.importorskip("pybullet")
pytest.importorskip("fcl")
yaml = pytest.importorskip("yaml")


def _conf(*parts) -> dict:
    return yaml.safe_load(importlib.resources.files("fgs_conf").joinpath(*parts).read_text())


@pytest.fixture(scope="module", params=["apple_to_bowl", "cutter_to_box", "sponge_to_tray"])
def case(request):
    from fgs_core.testing.presets import preset
    from fgs_core.types import Candidate
    from fgs_grounders.rule import RuleGrounder
    from fgs_pointcloud.builder import PointCloudRepresentation
    from fgs_samplers.samplers import UniformSampler
    from fgs_sim.env import SimEnv

    env = SimEnv(task=_conf("task", f"{request.param}.yaml"), robot=preset("robot", "ur5e"))
    try:
        obs = env.reset(0)
        instruction = env.instruction(0)
    finally:
        env.close()
    scene = PointCloudRepresentation(text_encoder="hash").build(obs)
    task = RuleGrounder(text_encoder="hash").ground(instruction, scene)
    rng = np.random.default_rng(1)
    cands = UniformSampler(inset_inside=0.0).sample(scene, task, 300, rng)
    # and tilted ones (the samplers only turn about z): the boxes of a tilted shape are others
    from scipy.spatial.transform import Rotation

    c = scene.object(task.object_id).centroid
    for k, R in enumerate(Rotation.random(40, random_state=2).as_matrix()):
        T = np.array(cands[k].T, dtype=float)
        T[:3, :3] = R
        T[:3, 3] = np.asarray(cands[k].T)[:3, :3] @ c + np.asarray(cands[k].T)[:3, 3] - R @ c
        cands.append(Candidate(task.object_id, T))
    return request.param, scene, task, cands


def test_the_broad_phase_changes_no_score(case):
    from fgs_scorers.collision import FclScorer

    name, scene, task, cands = case
    culled, full = FclScorer(broad_phase=True), FclScorer(broad_phase=False)
    a, b = culled.score(scene, task, cands), full.score(scene, task, cands)
    assert len(a) == len(b) == len(cands)
    for i, (x, y) in enumerate(zip(a, b)):
        assert (x.total, x.terms, x.feasible, x.reason) == (y.total, y.terms, y.feasible, y.reason), f"{name}: candidate {i}"
    assert any(s.terms["Phi_collision"] > 0 for s in b), f"{name}: no candidate collides: the comparison is empty"
    assert any(s.terms["Phi_clearance"] > 0 for s in b) and any(s.terms["Phi_fcl"] == 0 for s in b), name
    assert culled.last_stats["fcl_calls"] < full.last_stats["fcl_calls"], (name, culled.last_stats, full.last_stats)
