"""grounder=rule: the conformance suite and the behaviours the docs promise."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.errors import GroundingError
from fgs_core.testing import GrounderSuite
from fgs_core.testing.scenes import make_tabletop_scene


class TestRuleGrounderSuite(GrounderSuite):
    @pytest.fixture
    def component(self, rule_grounder):
        return rule_grounder


@pytest.fixture
def scene():
    return make_tabletop_scene()


def _kinds(spec):
    return [(r.kind, r.reference) for r in spec.relations]


def test_paper_phrasing_and_match_scores(rule_grounder, scene):
    spec = rule_grounder.ground("put the apple in the bowl", scene)
    assert spec.object_id == "apple_0" and spec.reference_ids == ("bowl_0",)
    assert _kinds(spec) == [("inside", "bowl_0")]
    # one entry per noun phrase, scoring every scene object; the chosen one scores highest
    assert set(spec.match_scores) == {"the apple", "the bowl"}
    s = spec.match_scores["the bowl"]
    assert set(s) == {"apple_0", "bowl_0", "cube_0"} and max(s, key=s.get) == "bowl_0"
    assert max(spec.match_scores["the apple"], key=spec.match_scores["the apple"].get) == "apple_0"


def test_open_vocabulary_fruit_into_dish(rule_grounder, scene):
    spec = rule_grounder.ground("Could you drop the fruit into the dish?", scene)
    assert spec.object_id == "apple_0" and spec.reference_id == "bowl_0"
    assert _kinds(spec) == [("inside", "bowl_0")]


def test_missing_object_message_lists_scene(rule_grounder, scene):
    with pytest.raises(GroundingError) as e:
        rule_grounder.ground("put the banana in the bowl", scene)
    msg = str(e.value)
    assert "banana" in msg and "apple (apple_0)" in msg and "bowl (bowl_0)" in msg
    # it says no instance was found for the noun, and how a person adds the one the detector missed
    assert "no instance was found for 'banana'" in msg and "fgs view RUN_DIR --name" in msg and "Add as a new object" in msg
    with pytest.raises(GroundingError) as e:
        rule_grounder.ground("put the apple on the box", scene)
    assert "no instance was found for 'box'" in str(e.value)


def test_on_reinterpreted_for_container(rule_grounder, scene):
    spec = rule_grounder.ground("place the apple on the bowl", scene)
    assert _kinds(spec) == [("inside", "bowl_0")]
    assert any("container" in n for n in spec.notes)


def test_grounding_is_fast(rule_grounder, scene):
    import time

    rule_grounder.ground("put the apple in the bowl", scene)
    t = time.perf_counter()
    for _ in range(5):
        rule_grounder.ground("please put the red fruit into the dish, near the left edge", scene)
    assert (time.perf_counter() - t) / 5 < 0.05


# ----------------------------------------------------------------------------- scenes as data

from fgs_grounders.instruction_set import scene_from_spec  # noqa: E402


def _scene(*objects):
    return scene_from_spec({"objects": list(objects)})


APPLE = {"id": "apple_0", "label": "apple", "shape": "sphere", "at": [0.42, 0.18], "radius": 0.04, "color": [0.8, 0.1, 0.1]}
FLAT_TRAY = {"id": "tray_0", "label": "tray", "shape": "tray", "at": [0.52, -0.1], "size": [0.3, 0.22, 0.012], "support": "flat"}
RED_MUG = {"id": "mug_0", "label": "mug", "shape": "cup", "at": [0.45, 0.2], "color": [0.85, 0.1, 0.1]}
BLUE_MUG = {"id": "mug_1", "label": "mug", "shape": "cup", "at": [0.45, -0.2], "color": [0.1, 0.2, 0.85]}
PLATE = {"id": "plate_0", "label": "plate", "shape": "plate", "at": [0.62, 0.0]}
BOWL = {"id": "bowl_0", "label": "bowl", "shape": "bowl", "at": [0.55, -0.1]}


def test_in_a_flat_tray_becomes_on_with_a_note(rule_grounder):
    spec = rule_grounder.ground("put the apple in the tray", _scene(APPLE, FLAT_TRAY))
    assert _kinds(spec) == [("on", "tray_0")]
    assert any("flat" in n and "'on'" in n for n in spec.notes), spec.notes


def test_ambiguous_reference_lists_candidates_unless_pick_best(rule_grounder, rule_grounder_pick_best):
    scene = _scene(RED_MUG, BLUE_MUG, PLATE)
    with pytest.raises(GroundingError) as e:
        rule_grounder.ground("put the mug on the plate", scene)
    assert set(e.value.candidates) == {"mug_0", "mug_1"} and "ambiguous" in str(e.value)
    spec = rule_grounder_pick_best.ground("put the mug on the plate", scene)
    assert spec.object_id in ("mug_0", "mug_1") and any("pick_best" in n for n in spec.notes)


def test_attributes_pick_by_colour_and_position(rule_grounder):
    scene = _scene(RED_MUG, BLUE_MUG, PLATE)
    assert rule_grounder.ground("put the blue mug on the plate", scene).object_id == "mug_1"
    assert rule_grounder.ground("put the mug on the left on the plate", scene).object_id == "mug_0"  # +y is left
    assert rule_grounder.ground("put the rightmost mug on the plate", scene).object_id == "mug_1"
    with pytest.raises(GroundingError, match="green"):
        rule_grounder.ground("put the green mug on the plate", scene)


def test_size_attribute(rule_grounder):
    big = {"id": "box_0", "label": "box", "shape": "open_box", "at": [0.55, 0.16], "size": [0.3, 0.22, 0.08]}
    small = {"id": "box_1", "label": "box", "shape": "open_box", "at": [0.55, -0.18], "size": [0.14, 0.12, 0.06]}
    scene = _scene(APPLE, big, small)
    assert rule_grounder.ground("put the apple in the larger box", scene).reference_id == "box_0"
    assert rule_grounder.ground("put the apple in the smallest box", scene).reference_id == "box_1"


def test_two_moved_objects_says_one_at_a_time(rule_grounder, scene):
    for text in ("put the apple and the cube in the bowl", "put the apple in the bowl and the cube next to it"):
        with pytest.raises(GroundingError, match="one object at a time"):
            rule_grounder.ground(text, scene)


@pytest.mark.parametrize(
    "text, match",
    [
        ("", "empty"),
        ("put the apple in the bowl " + "and so on " * 60, "characters long"),
        ("Mets la pomme dans le bol", "English"),
        ("リンゴをボウルに入れて", "English"),
        ("pick up the apple", "not where"),
        ("put it in the bowl", "which object"),
        ("put the apple in the apple", "the object being moved"),
    ],
)
def test_bad_input_is_a_clear_grounding_error(rule_grounder, scene, text, match):
    with pytest.raises(GroundingError, match=match):
        rule_grounder.ground(text, scene)


def test_unparsed_words_reported_and_strict_fails(scene):
    from fgs_grounders.rule import RuleGrounder

    lax = RuleGrounder(strict=False)
    spec = lax.ground("put the apple in the bowl pronto", scene)
    assert spec.object_id == "apple_0" and any("pronto" in n and "not understood" in n for n in spec.notes)
    strict = RuleGrounder(strict=True)
    with pytest.raises(GroundingError) as e:
        strict.ground("put the apple in the bowl pronto", scene)
    assert "pronto" in e.value.unparsed


def test_region_and_direction_parameters(rule_grounder, scene):
    spec = rule_grounder.ground("put the apple in the bowl, near the left edge", scene)
    assert [(r.kind, dict(r.params)) for r in spec.relations] == [("inside", {}), ("near", {"side": "left", "frame": "robot"})]
    assert spec.relations[1].weight < spec.relations[0].weight
    spec = rule_grounder.ground("put the cube to the left of the bowl", scene)
    assert dict(spec.relations[0].params) == {"frame": "robot"}
    spec = rule_grounder.ground("put the cube behind the bowl as seen from camera front", scene)
    assert dict(spec.relations[0].params) == {"frame": "camera:front"}
    spec = rule_grounder.ground("put the apple in the bowl, in the back left corner", scene)
    assert sorted(r.params.get("side") for r in spec.relations[1:]) == ["back", "left"]
    spec = rule_grounder.ground("put the cube next to the bowl upright", scene)
    assert [r.kind for r in spec.relations] == ["next_to", "upright"] and spec.relations[1].reference is None


def test_relations_are_understood_by_the_constraints_scorer(rule_grounder, scene):
    """Every parameter the grounder writes is one the energies know (no unknown-key warning)."""
    energies = pytest.importorskip("fgs_scorers.energies")
    import warnings

    texts = [
        "put the apple in the bowl, near the left edge",
        "put the cube to the right of the bowl as seen from camera front",
        "put the apple in front of the cube",
        "put the cube aligned with the bowl",
        "move the apple away from the cube",
        "put the apple next to the bowl upright",
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for t in texts:
            for r in rule_grounder.ground(t, scene).relations:
                energies.resolve_params(r)


def test_scene_synonyms_are_used(rule_grounder):
    scene = _scene({**APPLE, "label": "apple"}, {"id": "lemon_0", "label": "lemon", "shape": "sphere", "at": [0.6, 0.1], "radius": 0.03, "color": [0.95, 0.85, 0.15]}, BOWL)
    with pytest.raises(GroundingError, match="ambiguous"):  # both are fruit
        rule_grounder.ground("put the fruit in the bowl", scene)
    scene.metadata = {"synonyms": {"apple": ["fruit"]}}  # the task says the apple is "the fruit"
    assert rule_grounder.ground("put the fruit in the bowl", scene).object_id == "apple_0"


def test_config_is_registered_and_instantiates():
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from fgs_grounders.config import RuleGrounderConfig
    from fgs_grounders.rule import RuleGrounder

    cfg = OmegaConf.structured(RuleGrounderConfig(preload=False, text_encoder="hash"))
    g = instantiate(cfg, _convert_="all")
    assert isinstance(g, RuleGrounder)


def test_possessive_part_refines_alignment(rule_grounder):
    cutter = {"id": "cutter_0", "label": "cutter", "shape": "knife", "at": [0.4, 0.15]}
    box = {"id": "box_0", "label": "box", "shape": "open_box", "at": [0.52, -0.08]}
    scene = _scene(cutter, box)
    spec = rule_grounder.ground("put the cutter in the box, parallel to its long side", scene)
    assert [(r.kind, r.reference, dict(r.params)) for r in spec.relations] == [("inside", "box_0", {}), ("aligned_with", "box_0", {})]
    spec = rule_grounder.ground("place the cutter aligned with the box along its short side", scene)
    assert [(r.kind, dict(r.params)) for r in spec.relations] == [("aligned_with", {"offset_deg": 90.0})]
    with pytest.raises(GroundingError, match="whose"):
        rule_grounder.ground("put the cutter parallel to its long side", scene)


def test_colour_pairs_and_intensified_positions(rule_grounder):
    two_tone = {"id": "sponge_0", "label": "sponge", "shape": "box", "at": [0.4, 0.18], "size": [0.1, 0.07, 0.03], "color": [0.98, 0.85, 0.2]}
    tray = {"id": "tray_0", "label": "tray", "shape": "tray", "at": [0.53, -0.08]}
    assert rule_grounder.ground("place the green and yellow sponge on the tray", _scene(two_tone, tray)).object_id == "sponge_0"
    cubes = [
        {"id": f"cube_{k}", "label": "cube", "shape": "box", "at": [0.45, y], "color": c}
        for k, (y, c) in enumerate([(0.2, [0.85, 0.1, 0.1]), (0.0, [0.15, 0.65, 0.2]), (-0.2, [0.1, 0.2, 0.85])])
    ]
    scene = _scene(*cubes, BOWL)
    assert rule_grounder.ground("put the cube on the far left into the bowl", scene).object_id == "cube_0"
    assert rule_grounder.ground("put the cube on the far right into the bowl", scene).object_id == "cube_2"
    with pytest.raises(GroundingError, match="purple"):
        rule_grounder.ground("put the purple cube in the bowl", scene)


def test_object_ids_can_be_named_directly(rule_grounder, scene):
    spec = rule_grounder.ground("put cube_0 in bowl_0", scene)
    assert spec.object_id == "cube_0" and spec.reference_ids == ("bowl_0",)


def test_colours_by_share_of_points(rule_grounder):
    """A two-tone object answers to both colours; a white object in shade (gray pixels) to white."""
    import dataclasses

    sponge = {"id": "sponge_0", "label": "sponge", "shape": "box", "at": [0.4, 0.18], "size": [0.1, 0.07, 0.03]}
    soap = {"id": "soap_0", "label": "soap", "shape": "box", "at": [0.6, 0.2], "size": [0.09, 0.055, 0.03]}
    scene = _scene(sponge, soap, BOWL)
    objs = list(scene.objects)
    n = len(objs[0].points)
    two_tone = np.where((np.arange(n) < 0.7 * n)[:, None], [0.1, 0.55, 0.2], [0.98, 0.85, 0.2])  # 70 % green top
    objs[0] = dataclasses.replace(objs[0], colors=two_tone)
    objs[1] = dataclasses.replace(objs[1], colors=np.tile([0.62, 0.63, 0.66], (len(objs[1].points), 1)))  # lit white
    scene = type(scene)(objs, None, scene.workspace)
    assert rule_grounder.ground("put the yellow sponge in the bowl", scene).object_id == "sponge_0"
    assert rule_grounder.ground("put the green thing in the bowl", scene).object_id == "sponge_0"
    assert rule_grounder.ground("put the white soap in the bowl", scene).object_id == "soap_0"
    with pytest.raises(GroundingError, match="looks"):
        rule_grounder.ground("put the red sponge in the bowl", scene)


def _with_label_scores(scene, **scores):
    """``scene`` with the detector's label scores set per object id (as a fitted scene has)."""
    import dataclasses

    from fgs_core.types import Scene

    objs = [dataclasses.replace(o, label_scores=scores.get(o.id, o.label_scores)) for o in scene.objects]
    return Scene(objs, scene.background, scene.workspace, scene.table_height)


