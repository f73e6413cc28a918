"""detector=sam_auto: the objects-not-parts rule and the merging across views on masks made by
hand (a random model's masks are arbitrary), and the real loading and mask generation with a
tiny randomly initialised SAM saved to a temporary directory (no accuracy claimed)."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.errors import ConfigError, DetectionError
from fgs_core.interfaces import Detector
from fgs_core.testing import DetectorSuite
from fgs_core.testing.frames import default_shapes, make_observation
from fgs_core.types import UNNAMED_PREFIX

VOCAB = ["apple", "bowl", "sponge"]


@pytest.fixture(scope="module")
def scene():
    return make_observation(with_detections=False)


def _detector(sam_dir, **kw):
    from fgs_detectors.sam_auto import SamAutoDetector

    return SamAutoDetector(model_path=sam_dir, **kw)


# --------------------------------------------------------------------------- the rule on one frame
def _disk(shape, c, r):
    v, u = np.mgrid[: shape[0], : shape[1]]
    return (u - c[0]) ** 2 + (v - c[1]) ** 2 <= r * r


def test_separate_from():
    from fgs_detectors.sam_auto import separate_from

    shape = (60, 80)
    depth = np.full(shape, 0.8)
    outer = _disk(shape, (40, 30), 20)
    inner = _disk(shape, (40, 30), 8)
    # the same surface: a part (a printed label)
    assert not separate_from(inner, outer & ~inner, depth, 0.015, 0.5)
    # standing 5 cm nearer the camera than what surrounds it: an object in/on the other
    d2 = np.where(inner, 0.75, depth)
    assert separate_from(inner, outer & ~inner, d2, 0.015, 0.5)
    # a step along a third of the border only: still a part at share 0.5, separate at 0.25
    d3 = depth.copy()
    v, u = np.mgrid[: shape[0], : shape[1]]
    d3[inner & (u < 37)] = 0.75
    assert not separate_from(inner, outer & ~inner, d3, 0.015, 0.5)
    assert separate_from(inner, outer & ~inner, d3, 0.015, 0.25)
    # touching nowhere: an object of its own; a border without depth: a part
    island = _disk(shape, (10, 10), 4)
    assert separate_from(island, outer, depth, 0.015, 0.5)
    assert not separate_from(inner, outer & ~inner, np.zeros(shape), 0.015, 0.5)


def test_objects_not_parts():
    from fgs_detectors.sam_auto import objects_not_parts

    shape = (60, 80)
    bowl = _disk(shape, (25, 30), 18)
    apple = _disk(shape, (25, 30), 7)
    label = _disk(shape, (62, 30), 5)
    box = _disk(shape, (62, 30), 12)
    depth = np.full(shape, 0.8)
    depth[apple] = 0.74  # the apple stands in the bowl
    near_dup = box & ~_disk(shape, (62, 18), 2)  # SAM's second mask of the box
    pair = bowl | box  # a mask of two objects
    masks = [bowl, apple, label, box, near_dup, pair]
    kept = dict(objects_not_parts(masks, depth, 0.8, 0.015, 0.5, min_px=10))
    assert sorted(kept) == [0, 1, 3], sorted(kept)  # bowl, apple, box; no label, duplicate or pair
    assert np.array_equal(kept[1], apple)
    assert np.array_equal(kept[0], bowl & ~apple)  # the apple cut out of the bowl
    assert np.array_equal(kept[3], box)
    # the kept masks of one frame are disjoint
    total = np.sum(list(kept.values()), axis=0)
    assert total.max() == 1
    # two partly overlapping objects (neither within the other): the shared pixels go to neither
    a, b = _disk(shape, (30, 30), 10), _disk(shape, (45, 30), 10)
    kept = dict(objects_not_parts([a, b], np.full(shape, 0.8), 0.8, 0.015, 0.5, min_px=10))
    assert sorted(kept) == [0, 1] and not (kept[0] & kept[1]).any()
    assert np.array_equal(kept[0] | kept[1], (a | b) & ~(a & b))


def test_merge_views():
    from fgs_detectors.sam_auto import merge_views

    rng = np.random.default_rng(0)
    cube = rng.uniform(-0.03, 0.03, (400, 3)) + [0.5, 0.0, 0.05]
    other = rng.uniform(-0.03, 0.03, (400, 3)) + [0.5, 0.065, 0.05]  # touching the cube's side
    front, back = cube[cube[:, 0] < 0.51], cube[cube[:, 0] > 0.49]  # two views of the cube, sharing a band
    pts = [front, other, back, other[::2] + 0.001]
    ids = merge_views(pts, [0, 0, 1, 1], 2, radius=0.01, share=0.3, distance=0.03)
    assert ids[0][0] == ids[1][0] and ids[0][1] == ids[1][1] and ids[0][0] != ids[0][1]
    # one frame's masks never join, however close
    ids = merge_views([cube, cube], [0, 0], 1, radius=0.01, share=0.3, distance=0.03)
    assert ids == [[0, 1]]
    # nothing shared and far apart: two instances
    ids = merge_views([cube, cube + [0.2, 0, 0]], [0, 1], 2, radius=0.01, share=0.3, distance=0.03)
    assert ids == [[0], [1]]


# --------------------------------------------------------------------------- lifting and merging, hand-made masks
def test_segment_masks_true_and_bad_masks(sam_dir, scene):
    obs, truth = scene
    det = _detector(sam_dir)
    per_frame = []
    for t in truth:
        H, W = t.shape
        ms = [t == i for i in range(3)]
        ms.append(t == -1)  # the table
        ms.append(np.ones((H, W), bool))  # the whole image
        ms.append((t == 0) | (t == 2))  # a mask of two objects
        rows = np.flatnonzero((t == 2).any(axis=1))
        half = (t == 2) & (np.arange(H)[:, None] < rows.mean())  # a part of the sponge's face
        ms.append(half)
        stripe = np.zeros((H, W), bool)
        stripe[:3, :] = True  # a sliver of table along the border
        ms.append(stripe)
        per_frame.append(ms)
    seg = det.segment_masks(obs, per_frame)
    assert len(seg.instances) == 3
    # one instance per object, the same in every frame, ordered by x: apple, bowl, sponge
    for k, inst in enumerate(seg.instances):
        assert inst.id == k
        for fi, t in enumerate(truth):
            true = t == k
            if not true.any():
                continue
            m = inst.masks[fi]
            assert m is not None, (k, fi)
            iou = (m & true).sum() / (m | true).sum()
            assert iou > 0.9, (k, fi, iou)
        shape = default_shapes()[k]
        assert np.mean(shape.contains(inst.points, tol=0.005)) > 0.98, "points of the table or another object lifted into it"
    assert abs(float(seg.table_point[2])) < 0.005 and seg.table_normal[2] > 0.99

    out = _named(det, obs, seg)
    labels = {d.instance_id: d.label for f in out.frames for d in f.detections}
    assert labels == {0: "object_0", 1: "object_1", 2: "object_2"}


def _named(det, obs, seg):
    from fgs_detectors.geometric import label_instances

    return label_instances(obs, seg.instances, VOCAB, det.labeller, det.cfg.min_label_score, det.cfg.unnamed_confidence)


def test_segment_masks_named_by_a_labeller(sam_dir, scene):
    """A labeller names sam_auto's instances as it names geometric's (same ObjectInstances)."""
    obs, truth = scene
    shapes = default_shapes()

    class NearestShape:  # names an instance after the shape nearest its centroid
        def label(self, obs, instances, vocabulary):
            out = []
            for inst in instances:
                c = inst.points.mean(axis=0)
                s = min(shapes, key=lambda s: np.linalg.norm(np.asarray(s.center[:2]) - c[:2]))
                out.append({s.label: 0.9} if s.label != "bowl" else {})
            return out

    det = _detector(sam_dir, labeller=NearestShape())
    seg = det.segment_masks(obs, [[t == i for i in range(3)] for t in truth])
    out = _named(det, obs, seg)
    labels = {d.instance_id: d.label for f in out.frames for d in f.detections}
    assert labels == {0: "apple", 1: "object_1", 2: "sponge"}


# --------------------------------------------------------------------------- the real model
def test_detect_with_tiny_sam(sam_dir, scene):
    obs, _ = scene
    # a random model's masks are arbitrary (here one mask of most of the image, table and all): let the
    # filters pass it (no share, no fixture test) to reach the 3D steps
    det = _detector(sam_dir, points_per_side=4, points_per_batch=8, pred_iou_thresh=-1e9, stability_score_thresh=-1.0,
                    max_mask_share=1.0, min_object_share=0.0, fixture_points=10**9)
    assert isinstance(det, Detector)
    masks, scores = det.frame_masks(obs.frames[0].rgb)
    assert masks.dtype == bool and masks.shape[1:] == obs.frames[0].depth.shape and len(masks) == len(scores) >= 1
    assert np.all((scores >= 0) & (scores <= 1)) and np.all(np.diff(scores) <= 0)
    out = det.detect(obs, VOCAB)
    assert len(out.frames) == len(obs.frames)
    n = 0
    for frame, src in zip(out.frames, obs.frames):
        assert frame.rgb is src.rgb and frame.camera is src.camera and src.detections == ()
        ids = [d.instance_id for d in frame.detections]
        assert len(ids) == len(set(ids)) and all(i >= 0 for i in ids)
        for d in frame.detections:
            n += 1
            assert d.mask.shape == src.depth.shape and d.mask.dtype == bool and d.mask.any()
            assert d.label == f"{UNNAMED_PREFIX}{d.instance_id}" and 0.0 <= d.confidence <= 1.0
    assert n > 0
    seg = det.last_segmentation
    assert {i.id for i in seg.instances} == {d.instance_id for f in out.frames for d in f.detections}
    assert "sam_s" in seg.timings_s
    # the default thresholds keep none of a random model's masks: one line saying which to lower
    with pytest.raises(DetectionError, match=r"found no object in 4 frame\(s\): SAM gave no mask above pred_iou_thresh=0.88"):
        _detector(sam_dir, points_per_side=4, points_per_batch=8).detect(obs, VOCAB)
    # masks, but none above the table (all of it filtered as too large)
    with pytest.raises(DetectionError, match=r"of SAM's \d+ masks 0 passed the size"):
        _detector(sam_dir, points_per_side=4, points_per_batch=8, pred_iou_thresh=-1e9, stability_score_thresh=-1.0).detect(obs, VOCAB)


def test_detect_named_by_clip(sam_dir, scene, tmp_path):
    pytest.importorskip("tokenizers")
    from fgs_core.testing.tiny_models import save_tiny_clip
    from fgs_detectors.clip_labeller import ClipLabeller

    obs, _ = scene
    save_tiny_clip(tmp_path / "clip")
    det = _detector(sam_dir, labeller=ClipLabeller(model_path=str(tmp_path / "clip")), points_per_side=4, points_per_batch=16,
                    pred_iou_thresh=-1e9, stability_score_thresh=-1.0, max_mask_share=1.0, min_object_share=0.0, fixture_points=10**9, min_label_score=0.0)
    out = det.detect(obs, VOCAB)
    labels = {d.label for f in out.frames for d in f.detections}
    assert labels and labels <= set(VOCAB)


class TestSamAutoConformance(DetectorSuite):
    @pytest.fixture
    def component(self, sam_dir):
        return _detector(sam_dir, points_per_side=4, points_per_batch=16, pred_iou_thresh=-1e9, stability_score_thresh=-1.0,
                         max_mask_share=1.0, min_object_share=0.0, fixture_points=10**9)


# --------------------------------------------------------------------------- options and errors
def test_missing_model(tmp_path):
    from fgs_detectors.sam_auto import SamAutoDetector

    with pytest.raises(ConfigError) as e:
        SamAutoDetector()
    msg = str(e.value)
    assert "detector=sam_auto needs detector.model_path" in msg and "forecast-gs[vision]" in msg and "\n" not in msg
    missing = tmp_path / "nothing_here"
    with pytest.raises(ConfigError) as e:
        SamAutoDetector(model_path=str(missing))
    msg = str(e.value)
    assert str(missing) in msg and "detector.local_files_only=false" in msg
    with pytest.raises(ConfigError, match="points_per_side"):
        SamAutoDetector(model_path=str(missing), points_per_side=0)
    with pytest.raises(ConfigError, match="unknown option"):
        SamAutoDetector(model_path=str(missing), points_per_sid=8)
