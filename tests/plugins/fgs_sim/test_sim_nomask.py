"""env=sim with the masks withheld (env=sim_nomask), objects placed in contact, and the
labeller stand-in that names instances from the simulator's truth."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from fgs_core.errors import ConfigError
from fgs_core.testing import LabellerSuite
from fgs_detectors.geometric import GeometricDetector

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def nomask_env(task_dicts, robot_dict):
    from fgs_sim.env import SimEnv

    env = SimEnv(task=copy.deepcopy(task_dicts["cutter_to_box"]), robot=robot_dict, provide_masks=False,
                 touching_pairs=[["manipulated", "reference"], ["distractor", "manipulated"]])
    yield env
    env.close()


@pytest.fixture(scope="module")
def nomask_obs(nomask_env):
    return nomask_env.reset(1)


def _labeller(env, **kw):
    from fgs_sim.labeller import SimLabeller

    lab = SimLabeller(**kw)
    lab.bind_env(env)
    return lab


def test_frames_come_without_masks_and_the_pairs_touch(nomask_env, nomask_obs):
    assert all(f.detections == () for f in nomask_obs.frames)
    recs = nomask_obs.metadata["touching"]
    assert [r["pair"] for r in recs] == [["cutter", "box"], ["tape", "cutter"]]
    assert all(r["touching"] and r["gap_m"] <= 0.0021 for r in recs), recs
    # the truth stays inside the env, for the labeller stand-in only
    truth = nomask_env.true_instance_masks(nomask_obs)
    assert len(truth) == len(nomask_obs.frames) and set(truth[0]) == {"cutter", "box", "tape", "eraser"}


def test_true_masks_refuse_another_observation(nomask_env, nomask_obs):
    import dataclasses

    with pytest.raises(ValueError, match="latest"):
        nomask_env.true_instance_masks(dataclasses.replace(nomask_obs, timestamp=nomask_obs.timestamp + 1.0))


def test_geometric_detector_and_sim_labeller_name_every_object_once(nomask_env, nomask_obs):
    det = GeometricDetector(labeller=_labeller(nomask_env, wrong_label_prob=0.0))
    out = det.detect(nomask_obs, ["cutter", "box"])
    labels = sorted({d.label for f in out.frames for d in f.detections})
    assert labels == ["box", "cutter", "eraser", "tape"]
    # each name is one instance in every view
    ids = {}
    for f in out.frames:
        for d in f.detections:
            ids.setdefault(d.label, set()).add(d.instance_id)
    assert all(len(v) == 1 for v in ids.values()), ids


def test_sim_labeller_confuses_names_with_its_noise(nomask_env, nomask_obs):
    inst = GeometricDetector().segment(nomask_obs).instances
    clean = _labeller(nomask_env, wrong_label_prob=0.0).label(nomask_obs, inst, [])
    noisy = _labeller(nomask_env, wrong_label_prob=1.0).label(nomask_obs, inst, [])
    assert all(len(c) == 1 and len(n) == 1 for c, n in zip(clean, noisy))
    assert all(next(iter(c)) != next(iter(n)) for c, n in zip(clean, noisy))
    # the same trial gives the same draws
    assert _labeller(nomask_env, wrong_label_prob=0.5).label(nomask_obs, inst, []) == _labeller(nomask_env, wrong_label_prob=0.5).label(nomask_obs, inst, [])


def test_sim_labeller_refuses_an_env_without_truth():
    from fgs_sim.labeller import SimLabeller

    with pytest.raises(ConfigError, match="env=sim"):
        SimLabeller().bind_env(object())
    with pytest.raises(ConfigError, match="min_share"):
        SimLabeller(min_share=0)


class TestSimLabellerConformance(LabellerSuite):
    @pytest.fixture
    def observation(self, nomask_obs):
        return nomask_obs

    @pytest.fixture
    def instances(self, nomask_obs):
        return GeometricDetector().segment(nomask_obs).instances

    @pytest.fixture
    def vocabulary(self):
        return ["cutter", "box", "tape", "eraser"]

    @pytest.fixture
    def component(self, nomask_env):
        return _labeller(nomask_env)


def test_place_in_contact_slides_the_second_object_up_to_the_gap(task_dicts):
    from fgs_core.geometry.placement import footprint_clearance
    from fgs_sim.task import parse_task, place_in_contact, placed_footprint

    task = parse_task(copy.deepcopy(task_dicts["apple_to_bowl"]))
    square = np.array([[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]])
    fps = {o.name: square for o in task.objects}
    names = [o.name for o in task.objects]
    layout = {n: (0.3 + 0.15 * i, 0.0, 0.0) for i, n in enumerate(names)}
    out, recs = place_in_contact(task, fps, layout, [["manipulated", "reference"]], gap=0.002)
    a, b = recs[0]["pair"]
    assert recs[0]["touching"]
    d = float(footprint_clearance(placed_footprint(square, *out[a]), placed_footprint(square, *out[b]))[0])
    assert 0.0015 < d <= 0.002 + 1e-9
    with pytest.raises(ConfigError, match="no active object named or with the role 'teapot'"):
        place_in_contact(task, fps, layout, [["teapot", "bowl"]])
