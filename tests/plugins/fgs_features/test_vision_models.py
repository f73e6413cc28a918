"""features=clip and features=dinov2: the real loading code, tested with small randomly
initialised models built from a config and saved to a temporary directory (no weights can be
downloaded in tests)."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.errors import ConfigError, ObservationError
from fgs_core.testing import FeaturesSuite
from fgs_core.testing.scenes import look_at_camera
from fgs_core.types import Detection, RGBDFrame

torch = pytest.importorskip("torch")
transformers = pytest.importorskip("transformers")


def _frame(h=48, w=64, detections=True) -> RGBDFrame:
    cam = look_at_camera("cam0", eye=[0.5, -0.6, 0.5], target=[0.5, 0.0, 0.0], width=w, height=h)
    rgb = np.zeros((h, w, 3), dtype=np.uint8)
    rgb[:] = (140, 110, 90)
    rgb[5:25, 5:25] = (220, 30, 30)
    rgb[20:45, 35:60] = (40, 90, 220)
    a = np.zeros((h, w), bool)
    a[5:25, 5:25] = True
    b = np.zeros((h, w), bool)
    b[20:45, 35:60] = True
    dets = (Detection(mask=a, label="apple", confidence=0.9), Detection(mask=b, label="bowl", confidence=0.8)) if detections else ()
    return RGBDFrame(rgb=rgb, depth=np.full((h, w), 0.8, np.float32), camera=cam, detections=dets)


@pytest.fixture(scope="module")
def clip_dir(tmp_path_factory):
    from fgs_core.testing.tiny_models import save_tiny_clip

    d = tmp_path_factory.mktemp("clip")
    return str(d), save_tiny_clip(d, layers=2)


@pytest.fixture(scope="module")
def dino_dir(tmp_path_factory):
    from transformers import Dinov2Config, Dinov2Model

    d = tmp_path_factory.mktemp("dinov2")
    torch.manual_seed(0)
    cfg = Dinov2Config(hidden_size=32, num_hidden_layers=2, num_attention_heads=2, intermediate_size=64, image_size=28, patch_size=7)
    Dinov2Model(cfg).eval().save_pretrained(d)
    return str(d)


class TestClipSuite(FeaturesSuite):
    @pytest.fixture
    def component(self, clip_dir):
        from fgs_features.clip import ClipFeatures

        return ClipFeatures(model_path=clip_dir[0], labels=["table"], input_size=32)

    @pytest.fixture
    def frame(self):
        return _frame()


class TestDinov2Suite(FeaturesSuite):
    @pytest.fixture
    def component(self, dino_dir):
        from fgs_features.dinov2 import Dinov2Features

        return Dinov2Features(model_path=dino_dir, input_size=28)

    @pytest.fixture
    def frame(self):
        return _frame()


def test_missing_model_path_is_a_clear_config_error(tmp_path):
    from fgs_features.clip import ClipFeatures
    from fgs_features.dinov2 import Dinov2Features

    with pytest.raises(ConfigError, match="features=clip needs features.model_path"):
        ClipFeatures()
    with pytest.raises(ConfigError, match="does not exist"):
        ClipFeatures(model_path=str(tmp_path / "nope"))
    with pytest.raises(ConfigError, match="no config.json"):
        Dinov2Features(model_path=str(tmp_path))


def test_clip_loads_the_saved_weights_and_embeds_the_vocabulary(clip_dir):
    from fgs_features.clip import ClipFeatures

    path, original = clip_dir
    fx = ClipFeatures(model_path=path, labels=["table"], input_size=32)
    fm = fx.extract(_frame())
    assert fm.vocabulary == ("table", "apple", "bowl")
    assert fm.features.shape == (48, 64, 24) and fm.text_embeddings.shape == (3, 24)
    assert np.allclose(np.linalg.norm(fm.features, axis=-1), 1.0, atol=1e-4)
    # the text embeddings are those of the saved (random) model: the weights were loaded, not re-initialised
    tok = fx.tokenizer(["a photo of a apple."], return_tensors="pt")
    with torch.inference_mode():
        ref = original.text_projection(original.text_model(**tok).pooler_output)
        ref = torch.nn.functional.normalize(ref, dim=-1).numpy()[0]
    assert np.allclose(fm.text_embeddings[1], ref, atol=1e-5)
    # the patch grid follows the image: features differ between the red square and the blue one
    assert fm.features[10, 10] @ fm.features[35, 50] < 0.999
    # vocabulary from labels alone, and none at all
    only = ClipFeatures(model_path=path, labels=["cup"], use_detection_labels=False, input_size=32).extract(_frame())
    assert only.vocabulary == ("cup",)
    with pytest.raises(ObservationError, match="clip vocabulary is empty"):
        ClipFeatures(model_path=path, input_size=32).extract(_frame(detections=False))


def test_dinov2_prototypes_score_their_own_regions(dino_dir):
    from fgs_features.dinov2 import Dinov2Features

    fx = Dinov2Features(model_path=dino_dir, input_size=28)
    frame = _frame()
    fm = fx.extract(frame)
    assert fm.vocabulary == ("apple", "bowl") and fm.features.shape == (48, 64, 32)
    scores = fm.features @ fm.text_embeddings.T
    a, b = (np.asarray(d.mask) for d in frame.detections)
    assert scores[a, 0].mean() > scores[a, 1].mean()
    assert scores[b, 1].mean() > scores[b, 0].mean()
    with pytest.raises(ObservationError, match="vocabulary is empty"):
        fx.extract(_frame(detections=False))


def test_configs_instantiate_through_hydra(clip_dir, dino_dir):
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from fgs_features.config import ClipConfig, Dinov2Config

    c = instantiate(OmegaConf.structured(ClipConfig(model_path=clip_dir[0], labels=["apple"])), _convert_="all")
    assert type(c).__name__ == "ClipFeatures" and c.input_size == 32
    d = instantiate(OmegaConf.structured(Dinov2Config(model_path=dino_dir)), _convert_="all")
    assert type(d).__name__ == "Dinov2Features"
