"""Unnamed objects get distinct labels in the point cloud: the case where two pieces of one
class-agnostic instance (``object_1``, each piece masked in a different view) and a cluster
no detection saw came out as ``object_1_0``, ``object_1_1`` and ``object``."""

from __future__ import annotations

import dataclasses

import numpy as np

from fgs_core.testing.frames import Shape, make_observation
from fgs_core.types import Detection
from fgs_pointcloud.builder import PointCloudRepresentation


def _observation():
    shapes = [
        Shape("sphere", "a", (0.40, -0.15, 0.04), (0.04,), (0.85, 0.1, 0.1)),
        Shape("sphere", "b", (0.62, 0.15, 0.04), (0.04,), (0.85, 0.1, 0.1)),
        Shape("box", "c", (0.62, -0.15, 0.02), (0.07, 0.06, 0.04), (0.95, 0.85, 0.2)),
        Shape("box", "d", (0.40, 0.15, 0.02), (0.07, 0.06, 0.04), (0.2, 0.4, 0.85)),
    ]
    obs, truth = make_observation(shapes=shapes, with_detections=False)
    frames = []
    for fi, (f, t) in enumerate(zip(obs.frames, truth)):
        dets = [Detection(mask=t == 3, label="object_0", confidence=0.5, instance_id=0)]  # d: one whole instance
        # a and b: one instance of the detector, a masked in the even views, b in the odd ones
        dets.append(Detection(mask=t == (0 if fi % 2 == 0 else 1), label="object_1", confidence=0.5, instance_id=1))
        frames.append(dataclasses.replace(f, detections=tuple(d for d in dets if d.mask.any())))  # c: no mask anywhere
    return dataclasses.replace(obs, frames=tuple(frames))


def test_unnamed_objects_get_distinct_stable_labels():
    scene = PointCloudRepresentation(text_encoder="hash").build(_observation())
    labels = sorted(o.label for o in scene.objects)
    assert len(scene.objects) == 4, [(o.id, o.label) for o in scene.objects]
    assert len(set(labels)) == 4, labels  # no two share a label, none is the bare "object"
    assert all(lab.startswith("object_") and lab[7:].isdigit() for lab in labels), labels
    assert [o.id for o in scene.objects] == [o.label for o in scene.objects]  # an unnamed object's id is its label
    by_label = {o.label: o for o in scene.objects}
    # the detector's whole instance keeps its label; the larger piece of object_1 keeps object_1
    assert np.linalg.norm(by_label["object_0"].points.mean(axis=0)[:2] - (0.40, 0.15)) < 0.03
    assert "object_1" in by_label
    again = PointCloudRepresentation(text_encoder="hash").build(_observation())
    assert [(o.id, o.label) for o in again.objects] == [(o.id, o.label) for o in scene.objects]  # stable
