"""Relation energies: zero where the relation holds, positive where it does not."""

import math

import numpy as np
import pytest
from scorer_helpers import place

from fgs_core.errors import ConfigError
from fgs_core.relations import relation_kinds
from fgs_core.testing import scenes
from fgs_core.types import Relation, Scene, SceneObject, TaskSpec
from fgs_scorers.common import moved_geometry
from fgs_scorers.constraints import ConstraintsScorer
from fgs_scorers.energies import EnergyContext, frame_axes, relation_energy, resolve_params

BOWL = np.array([0.5, -0.12])


@pytest.fixture
def scene():
    return scenes.make_tabletop_scene(distractor=False)


def energies(scene, kind, placements, ref="bowl_0", **params):
    rel = Relation(kind, "apple_0", ref, params)
    task = TaskSpec("t", "apple_0", (ref,) if ref else (), (rel,))
    cands = [place(scene, "apple_0", xy, z_bottom=zb, yaw=yaw) for xy, zb, yaw in placements]
    return relation_energy(rel, moved_geometry(scene, task, cands), EnergyContext(scene))


def test_every_relation_kind_has_an_energy_with_documented_params():
    kinds = relation_kinds()
    assert {"inside", "on", "near", "next_to", "left_of", "right_of", "in_front_of", "behind", "aligned_with",
            "upright", "away_from"} <= set(kinds)
    for spec in kinds.values():
        assert callable(spec.energy) and spec.summary and all(p.unit and p.doc for p in spec.params.values())


def test_inside(scene):
    e = energies(scene, "inside", [(BOWL, 0.013, 0.0), (BOWL + [0.0, 0.27], 0.003, 0.0), (BOWL + [0.0, 0.06], 0.013, 0.0), (BOWL, 0.15, 0.0)])
    assert e[0] == 0.0
    assert e[1] > 0.2  # on the table, far away
    assert e[2] > 0.0  # straddling the wall
    assert e[3] > 0.05  # above the rim


def test_inside_prefers_the_centre_over_the_edge(scene):
    e = energies(scene, "inside", [(BOWL + [0.0, d], 0.013, 0.0) for d in (0.0, 0.02, 0.04, 0.06, 0.08)])
    assert e[0] == 0 and np.all(np.diff(e[1:]) > 0)


def test_on():
    rng = np.random.default_rng(0)
    tray = scenes.box_points([0.55, -0.1, 0.01], [0.3, 0.2, 0.02], n=1500, rng=rng)
    apple = scenes.sphere_points([0.45, 0.2, 0.04], 0.04, rng=rng)
    sc = Scene(
        [SceneObject("apple_0", "apple", apple, np.zeros_like(apple), np.arange(len(apple))),
         SceneObject("tray_0", "tray", tray, np.zeros_like(tray), np.arange(len(tray)))],
        None, scenes.WORKSPACE,
    )
    e = energies(sc, "on", [([0.55, -0.1], 0.02, 0.0), ([0.55, 0.2], 0.0, 0.0), ([0.55, -0.1], 0.08, 0.0), ([0.55 + 0.15, -0.1], 0.02, 0.0)], ref="tray_0")
    assert e[0] == 0.0
    assert e[1] > 0.1  # beside the tray
    assert e[2] > 0.04  # floating above it
    assert e[3] > 0.0  # half off its edge


def test_near_and_next_to(scene):
    # the bowl's radius is 8 cm and the apple's 4 cm: a gap g puts the centroids 12 cm + g apart
    at = lambda g: (BOWL + [0.0, 0.12 + g], 0.0, 0.0)
    near = energies(scene, "near", [at(0.03), at(0.25)])
    assert near[0] == 0.0 and near[1] > 0.1
    nt = energies(scene, "next_to", [at(0.02), at(0.07)])
    assert nt[0] == 0.0 and nt[1] > 0.02
    band = energies(scene, "near", [at(0.01), at(0.06)], min_gap=0.05, max_gap=0.10)
    assert band[0] > 0.03 and band[1] == 0.0


def test_near_a_side_of_the_reference(scene):
    left_edge = BOWL + [0.0, 0.8 * 0.08]
    e = energies(scene, "near", [(left_edge, 0.013, 0.0), (BOWL - [0.0, 0.064], 0.013, 0.0)], side="left", max_gap=0.02)
    assert e[0] < 1e-3 and e[1] > 0.1


@pytest.mark.parametrize(
    "kind,offset",
    [("left_of", [0.0, 1.0]), ("right_of", [0.0, -1.0]), ("in_front_of", [-1.0, 0.0]), ("behind", [1.0, 0.0])],
)
def test_directional_relations_in_the_robot_frame(scene, kind, offset):
    o = np.asarray(offset)
    good = (BOWL + 0.17 * o, 0.0, 0.0)
    opposite = (BOWL - 0.17 * o, 0.0, 0.0)
    sideways = (BOWL + 0.17 * o[::-1] * [1, -1], 0.0, 0.0)
    too_far = (BOWL + 0.6 * o, 0.0, 0.0)
    e = energies(scene, kind, [good, opposite, sideways, too_far])
    assert e[0] == 0.0
    assert e[1] > 0.2 and e[2] > 0.05 and e[3] > 0.1


