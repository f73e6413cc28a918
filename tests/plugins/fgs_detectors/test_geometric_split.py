"""detector=geometric with ``crease_split``: stacked and touching objects of one colour come
apart at their concave crease, while a textured box, a low-contrast bowl and a bowl of noisy
colour stay whole, on synthetic frames with depth noise."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fgs_core.errors import ConfigError
from fgs_core.testing.frames import TABLE_COLOR, Shape, make_observation
from fgs_detectors.evaluation import match_shapes
from fgs_detectors.geometric import GeometricDetector, _neighbour_pairs, _valley_depth

NOISE = 0.002  # depth noise, metres at 1 m (times depth squared): about 1 mm at the objects


def _found(seg, truth, n_shapes):
    """Per shape, how many instances it covers for the most part, and the instances matching none."""
    found, extras = match_shapes(seg.instances, truth, n_shapes)
    return [len(f) for f in found], len(extras)


def _segment(shapes, seed=0, paint=None, **options):
    obs, truth = make_observation(shapes, seed=seed, depth_noise=NOISE, dropout=0.01, with_detections=False)
    if paint is not None:
        obs = dataclasses.replace(obs, frames=tuple(dataclasses.replace(f, rgb=paint(f.rgb, t)) for f, t in zip(obs.frames, truth)))
    seg = GeometricDetector(crease_split=True, **options).segment(obs)
    return _found(seg, truth, len(shapes))


@pytest.mark.parametrize("seed", [0, 1])
def test_a_can_standing_on_a_tin_of_about_its_colour_comes_apart(seed):
    shapes = [
        Shape("box", "tin", (0.5, 0.0, 0.02), (0.12, 0.12, 0.04), (0.8, 0.2, 0.2)),
        Shape("box", "can", (0.5, 0.0, 0.08), (0.05, 0.05, 0.08), (0.75, 0.25, 0.2)),
    ]
    assert _segment(shapes, seed) == ([1, 1], 0)


@pytest.mark.parametrize(
    "shapes",
    [
        [  # two boxes of one colour, 2 mm apart, the taller one set back
            Shape("box", "a", (0.5, -0.031, 0.025), (0.06, 0.06, 0.05), (0.2, 0.4, 0.85)),
            Shape("box", "b", (0.52, 0.031, 0.045), (0.06, 0.06, 0.09), (0.2, 0.4, 0.85)),
        ],
        [  # two red balls touching
            Shape("sphere", "a", (0.5, -0.0405, 0.04), (0.04,), (0.85, 0.1, 0.1)),
            Shape("sphere", "b", (0.5, 0.0405, 0.04), (0.04,), (0.85, 0.1, 0.1)),
        ],
        [  # a ball in a bowl of its colour, standing above the rim
            Shape("bowl", "bowl", (0.5, 0.0, 0.0), (0.09, 0.055), (0.2, 0.7, 0.6)),
            Shape("sphere", "ball", (0.5, 0.0, 0.035), (0.03,), (0.2, 0.7, 0.6)),
        ],
    ],
    ids=["boxes", "balls", "ball_in_bowl"],
)
def test_touching_objects_of_one_colour_come_apart(shapes):
    assert _segment(shapes) == ([1, 1], 0)


def test_two_balls_of_one_colour_come_apart_at_their_footprints_waist():
    shapes = [
        Shape("sphere", "a", (0.5, -0.0405, 0.04), (0.04,), (0.85, 0.1, 0.1)),
        Shape("sphere", "b", (0.5, 0.0405, 0.04), (0.04,), (0.85, 0.1, 0.1)),
    ]
    obs, truth = make_observation(shapes, depth_noise=NOISE, with_detections=False)
    assert _found(GeometricDetector().segment(obs), truth, 2) == ([1, 1], 0)  # the default: split at the waist
    # colour alone (no height or waist split) leaves them one instance
    assert _found(GeometricDetector(height_split=False).segment(obs), truth, 2) == ([0, 1], 0)


def _stripes(rgb, truth):
    """Green diagonal stripes printed over the white box (shape 0)."""
    rgb = rgb.copy()
    v, u = np.mgrid[0 : rgb.shape[0], 0 : rgb.shape[1]]
    m = (truth == 0) & (((u + v) // 6) % 2 == 0)
    rgb[m] = (rgb[m] * 0.25 + np.array([20, 200, 60]) * 0.75).astype(np.uint8)
    return rgb


@pytest.mark.parametrize("seed", [0, 1])
def test_a_printed_box_stays_one(seed):
    shapes = [Shape("box", "box", (0.5, 0.0, 0.05), (0.14, 0.08, 0.10), (0.9, 0.9, 0.9))]
    assert _segment(shapes, seed, paint=_stripes) == ([1], 0)


def test_a_bowl_of_the_tables_colour_stays_one():
    shapes = [Shape("bowl", "bowl", (0.5, 0.0, 0.0), (0.09, 0.055), tuple(np.array(TABLE_COLOR) * 1.05))]
    assert _segment(shapes) == ([1], 0)


def test_a_bowl_whose_colour_is_all_noise_is_kept():
    """Every voxel of the bowl mixes colours (its pixels are random): no coloured piece holds it.
    The default drops it; with the option it is a piece by geometry."""
    shapes = [
        Shape("bowl", "bowl", (0.5, 0.0, 0.0), (0.09, 0.055), (0.92, 0.92, 0.92)),
        Shape("sphere", "apple", (0.4, -0.15, 0.04), (0.04,), (0.85, 0.1, 0.1)),
    ]
    rng = np.random.default_rng(0)

    def noisy(rgb, truth):
        out = rgb.astype(float)
        m = truth == 0
        out[m] = np.clip(out[m] * rng.uniform(0.3, 1.0, (m.sum(), 1)) + rng.normal(0, 40, (m.sum(), 3)), 0, 255)
        return out.astype(np.uint8)

    assert _segment(shapes, paint=noisy) == ([1, 1], 0)


def test_the_valley_depth_is_positive_in_a_crease_and_not_on_a_plane():
    # an L of voxels: a floor (z = 0) meeting a wall (y = 0), seen from +y +z
    g = np.arange(12)
    floor = np.array([(x, y, 0) for x in g for y in g])
    wall = np.array([(x, 0, z) for x in g for z in g[1:]])
    coords = np.concatenate([floor, wall])
    centres = coords * 0.004
    view = np.tile([0.0, 1.0, 1.0], (len(coords), 1))
    depth = _valley_depth(len(coords), coords, centres, view)
    crease = (coords[:, 1] <= 1) & (coords[:, 2] <= 1) & (coords[:, 0] >= 3) & (coords[:, 0] <= 8)
    plane = (coords[:, 2] == 0) & (coords[:, 1] >= 5) & (coords[:, 1] <= 8) & (coords[:, 0] >= 3) & (coords[:, 0] <= 8)
    assert depth[crease].min() > 0.0012
    assert np.abs(depth[plane]).max() < 1e-6
    assert len(_neighbour_pairs(coords, radius=2)[0]) > len(_neighbour_pairs(coords)[0])


def test_bad_split_options_are_refused():
    for bad in ({"crease_depth": 0}, {"crease_share": -1}, {"depth_step": 0}, {"crease_grow": -1}, {"bend_cos": 2.0}, {"convex_share": -0.1}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            GeometricDetector(**bad)
