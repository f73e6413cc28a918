"""labeller=clip: the real loading and labelling code, with a tiny randomly initialised CLIP
saved to a temporary directory (no weights can be downloaded in tests; no accuracy claimed)."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.errors import ConfigError, DetectionError
from fgs_core.interfaces import Labeller
from fgs_core.testing import LabellerSuite
from fgs_core.testing.frames import make_observation
from fgs_core.types import UNNAMED_PREFIX

torch = pytest.importorskip("torch")
transformers = pytest.importorskip("transformers")

VOCAB = ["apple", "bowl", "sponge"]


@pytest.fixture(scope="module")
def clip_dir(tmp_path_factory):
    from fgs_core.testing.tiny_models import save_tiny_clip

    d = tmp_path_factory.mktemp("clip")
    save_tiny_clip(d)
    return str(d)


@pytest.fixture(scope="module")
def scene():
    from fgs_detectors.geometric import GeometricDetector

    obs, _ = make_observation(with_detections=False)
    return obs, GeometricDetector().segment(obs).instances


class TestClipLabellerConformance(LabellerSuite):
    @pytest.fixture
    def component(self, clip_dir):
        from fgs_detectors.clip_labeller import ClipLabeller

        return ClipLabeller(model_path=clip_dir)


def test_is_a_labeller(clip_dir):
    from fgs_detectors.clip_labeller import ClipLabeller

    assert isinstance(ClipLabeller(model_path=clip_dir), Labeller)


def test_labels_instances_from_vocabulary(clip_dir, scene):
    from fgs_detectors.clip_labeller import ClipLabeller

    obs, instances = scene
    assert len(instances) == 3
    lab = ClipLabeller(model_path=clip_dir, max_views=2)
    out = lab.label(obs, instances, VOCAB)
    assert len(out) == len(instances)
    for scores in out:
        assert scores, "every instance is visible: it gets at least its best label"
        assert set(scores) <= set(VOCAB)
        vals = list(scores.values())
        assert all(0.0 <= v <= 1.0 for v in vals)
        assert vals == sorted(vals, reverse=True)
        assert sum(vals) <= 1.0 + 1e-6
    # deterministic, and inputs untouched
    masks_before = [[None if m is None else m.copy() for m in inst.masks] for inst in instances]
    assert lab.label(obs, instances, VOCAB) == out
    for inst, before in zip(instances, masks_before):
        for m, b in zip(inst.masks, before):
            assert (m is None and b is None) or np.array_equal(m, b)


def test_instance_too_small_is_unnamed(clip_dir, scene):
    from fgs_detectors.clip_labeller import ClipLabeller

    obs, instances = scene
    out = ClipLabeller(model_path=clip_dir, min_pixels=10**7).label(obs, instances, VOCAB)
    assert out == [{} for _ in instances]


def test_end_to_end_with_geometric_detector(clip_dir, scene):
    from fgs_detectors.clip_labeller import ClipLabeller
    from fgs_detectors.geometric import GeometricDetector

    obs, _ = scene
    det = GeometricDetector(labeller=ClipLabeller(model_path=clip_dir), min_label_score=0.0)
    out = det.detect(obs, VOCAB)
    assert len(out.frames) == len(obs.frames)
    n = 0
    for frame, src in zip(out.frames, obs.frames):
        assert np.array_equal(frame.rgb, src.rgb)
        for d in frame.detections:
            n += 1
            assert d.label in VOCAB or d.label.startswith(UNNAMED_PREFIX)
            assert 0.0 <= d.confidence <= 1.0
            assert d.mask.shape == src.depth.shape and d.mask.dtype == bool
            assert d.instance_id >= 0
    assert n > 0
    # with the default min_label_score a random model's near-uniform scores leave them unnamed
    out2 = GeometricDetector(labeller=ClipLabeller(model_path=clip_dir)).detect(obs, VOCAB)
    for frame in out2.frames:
        for d in frame.detections:
            assert d.label in VOCAB or d.label.startswith(UNNAMED_PREFIX)


def test_empty_vocabulary(clip_dir, scene):
    from fgs_detectors.clip_labeller import ClipLabeller

    obs, instances = scene
    with pytest.raises(DetectionError, match="empty vocabulary"):
        ClipLabeller(model_path=clip_dir).label(obs, instances, [])


def test_missing_model_dir(tmp_path):
    from fgs_detectors.clip_labeller import ClipLabeller

    missing = tmp_path / "no_such_clip"
    with pytest.raises((ConfigError, DetectionError)) as e:
        ClipLabeller(model_path=str(missing))
    msg = str(e.value)
    assert str(missing) in msg
    assert "forecast-gs[vision]" in msg
    assert "labeller.local_files_only=false" in msg
    with pytest.raises((ConfigError, DetectionError)) as e:
        ClipLabeller(model_path=None)
    assert "labeller.model_path" in str(e.value) and "forecast-gs[vision]" in str(e.value)
    # a directory without config.json
    with pytest.raises((ConfigError, DetectionError), match="config.json"):
        ClipLabeller(model_path=str(tmp_path))


def test_crop_greys_outside_mask():
    from fgs_detectors.clip_labeller import crop_instance

    rgb = np.full((20, 30, 3), 200, np.uint8)
    m = np.zeros((20, 30), bool)
    m[5:10, 10:20] = True
    m[5, 10] = False
    c = crop_instance(rgb, m, 0.2)
    assert c.shape == (5 + 2, 10 + 4, 3)
    assert (c[1, 2] == 128).all() and (c[2, 3] == 200).all()


def test_registered():
    from fgs_detectors import plugin
    from fgs_detectors.config import ClipLabellerConfig

    class Reg:
        def __init__(self):
            self.items = []

        def add(self, kind, name, cfg):
            self.items.append((kind, name, cfg))

    r = Reg()
    plugin.fgs_register_components(r)
    assert ("labeller", "clip", ClipLabellerConfig) in r.items
    assert ClipLabellerConfig._target_ == "fgs_detectors.clip_labeller.ClipLabeller"
