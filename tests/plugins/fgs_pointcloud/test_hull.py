"""The visual hull of an object whose depth is mostly missing (a clear bottle): its masks fill it
in, the objects whose depth is whole do not change, and without the hull it is a few patches."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fgs_core.testing.frames import Shape, default_shapes, make_observation

BOTTLE = Shape("box", "bottle", (0.45, 0.12, 0.08), (0.06, 0.06, 0.16), (0.8, 0.86, 0.88))


def _observation(kept_above: float | None):
    """The default scene and a clear bottle whose depth is kept only above ``kept_above`` m
    (its opaque cap; None: nowhere)."""
    from fgs_core.geometry.points import backproject

    shapes = default_shapes() + [BOTTLE]
    obs, truth = make_observation(shapes)
    frames = []
    for frame, inst in zip(obs.frames, truth):
        depth = np.array(frame.depth)
        pts, pix = backproject(depth, frame.camera)
        z = np.full(depth.size, -1.0)
        z[pix] = pts[:, 2]
        cap = (z > kept_above).reshape(depth.shape) if kept_above is not None else np.zeros(depth.shape, bool)
        depth[(inst == len(shapes) - 1) & ~cap] = np.nan
        frames.append(dataclasses.replace(frame, depth=depth))
    return dataclasses.replace(obs, frames=tuple(frames))


def _corners_covered(points: np.ndarray, shape: Shape, tol: float) -> bool:
    c, s = np.asarray(shape.center), np.asarray(shape.size) / 2
    corners = np.array([c + s * (2 * np.array(sg) - 1) for sg in np.ndindex(2, 2, 2)])
    corners[:, 2] = np.maximum(corners[:, 2], 0.01)  # the table cuts the bottom
    d = np.linalg.norm(points[None, :, :] - corners[:, None, :], axis=2).min(axis=1)
    return bool(np.all(d <= tol))


def test_visual_hull_bounds_the_object_from_its_masks_alone():
    from fgs_pointcloud.hull import visual_hull

    obs = _observation(None)
    views = [(f.camera, np.asarray(f.depth, float), next(d.mask for d in f.detections if d.label == "bottle")) for f in obs.frames]
    pts = visual_hull(views, [0.15, -0.4, 0.006], [0.9, 0.4, 0.4], 0.004)
    assert _corners_covered(pts, BOTTLE, 0.012)  # never smaller than the object
    c, s = np.asarray(BOTTLE.center), np.asarray(BOTTLE.size) / 2
    assert np.all(pts.min(axis=0)[:2] > (c - s - 0.05)[:2]) and np.all(pts.max(axis=0) < c + s + 0.06)  # and bounded


@pytest.mark.parametrize("share, filled", [(0.5, True), (0.0, False)])
def test_a_bottle_without_depth_is_filled_by_its_hull(share, filled):
    from fgs_pointcloud.builder import PointCloudRepresentation

    obs = _observation(0.13)
    scene = PointCloudRepresentation(text_encoder="hash", hull_max_depth_share=share).build(obs)
    bottle = [o for o in scene.objects if o.label == "bottle"]
    assert len(bottle) == 1
    assert _corners_covered(np.asarray(bottle[0].points), BOTTLE, 0.012) == filled


def test_objects_with_their_depth_are_not_changed_by_it():
    from fgs_pointcloud.builder import PointCloudRepresentation

    obs, _ = make_observation(seed=1)
    on, off = (PointCloudRepresentation(text_encoder="hash", hull_max_depth_share=s).build(obs) for s in (0.5, 0.0))
    assert [(o.id, len(o.points)) for o in on.objects] == [(o.id, len(o.points)) for o in off.objects]