CUP_AS_APPLE = {"id": "apple_1", "label": "apple", "shape": "cup", "at": [0.6, 0.0]}  # a cup labelled "apple" in some views


def test_a_name_tie_is_broken_by_a_clearly_higher_label_confidence(rule_grounder):
    scene = _with_label_scores(_scene(APPLE, CUP_AS_APPLE, BOWL),
                               apple_0={"apple": 0.85, "bowl": 0.2}, apple_1={"apple": 0.55, "cup": 0.5}, bowl_0={"bowl": 0.9})
    spec = rule_grounder.ground("put the apple in the bowl", scene)
    assert spec.object_id == "apple_0" and any("label confidence 0.85 against 0.55" in n for n in spec.notes), spec.notes
    # a second label counts with its own confidence: the tape that some views called "cutter"
    tape = {"id": "tape_0", "label": "tape", "shape": "cylinder", "at": [0.46, -0.28], "radius": 0.04, "height": 0.05}
    cutter = {"id": "cutter_0", "label": "cutter", "shape": "box", "at": [0.56, -0.2], "size": [0.12, 0.03, 0.02]}
    scene = _with_label_scores(_scene(cutter, tape, BOWL), cutter_0={"cutter": 0.84, "tape": 0.28},
                               tape_0={"cutter": 0.65, "tape": 0.61}, bowl_0={"bowl": 0.9})
    assert rule_grounder.ground("put the cutter in the bowl", scene).object_id == "cutter_0"


