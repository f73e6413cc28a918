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