def test_directions_in_a_camera_frame(scene):
    # a camera at the far side of the table looking back at the robot: its left is the robot's right
    cam = scenes.look_at_camera("opposite", [1.3, 0.0, 0.6], [0.5, 0.0, 0.0])
    fwd, left = frame_axes("camera:opposite", Scene(scene.objects, None, scene.workspace), {"T_world_cam": cam.T_world_cam})
    assert np.allclose(fwd, [-1, 0], atol=1e-6) and np.allclose(left, [0, -1], atol=1e-6)
    e = energies(scene, "left_of", [(BOWL + [0.0, -0.17], 0.0, 0.0), (BOWL + [0.0, 0.17], 0.0, 0.0)], frame="camera:opposite", T_world_cam=cam.T_world_cam.tolist())
    assert e[0] == 0.0 and e[1] > 0.2


def test_camera_frame_without_the_camera_is_a_clear_error(scene):
    with pytest.raises(ConfigError, match="no camera 'side'"):
        energies(scene, "left_of", [(BOWL, 0.0, 0.0)], frame="camera:side")


def test_aligned_with():
    rng = np.random.default_rng(0)
    knife = scenes.box_points([0.45, 0.2, 0.01], [0.16, 0.02, 0.02], n=600, rng=rng)  # along x
    box = scenes.box_points([0.55, -0.1, 0.03], [0.06, 0.2, 0.06], n=800, rng=rng)  # along y
    sc = Scene(
        [SceneObject("apple_0", "knife", knife, np.zeros_like(knife), np.arange(len(knife))),
         SceneObject("box_0", "box", box, np.zeros_like(box), np.arange(len(box)))],
        None, scenes.WORKSPACE,
    )
    yaws = [math.pi / 2, -math.pi / 2, 0.0, math.pi / 4]
    e = energies(sc, "aligned_with", [([0.55, 0.15], 0.0, y) for y in yaws], ref="box_0")
    assert e[0] == 0.0 and e[1] == 0.0  # parallel either way round (symmetric)
    assert e[2] > e[3] > 0.0
    perp = energies(sc, "aligned_with", [([0.55, 0.15], 0.0, y) for y in yaws], ref="box_0", offset_deg=90)
    assert perp[2] == 0.0 and perp[0] > 0.0


def test_upright(scene):
    rel = Relation("upright", "apple_0")
    task = TaskSpec("t", "apple_0", (), (rel,))
    upright = place(scene, "apple_0", BOWL, z_bottom=0.013)
    T = upright.T.copy()
    c = np.cos(0.6)
    R = np.array([[1, 0, 0], [0, c, -np.sin(0.6)], [0, np.sin(0.6), c]])
    tilted = type(upright)("apple_0", np.r_[np.c_[R, T[:3, 3]], [[0, 0, 0, 1]]])
    e = relation_energy(rel, moved_geometry(scene, task, [upright, tilted]), EnergyContext(scene))
    assert e[0] == 0.0 and e[1] > 0.0


def test_away_from(scene):
    e = energies(scene, "away_from", [(BOWL + [0.0, 0.12 + 0.15], 0.0, 0.0), (BOWL + [0.0, 0.12 + 0.02], 0.0, 0.0)])
    assert e[0] == 0.0 and e[1] == pytest.approx(0.08, abs=0.01)


def test_combination_inside_near_the_left_edge(scene):
    task = TaskSpec(
        "put the apple in the bowl near its left edge", "apple_0", ("bowl_0",),
        (Relation("inside", "apple_0", "bowl_0", {"margin": 0.0}), Relation("near", "apple_0", "bowl_0", {"side": "left", "max_gap": 0.01}, weight=0.5)),
    )
    left = place(scene, "apple_0", BOWL + [0.0, 0.025], z_bottom=0.013)
    centre = place(scene, "apple_0", BOWL, z_bottom=0.013)
    right = place(scene, "apple_0", BOWL - [0.0, 0.025], z_bottom=0.013)
    s = ConstraintsScorer(reject_above=None).score(scene, task, [left, centre, right])
    assert s[0].total < s[1].total < s[2].total
    assert set(s[0].terms) == {"E_inside", "E_near", "P_near", "E"}
    assert s[0].terms["P_near"] == 0.0  # with a side, the anchor distance says where already
    assert s[0].terms["E_inside"] == 0.0


def test_relation_weights_multiply(scene):
    c = place(scene, "apple_0", BOWL + [0.0, 0.3], z_bottom=0.0)
    mk = lambda w: TaskSpec("t", "apple_0", ("bowl_0",), (Relation("inside", "apple_0", "bowl_0", weight=w),))
    a = ConstraintsScorer().score(scene, mk(1.0), [c])[0].total
    b = ConstraintsScorer().score(scene, mk(2.0), [c])[0].total
    k = ConstraintsScorer(weights={"inside": 3.0}).score(scene, mk(1.0), [c])[0].total
    assert a > 0 and b == pytest.approx(2 * a) and k == pytest.approx(3 * a)


def test_params_defaults_and_validation():
    assert resolve_params(Relation("near", "a", "b"))["max_gap"] == relation_kinds()["near"].params["max_gap"].default
    assert resolve_params(Relation("near", "a", "b", {"max_gap": "0.2"}))["max_gap"] == 0.2
    with pytest.raises(ConfigError, match="must be a number"):
        resolve_params(Relation("near", "a", "b", {"max_gap": "far"}))
    with pytest.raises(ConfigError, match="side must be one of"):
        resolve_params(Relation("near", "a", "b", {"side": "top"}))
    with pytest.warns(UserWarning, match="unknown parameter 'maxgap'"):
        resolve_params(Relation("near", "a", "b", {"maxgap": 0.2}))


def test_relation_without_its_reference_is_a_config_error(scene):
    task = TaskSpec("t", "apple_0", (), (Relation("inside", "apple_0", None),))
    with pytest.raises(ConfigError, match="needs a reference"):
        ConstraintsScorer().score(scene, task, [place(scene, "apple_0", BOWL)])