def test_close_label_confidences_stay_ambiguous(rule_grounder):
    from fgs_grounders.rule import RuleGrounder

    scene = _with_label_scores(_scene(APPLE, CUP_AS_APPLE, BOWL),
                               apple_0={"apple": 0.85}, apple_1={"apple": 0.78}, bowl_0={"bowl": 0.9})
    with pytest.raises(GroundingError, match="ambiguous"):
        rule_grounder.ground("put the apple in the bowl", scene)
    clear = _with_label_scores(scene, apple_1={"apple": 0.55})
    with pytest.raises(GroundingError, match="ambiguous"):  # confidence_margin=null: names alone decide
        RuleGrounder(confidence_margin=None, preload=False).ground("put the apple in the bowl", clear)


# ----------------------------------------------------------------------------- ties settled by fit

OPEN_BOX = {"id": "box_0", "label": "box", "shape": "open_box", "at": [0.58, 0.0], "size": [0.3, 0.25, 0.08]}
BOX_CRUMB = {"id": "box_1", "label": "box", "shape": "box", "at": [0.4, -0.02], "size": [0.05, 0.05, 0.017]}  # a fragment called "box"
CUTTER = {"id": "cutter_0", "label": "cutter", "shape": "knife", "at": [0.45, 0.2], "size": [0.13, 0.03, 0.02]}


