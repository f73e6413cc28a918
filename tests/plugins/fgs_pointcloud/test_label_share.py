"""A cluster whose points mostly carry no label stays unnamed: a fringe beside the apple that
a few mask pixels touched was named "apple" and made "the apple" match two objects."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fgs_core.testing.frames import Shape, make_observation
from fgs_core.types import Detection
from fgs_pointcloud.builder import PointCloudRepresentation


def _observation():
    shapes = [
        Shape("sphere", "apple", (0.45, -0.1, 0.04), (0.04,), (0.85, 0.1, 0.1)),
        Shape("box", "fringe", (0.45, 0.05, 0.015), (0.03, 0.03, 0.03), (0.5, 0.5, 0.5)),
    ]
    obs, truth = make_observation(shapes=shapes, with_detections=False)
    frames = []
    for f, t in zip(obs.frames, truth):
        mask = t == 0
        fringe = np.argwhere(t == 1)
        mask[tuple(fringe[:: max(len(fringe) // 3, 1)][:3].T)] = True  # three of its pixels bled into the apple's mask
        frames.append(dataclasses.replace(f, detections=(Detection(mask=mask, label="apple", confidence=1.0),)))
    return dataclasses.replace(obs, frames=tuple(frames))


@pytest.mark.parametrize("share, named", [(0.1, ["apple"]), (0.0, ["apple", "apple"])])
def test_a_cluster_mostly_outside_every_mask_is_not_named(share, named):
    scene = PointCloudRepresentation(text_encoder="hash", min_label_share=share).build(_observation())
    assert sorted(o.label for o in scene.objects if o.label == "apple") == named, [(o.id, o.label) for o in scene.objects]
    assert len(scene.objects) == 2  # the fringe stays an object (an obstacle), unnamed when named is one


def _records():
    """Voxel centres and records (label, x, y, members, scores): a tray's rim (walls 3 cm high
    round a 20 x 17 cm footprint), its bed (1.2 cm high, inside the rim, apart from it) and a
    second tray of like size beside it."""
    rng = np.random.default_rng(0)
    rim = np.c_[rng.uniform(0.4, 0.6, 400), rng.choice([-0.085, 0.085], 400), rng.uniform(0.006, 0.03, 400)]
    rim = np.r_[rim, np.c_[rng.choice([0.4, 0.6], 400), rng.uniform(-0.085, 0.085, 400), rng.uniform(0.006, 0.03, 400)]]
    bed = np.c_[rng.uniform(0.43, 0.57, 150), rng.uniform(-0.06, 0.06, 150), rng.uniform(0.008, 0.012, 150)]
    other = rim + [0.3, 0.0, 0.0]
    centers = np.r_[rim, bed, other]
    idx = np.split(np.arange(len(centers)), [len(rim), len(rim) + len(bed)])
    return centers, [("tray", 0.5, 0.0, idx[0], {"tray": 1.0}), ("tray", 0.5, 0.0, idx[1], {"tray": 1.0}),
                     ("tray", 0.8, 0.0, idx[2], {"tray": 1.0})]


@pytest.mark.parametrize("share, trays", [(0.6, 2), (0.0, 3)])
def test_a_piece_within_a_same_named_objects_footprint_joins_it(share, trays):
    from fgs_pointcloud.builder import _merge_within_footprint

    centers, records = _records()
    out = _merge_within_footprint(records, centers, share)
    assert len(out) == trays  # the bed joins its rim; the tray beside it stays a tray of its own
    if share:
        assert sorted(len(r[3]) for r in out) == [800, 950]
