"""detector=owlv2_sam and detector=grounding_dino_sam: the real loading and detection code with
tiny randomly initialised models saved to temporary directories (no weights can be downloaded
in tests; no accuracy claimed), and the 3D association on the synthetic scene's true masks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fgs_core.errors import ConfigError, DetectionError
from fgs_core.interfaces import Detector
from fgs_core.testing import DetectorSuite
from fgs_core.testing.frames import default_shapes, make_observation
from fgs_core.testing.tiny_models import char_clip_vocab
from fgs_core.types import Detection

VOCAB = ["apple", "bowl", "sponge"]


@pytest.fixture(scope="module")
def scene():
    obs, truth = make_observation(with_detections=False)
    return obs, truth


def _truth_detections(obs, truth, labels=None):
    shapes = default_shapes()
    per_frame = []
    for t in truth:
        dets = []
        for si, s in enumerate(shapes):
            m = t == si
            if m.sum() > 0:
                dets.append(Detection(mask=m, label=(labels or {}).get(si, s.label), confidence=0.9))
        per_frame.append(dets)
    return per_frame


# --------------------------------------------------------------------------- association (no models)
def test_associate_true_masks(scene):
    from fgs_detectors.prompted import associate

    obs, truth = scene
    per_frame = _truth_detections(obs, truth)
    ids = associate(obs, per_frame, 0.06)
    by_label: dict[str, set[int]] = {}
    for dets, fids in zip(per_frame, ids):
        assert len(fids) == len(dets)
        assert len(set(fids)) == len(fids), "two detections of one frame never share an id"
        for d, i in zip(dets, fids):
            by_label.setdefault(d.label, set()).add(i)
    assert all(len(v) == 1 for v in by_label.values()), by_label
    assert len({next(iter(v)) for v in by_label.values()}) == 3
    assert sorted(i for v in by_label.values() for i in v) == [0, 1, 2]


def test_associate_keeps_apart_what_differs(scene):
    from fgs_detectors.prompted import associate

    obs, truth = scene
    # same label for every object: still three instances (they are far apart in 3D)
    same = _truth_detections(obs, truth, labels={0: "thing", 1: "thing", 2: "thing"})
    ids = associate(obs, same, 0.06)
    assert len({i for f in ids for i in f}) == 3
    # different labels in different frames: not joined
    per_frame = _truth_detections(obs, truth)
    per_frame[1] = [dataclasses.replace(d, label="other") if d.label == "apple" else d for d in per_frame[1]]
    ids = associate(obs, per_frame, 0.06)
    apple_ids = {i for dets, f in zip(per_frame, ids) for d, i in zip(dets, f) if d.label == "apple"}
    other_ids = {i for dets, f in zip(per_frame, ids) for d, i in zip(dets, f) if d.label == "other"}
    assert len(apple_ids) == 1 and len(other_ids) == 1 and apple_ids != other_ids
    # a tiny distance joins nothing; a mask without depth is its own instance
    ids = associate(obs, _truth_detections(obs, truth), 1e-6)
    n = sum(len(f) for f in ids)
    assert len({i for f in ids for i in f}) == n
    empty = [[Detection(mask=np.zeros_like(truth[0], dtype=bool), label="apple")] for _ in obs.frames]
    ids = associate(obs, empty, 10.0)
    assert [f[0] for f in ids] == list(range(len(obs.frames)))


def test_box_nms():
    from fgs_detectors.prompted import box_nms

    boxes = np.array([[0, 0, 10, 10], [1, 1, 10, 10], [20, 20, 30, 30]], float)
    keep = box_nms(boxes, np.array([0.5, 0.9, 0.1]), 0.5)
    assert keep.tolist() == [1, 2]


def test_missing_dirs(tmp_path):
    from fgs_detectors.prompted import GroundingDinoSamDetector, Owlv2SamDetector

    missing = tmp_path / "nothing_here"
    for cls in (Owlv2SamDetector, GroundingDinoSamDetector):
        with pytest.raises((ConfigError, DetectionError)) as e:
            cls(detector_path=str(missing), sam_path=str(missing))
        msg = str(e.value)
        assert str(missing) in msg and "forecast-gs[vision]" in msg and "local_files_only=false" in msg
        with pytest.raises((ConfigError, DetectionError), match="detector.detector_path"):
            cls(detector_path=None, sam_path=str(missing))


# --------------------------------------------------------------------------- tiny models


@pytest.fixture(scope="module")
def owl_dir(tmp_path_factory):
    torch = pytest.importorskip("torch")
    pytest.importorskip("transformers")
    from transformers import CLIPTokenizer, Owlv2Config, Owlv2ForObjectDetection, Owlv2ImageProcessor, Owlv2Processor

    d = tmp_path_factory.mktemp("owlv2")
    # OWLv2 masks out text queries whose first token id is 0: the start token must not be id 0
    vocab = char_clip_vocab(first=("<|endoftext|>", "<|startoftext|>"))  # OWLv2 drops queries starting with id 0
    tok = CLIPTokenizer(vocab=vocab, merges=[], model_max_length=48)
    torch.manual_seed(0)
    cfg = Owlv2Config(
        text_config=dict(vocab_size=len(vocab), hidden_size=32, intermediate_size=64, num_hidden_layers=1, num_attention_heads=2,
                         max_position_embeddings=48, bos_token_id=1, eos_token_id=0, pad_token_id=0),
        vision_config=dict(hidden_size=32, intermediate_size=64, num_hidden_layers=1, num_attention_heads=2, image_size=64, patch_size=16),
        projection_dim=32,  # the class head maps image features to the text width
    )
    model = Owlv2ForObjectDetection(cfg).eval()
    # a random box head saturates the box sigmoid (boxes off the image): zero its last layer so
    # the boxes are the patch grid's cells (OWLv2's box bias)
    with torch.no_grad():
        model.box_head.dense2.weight.zero_()
        model.box_head.dense2.bias.zero_()
    model.save_pretrained(d)
    Owlv2Processor(image_processor=Owlv2ImageProcessor(size={"height": 64, "width": 64}), tokenizer=tok).save_pretrained(d)
    return str(d)


def _check_output(obs, out, vocab):
    assert len(out.frames) == len(obs.frames)
    n = 0
    ids_per_label: dict[str, set[int]] = {}
    for frame, src in zip(out.frames, obs.frames):
        assert frame.rgb is src.rgb and frame.camera is src.camera
        fids = [d.instance_id for d in frame.detections]
        assert len(set(fids)) == len(fids)
        for d in frame.detections:
            n += 1
            assert d.mask.shape == src.depth.shape and d.mask.dtype == bool
            assert d.label in vocab
            assert 0.0 <= d.confidence <= 1.0
            assert d.instance_id >= 0
            ids_per_label.setdefault(d.label, set()).add(d.instance_id)
    assert n > 0
    for src in obs.frames:
        assert src.detections == ()
    return ids_per_label


@pytest.mark.parametrize("detector, model_dir", [("Owlv2SamDetector", "owl_dir"), ("GroundingDinoSamDetector", "gdino_dir")])
def test_a_prompted_detector_detects(detector, model_dir, sam_dir, scene, request):
    import fgs_detectors.prompted as prompted

    obs, _ = scene
    det = getattr(prompted, detector)(labeller=None, detector_path=request.getfixturevalue(model_dir), sam_path=sam_dir,
                                      box_threshold=-1.0, max_detections=3)
    assert isinstance(det, Detector)
    out = det.detect(obs, VOCAB)
    _check_output(obs, out, VOCAB)
    assert all(len(f.detections) <= 3 for f in out.frames)


class TestOwlv2SamConformance(DetectorSuite):
    @pytest.fixture
    def component(self, owl_dir, sam_dir):
        from fgs_detectors.prompted import Owlv2SamDetector

        return Owlv2SamDetector(detector_path=owl_dir, sam_path=sam_dir, box_threshold=-1.0, max_detections=3)


def test_owlv2_sam_found_nothing(owl_dir, sam_dir, scene):
    from fgs_detectors.prompted import Owlv2SamDetector

    obs, _ = scene
    det = Owlv2SamDetector(detector_path=owl_dir, sam_path=sam_dir, box_threshold=1.0)
    with pytest.raises(DetectionError, match="found no 'apple', 'bowl'"):
        det.detect(obs, ["apple", "bowl"])
    with pytest.raises(DetectionError, match="vocabulary"):
        det.detect(obs, [])


@pytest.fixture(scope="module")
def gdino_dir(tmp_path_factory):
    torch = pytest.importorskip("torch")
    pytest.importorskip("transformers")
    import transformers

    if not hasattr(transformers, "GroundingDinoForObjectDetection"):
        pytest.skip("this transformers has no Grounding DINO")
    return _tiny_gdino(tmp_path_factory.mktemp("gdino"), torch, transformers)


def _tiny_gdino(d, torch, transformers):
    from transformers import (
        BertConfig,
        BertTokenizer,
        GroundingDinoConfig,
        GroundingDinoForObjectDetection,
        GroundingDinoImageProcessor,
        GroundingDinoProcessor,
    )

    words = ["[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]", ".", "apple", "bowl", "sponge", "a", "photo", "of", "thing"]
    (d / "vocab.txt").write_text("\n".join(words) + "\n")
    tok = BertTokenizer(vocab_file=str(d / "vocab.txt"), model_max_length=32)
    torch.manual_seed(0)
    cfg = GroundingDinoConfig(
        backbone_config=dict(model_type="swin", embed_dim=16, depths=[1, 1], num_heads=[1, 1], window_size=4, image_size=64,
                             out_features=["stage1", "stage2"], out_indices=[1, 2]),
        text_config=BertConfig(vocab_size=len(words), hidden_size=32, num_hidden_layers=1, num_attention_heads=2,
                               intermediate_size=64, max_position_embeddings=64).to_dict(),
        d_model=32, encoder_layers=1, decoder_layers=2, encoder_ffn_dim=64, decoder_ffn_dim=64, encoder_attention_heads=2,
        decoder_attention_heads=2, num_queries=10, num_feature_levels=2, encoder_n_points=2, decoder_n_points=2,
        max_text_len=32, use_timm_backbone=False, use_pretrained_backbone=False,
    )
    GroundingDinoForObjectDetection(cfg).eval().save_pretrained(d)
    GroundingDinoProcessor(image_processor=GroundingDinoImageProcessor(size={"shortest_edge": 64, "longest_edge": 96}),
                           tokenizer=tok).save_pretrained(d)
    return str(d)


def test_grounding_dino_sam_that_finds_nothing_says_so(gdino_dir, sam_dir, scene):
    from fgs_detectors.prompted import GroundingDinoSamDetector

    obs, _ = scene
    with pytest.raises(DetectionError, match="found no 'apple'"):
        GroundingDinoSamDetector(detector_path=gdino_dir, sam_path=sam_dir, box_threshold=1.0).detect(obs, ["apple"])


def test_grounding_dino_text(gdino_dir, sam_dir):
    from fgs_detectors.prompted import GroundingDinoSamDetector

    det = GroundingDinoSamDetector(detector_path=gdino_dir, sam_path=sam_dir)
    text, spans = det._text(["Apple", "bowl", "sponge"])
    assert text == "apple. bowl. sponge."
    assert [text[a:b] for a, b in spans] == ["apple", "bowl", "sponge"]