def test_a_reference_tie_is_settled_by_which_one_can_take_the_object(rule_grounder):
    scene = _scene(CUTTER, OPEN_BOX, BOX_CRUMB)
    spec = rule_grounder.ground("place the cutter into the box", scene)
    assert spec.reference_ids == ("box_0",) and _kinds(spec) == [("inside", "box_0")]
    assert any("only box_0 can take cutter_0" in n for n in spec.notes), spec.notes
    # "on" a support half the cutter's size would do: a 5 cm crumb still cannot take a 13 cm cutter
    assert rule_grounder.ground("put the cutter on the box", scene).reference_ids == ("box_0",)


def test_a_moved_object_tie_is_settled_by_what_fits_the_reference(rule_grounder):
    # the box, called "cutter" in one view: a tie by name and by confidence (0.56 against 0.49)
    box_called_cutter = {**OPEN_BOX, "id": "cutter_1", "label": "cutter", "labels": {"box": 0.51}}
    scene = _with_label_scores(_scene(CUTTER, box_called_cutter), cutter_0={"cutter": 0.56}, cutter_1={"box": 0.51, "cutter": 0.49})
    spec = rule_grounder.ground("place the cutter into the box", scene)
    assert spec.object_id == "cutter_0" and spec.reference_ids == ("cutter_1",)
    assert any("only cutter_0 fits cutter_1" in n for n in spec.notes), spec.notes


