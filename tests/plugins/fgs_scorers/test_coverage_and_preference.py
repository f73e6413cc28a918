"""What a person would reject ranks low: a footprint hanging half over its support's edge is
rejected by its area coverage (the term ``support_uncovered``, the option ``min_coverage``); within a band, close and
clear of the reference ranks first (``P_<kind>``), without rejecting anything."""

import numpy as np
import pytest

from fgs_core.geometry.placement import object_geometry, yaw_transforms
from fgs_core.testing import scenes
from fgs_core.types import Candidate, Relation, Scene, SceneObject, SupportSurface, TaskSpec


def _at(scene, obj_id, xy, z_bottom, yaw=0.0):
    g = object_geometry(scene.object(obj_id), scene.table_height)
    p = np.array([[xy[0], xy[1], z_bottom + g.below]])
    return Candidate(obj_id, yaw_transforms(g.centroid, p, np.array([yaw]))[0])


@pytest.fixture
def box_scene():
    rng = np.random.default_rng(0)
    box = scenes.box_points([0.55, -0.1, 0.03], [0.16, 0.16, 0.06], n=2000, rng=rng)
    bar = scenes.box_points([0.40, 0.20, 0.015], [0.16, 0.04, 0.03], n=800, rng=rng)  # a banana-like bar, 16 cm long
    top = SupportSurface(polygon=np.array([[0.47, -0.18], [0.63, -0.18], [0.63, -0.02], [0.47, -0.02]]), height=0.06, kind="flat")
    objs = [SceneObject("bar_0", "bar", bar, np.zeros_like(bar), np.arange(len(bar))),
            SceneObject("box_0", "box", box, np.zeros_like(box), np.arange(len(box)), supports=(top,))]
    return Scene(objs, None, scenes.WORKSPACE)


def test_half_over_the_edge_is_rejected_for_its_coverage_and_the_centred_one_is_not(box_scene):
    from fgs_scorers.composite import CompositeScorer
    from fgs_scorers.support import SupportScorer

    task = TaskSpec("put the bar on the box", "bar_0", ("box_0",), (Relation("on", "bar_0", "box_0"),))
    centred = _at(box_scene, "bar_0", (0.55, -0.10), 0.06)
    half_off = _at(box_scene, "bar_0", (0.62, -0.10), 0.06)  # 7 cm of 16 cm beyond the box's edge: centroid still over it
    s = SupportScorer().score(box_scene, task, [centred, half_off])
    assert s[0].terms["support_uncovered"] == pytest.approx(0.0)
    assert 0.33 < s[1].terms["support_uncovered"] < 0.5  # (7 - 0.8 cm coverage_tolerance) / 16 cm
    assert s[0].feasible and not s[1].feasible and "overhangs its support" in s[1].reason
    # without the coverage test the old scorer accepted it, and so did the relation's own energy
    assert SupportScorer(min_coverage=None).score(box_scene, task, [half_off])[0].feasible
    full = CompositeScorer().score(box_scene, task, [centred, half_off])
    assert full[1].terms["E_on"] < 0.05  # the relation alone would not reject it
    assert full[0].feasible and not full[1].feasible


def _band_scene():
    return scenes.make_tabletop_scene(distractor=False)


@pytest.mark.parametrize("kind", ["next_to", "near"])
def test_a_band_prefers_close_and_clear(kind):
    from fgs_core.geometry.placement import footprint_clearance
    from fgs_scorers.constraints import ConstraintsScorer

    scene = _band_scene()
    apple, bowl = object_geometry(scene.object("apple_0"), 0.0), object_geometry(scene.object("bowl_0"))
    task = TaskSpec("t", "apple_0", ("bowl_0",), (Relation(kind, "apple_0", "bowl_0"),))
    # along +y from the bowl at three clearances inside the band: about 0.2, 1.4 and 3.2 cm
    cands = []
    for want in (-0.005, 0.007, 0.025):
        xy = bowl.centroid[:2] + [0.0, bowl.radius + apple.radius + want]
        cands.append(_at(scene, "apple_0", xy, 0.0))
    s = ConstraintsScorer().score(scene, task, cands)
    assert all(x.feasible and x.terms[f"E_{kind}"] == 0.0 for x in s)  # all inside the band
    p = [x.terms[f"P_{kind}"] for x in s]
    prefer = 0.015 if kind == "next_to" else 0.02
    from fgs_core.geometry.placement import candidate_geometry
    gaps = footprint_clearance(candidate_geometry(apple, np.stack([c.T for c in cands])).polygon, bowl.polygon)
    assert np.allclose(p, 0.5 * np.abs(gaps - prefer), atol=1e-9)
    assert np.argmin([x.total for x in s]) == int(np.argmin(np.abs(gaps - prefer)))
    off = ConstraintsScorer(params={kind: {"prefer_weight": 0.0}}).score(scene, task, cands)
    assert all(x.total == 0.0 for x in off)  # weight 0: no preference, the hinge alone


