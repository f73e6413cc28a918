"""fgs_core.geometry.table_extent: the table's outline measured from the scene's background,
not the workspace box; a surface at the same height past a gap is not the table."""

import numpy as np
import pytest

from fgs_core.geometry.placement import polygon_signed_distance
from fgs_core.geometry.table_extent import keeps_footprint_inside, table_extent
from fgs_core.testing import scenes


def test_a_finite_table_is_measured_with_its_edges_and_without_the_chair_beside_it():
    scene = scenes.with_finite_table(scenes.make_tabletop_scene(), x=(0.15, 0.62), y=(-0.3, 0.3))
    ext = table_extent(scene)
    assert ext.measured
    lo, hi = ext.polygon.min(axis=0), ext.polygon.max(axis=0)
    assert np.allclose(lo, [0.15, -0.3], atol=0.01) and np.allclose(hi, [0.62, 0.3], atol=0.01)  # not the chair at x 0.66..0.78
    assert ext.area_m2 == pytest.approx(0.47 * 0.6, rel=0.05)  # the holes under the objects are the table's too
    for o in scene.objects:  # every object stands inside the outline
        assert np.all(polygon_signed_distance(ext.polygon, o.points[:, :2]) <= 0.01)


def test_a_scene_without_a_background_keeps_the_workspace_rectangle():
    scene = scenes.make_tabletop_scene()
    ext = table_extent(scene)
    assert not ext.measured
    lo, hi = scene.workspace.lower[:2], scene.workspace.upper[:2]
    assert np.allclose(ext.polygon.min(axis=0), lo) and np.allclose(ext.polygon.max(axis=0), hi)


def test_a_table_seen_in_a_sliver_is_not_trusted():
    scene = scenes.with_finite_table(scenes.make_tabletop_scene(distractor=False), x=(0.15, 0.2), y=(-0.05, 0.05), beside=False)
    assert not table_extent(scene).measured


def test_the_footprint_test_agrees_with_the_signed_distance_of_every_vertex():
    rng = np.random.default_rng(3)
    table = scenes.circle_polygon([0.4, 0.0], 0.3, n=12)
    for _ in range(20):
        foot = scenes.circle_polygon([0.0, 0.0], rng.uniform(0.01, 0.1), n=int(rng.integers(3, 9)))
        centers = rng.uniform([0.0, -0.4], [0.8, 0.4], (200, 2))
        brute = np.all(polygon_signed_distance(table, centers[:, None, :] + foot[None]) <= 1e-9, axis=1)
        assert np.array_equal(keeps_footprint_inside(table, foot, centers), brute)