def test_fit_does_not_settle_what_both_fit_nor_a_vague_word(rule_grounder):
    from fgs_grounders.rule import RuleGrounder

    two_apples = _with_label_scores(_scene(APPLE, {**APPLE, "id": "apple_1", "at": [0.4, -0.2]}, BOWL),
                                    apple_0={"apple": 0.85}, apple_1={"apple": 0.8}, bowl_0={"bowl": 0.9})
    with pytest.raises(GroundingError, match="ambiguous") as e:
        rule_grounder.ground("put the apple in the bowl", two_apples)  # both fit the bowl
    assert set(e.value.candidates) == {"apple_0", "apple_1"}
    # a category word: "the dish" names the plate and the bowl by kind, not by name, so the fit
    # (only the bowl has an interior) does not decide what it means
    with pytest.raises(GroundingError, match="ambiguous"):
        rule_grounder.ground("put the apple in the dish", _scene(APPLE, BOWL, {**PLATE, "at": [0.4, -0.25]}))
    with pytest.raises(GroundingError, match="ambiguous"):  # resolve_by_fit=false: the names alone decide
        RuleGrounder(resolve_by_fit=False, preload=False).ground("place the cutter into the box", _scene(CUTTER, OPEN_BOX, BOX_CRUMB))


@pytest.mark.parametrize(
    "relation, support, fits",
    [("inside", "container", True), ("inside", "flat", False), ("on", "flat", True), ("near", "container", False)],
)
def test_hold_test_by_relation_and_support_kind(relation, support, fits):
    from fgs_grounders.fit import HoldTest

    scene = _scene(CUTTER, {**OPEN_BOX, "support": support})
    cutter, box = scene.object("cutter_0"), scene.object("box_0")
    assert HoldTest(cutter, relation)(box) is fits
    assert HoldTest(cutter, relation)(cutter) is False  # an object never takes itself