def test_left_of_prefers_near_and_straight_beside():
    from fgs_scorers.constraints import ConstraintsScorer

    scene = _band_scene()
    apple, bowl = object_geometry(scene.object("apple_0"), 0.0), object_geometry(scene.object("bowl_0"))
    task = TaskSpec("t", "apple_0", ("bowl_0",), (Relation("left_of", "apple_0", "bowl_0"),))
    base = bowl.centroid[:2] + [0.0, bowl.radius + apple.radius]
    near = _at(scene, "apple_0", base + [0.0, 0.02], 0.0)
    far = _at(scene, "apple_0", base + [0.0, 0.17], 0.0)
    aside = _at(scene, "apple_0", base + [0.05, 0.02], 0.0)  # as near, 5 cm to the side
    s = ConstraintsScorer().score(scene, task, [near, far, aside])
    assert all(x.terms["E_left_of"] == 0.0 for x in s)  # the band accepts all three
    assert s[0].total < s[2].total < s[1].total


def test_a_min_coverage_that_is_no_fraction_is_refused_in_one_line():
    from fgs_core.errors import ConfigError
    from fgs_scorers.support import SupportScorer

    with pytest.raises(ConfigError, match=r"min_coverage=75.0: must be in \[0, 1\]"):
        SupportScorer(min_coverage=75)


def test_past_a_finite_tables_edge_is_rejected_though_inside_the_workspace():
    from fgs_scorers.support import SupportScorer

    scene = scenes.with_finite_table(scenes.make_tabletop_scene(), x=(0.15, 0.62), y=(-0.3, 0.3))
    task = scenes.next_to_task()
    on_table = _at(scene, "apple_0", (0.5, 0.2), 0.0)
    past_edge = _at(scene, "apple_0", (0.66, 0.2), 0.0)  # inside the workspace (x to 0.85), 4 cm past the table
    s = SupportScorer().score(scene, task, [on_table, past_edge])
    assert s[0].feasible and s[0].terms["support_uncovered"] == pytest.approx(0.0)
    assert not s[1].feasible and s[1].terms["support_com_m"] > 0.03


def test_a_block_on_a_block_of_its_size_is_not_rejected_for_its_wider_measured_footprint():
    from fgs_scorers.support import SupportScorer

    rng = np.random.default_rng(1)
    # two 5 cm cubes; the moved one's points spread 8 mm wider a side (oblique sides, outline
    # noise), the lower one's top measured at its true 5 cm
    upper = scenes.box_points([0.35, 0.2, 0.025], [0.066, 0.066, 0.05], n=1500, rng=rng)
    lower = scenes.box_points([0.55, -0.1, 0.025], [0.05, 0.05, 0.05], n=1500, rng=rng)
    top = SupportSurface(polygon=np.array([[0.525, -0.125], [0.575, -0.125], [0.575, -0.075], [0.525, -0.075]]), height=0.05, kind="flat")
    scene = Scene([SceneObject("red_0", "red block", upper, np.zeros_like(upper), np.arange(len(upper))),
                   SceneObject("blue_0", "blue block", lower, np.zeros_like(lower), np.arange(1500, 3000), supports=(top,))],
                  None, scenes.WORKSPACE)
    task = TaskSpec("put the red block on the blue block", "red_0", ("blue_0",), (Relation("on", "red_0", "blue_0"),))
    centred = _at(scene, "red_0", (0.55, -0.1), 0.05)
    strict = SupportScorer(coverage_tolerance=0.0).score(scene, task, [centred])[0]
    assert not strict.feasible and "overhangs its support" in strict.reason  # (5/6.6)^2 = 57 % over the measured top
    assert SupportScorer().score(scene, task, [centred])[0].feasible
    half_off = _at(scene, "red_0", (0.59, -0.1), 0.05)  # 4 cm off centre: most of it over nothing
    assert not SupportScorer().score(scene, task, [half_off])[0].feasible
