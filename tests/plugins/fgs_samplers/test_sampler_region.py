"""Region samplers: the conformance suite, determinism by seed, candidates in the region."""

import math

import numpy as np
import pytest

from fgs_core.errors import ConfigError
from fgs_core.geometry.placement import object_geometry, polygon_signed_distance
from fgs_core.testing import scenes
from fgs_core.testing.suites import SamplerSuite
from fgs_core.types import Relation, Scene, SceneObject, TaskSpec
from fgs_samplers.samplers import GridSampler, SobolSampler, UniformSampler

SAMPLERS = [UniformSampler, SobolSampler, GridSampler]


class TestSamplerSuite(SamplerSuite):
    @pytest.fixture(params=SAMPLERS, ids=lambda c: c.__name__)
    def component(self, request):
        return request.param()


def _task(kind, ref="bowl_0", **params):
    return TaskSpec("t", "apple_0", (ref,), (Relation(kind, "apple_0", ref, params),))


def _centroids(scene, cands):
    c = scene.object("apple_0").centroid
    return np.array([x.T[:3, :3] @ c + x.T[:3, 3] for x in cands])


@pytest.mark.parametrize("cls", SAMPLERS)
def test_inside_candidates_lie_in_the_container_and_rest_on_its_floor(cls):
    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    cands = cls().sample(scene, task, 64, np.random.default_rng(0))
    surf = scene.object("bowl_0").supports[0]
    p = _centroids(scene, cands)
    apple = object_geometry(scene.object("apple_0"), scene.table_height)
    sd = polygon_signed_distance(surf.polygon, p[:, :2])
    assert np.all(sd <= -0.5 * apple.radius)  # the footprint clears the walls
    bottoms = p[:, 2] - apple.below
    assert np.allclose(bottoms, surf.height)  # the forecast rests on the floor ...
    assert all(c.provenance["release_m"] == 0.005 for c in cands)  # ... and is let go 5 mm above it
    assert np.allclose([c.release_transform()[2, 3] - c.T[2, 3] for c in cands], 0.005)
    yaws = np.array([math.atan2(x.T[1, 0], x.T[0, 0]) for x in cands])
    assert yaws.std() > 0.5  # yaw varies


@pytest.mark.parametrize("cls", [UniformSampler, SobolSampler])
def test_same_seed_same_different_seed_different(cls):
    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    a = cls().sample(scene, task, 20, np.random.default_rng(5))
    b = cls().sample(scene, task, 20, np.random.default_rng(5))
    c = cls().sample(scene, task, 20, np.random.default_rng(6))
    assert all(np.array_equal(x.T, y.T) for x, y in zip(a, b))
    assert not np.allclose(np.stack([x.T for x in a]), np.stack([x.T for x in c]))


def test_grid_without_offset_is_deterministic_and_spread():
    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    s = GridSampler(random_offset=False, yaw_steps=4)
    a = s.sample(scene, task, 40, np.random.default_rng(1))
    b = s.sample(scene, task, 40, np.random.default_rng(2))
    assert s.deterministic and all(np.array_equal(x.T, y.T) for x, y in zip(a, b))
    xy = np.unique(np.round(_centroids(scene, a)[:, :2], 6), axis=0)
    assert len(xy) == 10  # 40 candidates = 10 lattice points x 4 yaws


def test_rotation_is_about_the_object_centroid():
    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    cands = UniformSampler().sample(scene, task, 8, np.random.default_rng(0))
    for c, p in zip(cands, _centroids(scene, cands)):
        assert np.allclose(p[:2], c.provenance["xy"])


@pytest.mark.parametrize("cls", SAMPLERS)
def test_left_of_band_is_on_the_left_of_the_reference(cls):
    scene = scenes.make_tabletop_scene(distractor=False)
    task = _task("left_of")
    p = _centroids(scene, cls().sample(scene, task, 48, np.random.default_rng(0)))
    bowl = scene.object("bowl_0").centroid
    d = p[:, :2] - bowl[:2]
    assert np.all(d[:, 1] > 0.08)  # +y is the robot's left
    assert np.all(np.abs(np.degrees(np.arctan2(d[:, 1], d[:, 0])) - 90) <= 35 + 1e-6)
    apple = object_geometry(scene.object("apple_0"), 0.0)
    assert np.allclose(p[:, 2] - apple.below, 0.0)  # on the table


def test_near_band_surrounds_the_reference():
    scene = scenes.make_tabletop_scene(distractor=False)
    task = _task("near", max_gap=0.05)
    p = _centroids(scene, UniformSampler().sample(scene, task, 200, np.random.default_rng(0)))
    r = np.linalg.norm(p[:, :2] - scene.object("bowl_0").centroid[:2], axis=1)
    apple, bowl = object_geometry(scene.object("apple_0"), 0.0), object_geometry(scene.object("bowl_0"))
    assert r.min() >= apple.radius + bowl.radius - 1e-9
    assert r.max() <= apple.radius + bowl.radius + 0.05 + 1e-9
    ang = np.arctan2(*(p[:, :2] - scene.object("bowl_0").centroid[:2]).T[::-1])
    assert np.ptp(ang) > 5.0  # all the way round


def test_on_a_flat_surface_without_support_info_uses_its_top():
    rng = np.random.default_rng(0)
    tray_pts = scenes.box_points([0.55, -0.1, 0.01], [0.3, 0.2, 0.02], n=1500, rng=rng)
    apple = scenes.sphere_points([0.45, 0.2, 0.04], 0.04, rng=rng)
    objs = [
        SceneObject("apple_0", "apple", apple, np.zeros_like(apple), np.arange(len(apple))),
        SceneObject("tray_0", "tray", tray_pts, np.zeros_like(tray_pts), np.arange(len(tray_pts))),
    ]
    scene = Scene(objs, None, scenes.WORKSPACE)
    task = _task("on", ref="tray_0")
    p = _centroids(scene, SobolSampler().sample(scene, task, 64, np.random.default_rng(3)))
    assert np.all((p[:, 0] > 0.40) & (p[:, 0] < 0.70) & (p[:, 1] > -0.2) & (p[:, 1] < 0.0))
    ag = object_geometry(objs[0], 0.0)
    assert np.allclose(p[:, 2] - ag.below, 0.02, atol=1e-3)  # on the tray's top (z = 2 cm)


def test_inside_a_container_without_support_info_uses_its_points():
    scene = scenes.make_tabletop_scene(distractor=False)
    bowl = scene.object("bowl_0")
    bare = SceneObject(bowl.id, bowl.label, bowl.points, bowl.colors, bowl.indices)
    scene2 = Scene([scene.object("apple_0"), bare], None, scene.workspace)
    p = _centroids(scene2, UniformSampler().sample(scene2, scenes.apple_in_bowl_task(), 64, np.random.default_rng(0)))
    assert np.all(np.linalg.norm(p[:, :2] - bowl.centroid[:2], axis=1) < 0.08 - 0.02)
    apple = object_geometry(scene.object("apple_0"), 0.0)
    floor = p[:, 2] - apple.below
    assert np.all(np.abs(floor - 0.008) < 0.01)  # the floor found from the points (z = 8 mm)


def test_bad_yaw_range_is_a_clear_error():
    with pytest.raises(ConfigError, match=r"sampler=uniform: yaw_range_deg=\[90.0, -90.0\]: must be a \[low, high\] pair with low <= high"):
        UniformSampler(yaw_range_deg=[90, -90])
