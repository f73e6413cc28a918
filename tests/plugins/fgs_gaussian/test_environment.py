"""The environment map: colours by world direction, filled from samples, looked up smoothly."""

from __future__ import annotations

import numpy as np

from fgs_gaussian.environment import EnvironmentMap, pixel_directions
from fgs_gaussian.synthetic import look_at


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_sky_above_floor_below():
    rng = np.random.default_rng(0)
    d = _unit(rng.normal(size=(20000, 3)))
    col = np.where(d[:, 2:] > 0, [1.0, 1.0, 1.0], [0.2, 0.2, 0.25])
    env = EnvironmentMap.from_samples(d, col, np.ones(len(d)), fallback=[0.5, 0.5, 0.5], bin_deg=2.0)
    got = env.lookup(_unit([[0.3, 0.1, 0.8], [0.5, -0.2, -0.6], [-1.0, 0.0, 0.3]]))
    np.testing.assert_allclose(got, [[1, 1, 1], [0.2, 0.2, 0.25], [1, 1, 1]], atol=1e-6)


def test_unseen_directions_take_the_nearest_seen_colour_and_no_samples_the_fallback():
    d = _unit([[1.0, 0.0, 0.0]] * 10)
    env = EnvironmentMap.from_samples(d, np.tile([0.9, 0.1, 0.1], (10, 1)), np.ones(10), fallback=[0.0, 0.0, 0.0])
    np.testing.assert_allclose(env.lookup(_unit([[0.0, 1.0, 0.2]])), [[0.9, 0.1, 0.1]], atol=1e-6)
    empty = EnvironmentMap.from_samples(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), fallback=[0.3, 0.4, 0.5])
    np.testing.assert_allclose(empty.lookup(_unit([[0.0, 0.0, 1.0]])), [[0.3, 0.4, 0.5]], atol=1e-6)


def test_weights_average_the_samples_of_a_bin():
    d = _unit([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    env = EnvironmentMap.from_samples(d, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], [3.0, 1.0], fallback=[0, 0, 0], bin_deg=10.0)
    np.testing.assert_allclose(env.colors[9, 18], [0.75, 0.0, 0.25], atol=1e-6)


def test_pixel_directions_point_along_the_optical_axis_at_the_principal_point():
    cam = look_at("c", eye=[0.0, 0.0, 1.0], target=[1.0, 0.0, 1.0], width=65, height=49, fov_deg=60.0)
    d = pixel_directions(cam)
    assert d.shape == (49, 65, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-9)
    K = np.asarray(cam.K)
    np.testing.assert_allclose(d[int(round(K[1, 2])), int(round(K[0, 2]))], [1.0, 0.0, 0.0], atol=0.02)
    assert d[0, 32, 2] > 0 > d[48, 32, 2]  # the image's top row looks up (OpenCV: y down)


def test_an_input_view_gets_its_own_background_back_and_a_new_view_the_map():
    from fgs_gaussian.environment import ViewBackground

    cam = look_at("c", eye=[0.0, 0.0, 1.0], target=[1.0, 0.0, 1.0], width=40, height=30, fov_deg=60.0)
    rng = np.random.default_rng(1)
    colors = rng.uniform(size=(30, 40, 3)).astype(np.float32)
    valid = np.ones((30, 40), bool)
    valid[:, :10] = False  # covered by Gaussians in this view: the map answers there
    env = EnvironmentMap(np.full((180, 360, 3), 0.25, np.float32), views=(ViewBackground(cam, colors, valid),))
    out = env.render(cam)
    np.testing.assert_allclose(out[:, 12:], colors[:, 12:], atol=1e-5)
    np.testing.assert_allclose(out[:, :9], 0.25, atol=1e-6)
    away = look_at("d", eye=[0.0, 0.0, 1.0], target=[-1.0, 0.0, 1.0], width=40, height=30, fov_deg=60.0)
    np.testing.assert_allclose(env.render(away), 0.25, atol=1e-6)  # looking the other way: nothing of the view