def test_footprint_extents_follow_the_object_not_the_axes():
    from fgs_grounders.fit import footprint_extents

    t = np.deg2rad(45.0)
    rect = np.array([[x, y] for x in np.linspace(-0.06, 0.06, 13) for y in np.linspace(-0.015, 0.015, 4)])
    turned = rect @ np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])
    long_, short = footprint_extents(turned)
    assert long_ == pytest.approx(0.12, abs=1e-6) and short == pytest.approx(0.03, abs=1e-6)


# ----------------------------------------------------------------------------- geometry before words

CLOSED_BOX = {"id": "box_0", "label": "box", "shape": "box", "at": [0.55, 0.05], "size": [0.16, 0.06, 0.21]}  # a cracker box
BANANA = {"id": "banana_0", "label": "banana", "shape": "box", "at": [0.4, -0.18], "size": [0.12, 0.035, 0.032], "support": "none"}


def _box_as(scene, supports, evidence):
    """``scene`` with box_0's supports and support evidence replaced (what a representation measured)."""
    import dataclasses

    scene.objects = tuple(
        dataclasses.replace(o, supports=supports(o), support_evidence=evidence) if o.id == "box_0" else o for o in scene.objects
    )
    return scene


def test_a_closed_box_whose_shape_shows_a_flat_top_takes_the_banana_on_it(rule_grounder):
    scene = _box_as(_scene(BANANA, CLOSED_BOX), lambda o: o.supports, "geometry")
    spec = rule_grounder.ground("put the banana on the box", scene)
    assert _kinds(spec) == [("on", "box_0")]
    assert "box (box_0): a flat top, from its shape" in spec.notes, spec.notes
    # "in" a closed box with a flat top is read as "on" it, and the note says why
    spec = rule_grounder.ground("put the banana in the box", scene)
    assert _kinds(spec) == [("on", "box_0")] and any("offers a flat surface" in n for n in spec.notes), spec.notes


def test_geometry_that_saw_no_interior_overrides_the_word_box(rule_grounder):
    # the shape was seen and offers no surface: "box" must not make it a container (the word
    # would have turned "on" into "inside" a deep container)
    scene = _box_as(_scene(BANANA, CLOSED_BOX), lambda o: (), "geometry")
    spec = rule_grounder.ground("put the banana on the box", scene)
    assert _kinds(spec) == [("on", "box_0")]
    assert "box (box_0): neither a container nor a flat top, from its shape" in spec.notes, spec.notes
    assert rule_grounder.ground("move the banana to the box", scene).relations[0].kind == "near"


def test_the_label_decides_only_when_the_geometry_could_not(rule_grounder):
    scene = _box_as(_scene(BANANA, CLOSED_BOX), lambda o: (), "unknown")
    spec = rule_grounder.ground("put the banana on the box", scene)
    assert _kinds(spec) == [("inside", "box_0")]  # "box" names a container; "on" a deep one is inside it
    assert "box (box_0): too little of its shape seen; 'box' read as a container by its label" in spec.notes, spec.notes
    spec = rule_grounder.ground("put the apple in the bowl", _scene(APPLE, BOWL))
    assert "bowl (bowl_0): a container, from the support surfaces the scene gives it" in spec.notes, spec.notes


def test_support_kind_reads_the_evidence():
    from fgs_grounders.relations import support_kind

    scene = _scene(BANANA, CLOSED_BOX)
    box = scene.object("box_0")
    assert support_kind(box) == "flat"  # its supports decide, whatever the evidence
    import dataclasses

    assert support_kind(dataclasses.replace(box, supports=(), support_evidence="geometry")) is None
    assert support_kind(dataclasses.replace(box, supports=(), support_evidence="unknown")) == "container"
