"""The detection stage (fgs_core.app.detection): which frames a detector fills, its vocabulary,
the record it leaves, and the errors when a run has maskless frames and no detector."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fgs_core.app.detection import detection_vocabulary, frames_needing_detection, run_detection
from fgs_core.errors import ConfigError, ObservationError
from fgs_core.testing.frames import make_observation
from fgs_core.types import Detection


class _BoxDetector:
    """Puts one fixed square mask, labelled by the vocabulary's first word, into every frame."""

    def __init__(self):
        self.calls = []

    def detect(self, obs, vocabulary):
        self.calls.append(list(vocabulary))
        frames = []
        for f in obs.frames:
            m = np.zeros(f.depth.shape, bool)
            m[10:20, 10:20] = True
            frames.append(dataclasses.replace(f, detections=(Detection(mask=m, label=vocabulary[0], confidence=0.8, instance_id=0),)))
        return dataclasses.replace(obs, frames=tuple(frames))


def _mixed_observation():
    """Frame 0 keeps the detections it came with; the others have none."""
    with_masks, _ = make_observation()
    without, _ = make_observation(with_detections=False)
    return dataclasses.replace(without, frames=(with_masks.frames[0],) + without.frames[1:])


def test_only_frames_without_detections_are_filled_unless_told():
    obs = _mixed_observation()
    assert frames_needing_detection(obs) == [1, 2, 3]
    assert frames_needing_detection(obs, replace_existing=True) == [0, 1, 2, 3]
    det = _BoxDetector()
    out, record = run_detection(obs, det, "put the apple in the bowl", nouns=["apple", "bowl"], detector_name="box")
    assert out.frames[0].detections == obs.frames[0].detections  # kept
    assert all(len(f.detections) == 1 and f.detections[0].label == "apple" for f in out.frames[1:])
    assert [r["frame"] for r in record["frames"]] == [1, 2, 3] and record["detector"] == "box"
    assert record["instances"] == 1 and record["unnamed"] == []
    assert all(f.detections == () for f in obs.frames[1:])  # the input is untouched


def test_nothing_to_fill_runs_no_detector():
    obs, _ = make_observation()
    det = _BoxDetector()
    out, record = run_detection(obs, det, "put the apple in the bowl")
    assert out is obs and record is None and det.calls == []


def test_vocabulary_joins_nouns_labels_and_the_observations_names_without_repeats():
    obs, _ = make_observation(with_detections=False)
    obs = dataclasses.replace(obs, metadata={"vocabulary": ["apple", "Bowl"], "synonyms": {"apple": ["red apple", "fruit"]}})
    words = detection_vocabulary(obs, "put the apple in the bowl", nouns=["apple", "bowl"], labels=["  Mug "])
    assert words == ["apple", "bowl", "mug", "red apple", "fruit"]


def test_maskless_frames_without_a_detector_name_the_options_when_features_need_masks():
    obs, _ = make_observation(with_detections=False)
    with pytest.raises(ConfigError, match=r"detector=<name> \(installed: geometric, owlv2_sam\)"):
        run_detection(obs, None, "x", needs_detections=True, available=["geometric", "owlv2_sam"])
    out, record = run_detection(obs, None, "x", needs_detections=False)  # clustering without labels
    assert out is obs and record is None


def test_a_detector_that_loses_frames_is_refused():
    obs, _ = make_observation(with_detections=False)

    class Lossy:
        def detect(self, obs, vocabulary):
            return dataclasses.replace(obs, frames=obs.frames[:1])

    with pytest.raises(ObservationError, match="1 frames for an observation of 4"):
        run_detection(obs, Lossy(), "put the apple in the bowl", nouns=["apple"])
