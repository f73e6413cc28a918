"""Spatial words the rule grounder does not read are refused, never replaced by another
relation (issue 32, finding 2): "on the bowl's left side" was grounded as plain `inside`, with
a note that 'left' and 'side' were not understood."""

from __future__ import annotations

import pytest

from fgs_core.errors import GroundingError
from fgs_core.testing.scenes import make_tabletop_scene


@pytest.fixture(scope="module")
def scene():
    return make_tabletop_scene()


def _rels(spec):
    return [(r.kind, r.reference, r.params.get("side")) for r in spec.relations]


@pytest.mark.parametrize("text, side", [
    ("put the apple on the bowl's left side", "left"),
    ("put the apple in the bowl's right edge", "right"),
    ("put the apple into the bowl's front", "front"),
    ("put the apple in the bowl's back-left corner", "back"),
    ("put the apple by the front of the bowl", "front"),
])
def test_a_possessive_place_is_a_region_of_the_reference(rule_grounder, scene, text, side):
    spec = rule_grounder.ground(text, scene)
    rels = _rels(spec)
    assert spec.object_id == "apple_0" and ("near", "bowl_0", side) in rels, rels
    assert not [n for n in spec.notes if "not understood" in n], spec.notes


@pytest.mark.parametrize("text, word", [
    ("put the apple in the bowl's corner", "corner"),   # which corner?
    ("place the apple in the bowl, left side", "left"),
    ("put the apple in the bowl at the top", "top"),
    ("put the apple near the side of the bowl", "side"),
    ("put the apple in the corner", "corner"),
])
def test_an_unread_place_is_refused_with_the_reason(rule_grounder, scene, text, word):
    with pytest.raises(GroundingError, match=rf"'{word}'.* names a place that was not understood; refused"):
        rule_grounder.ground(text, scene)


def test_the_plain_instructions_are_untouched(rule_grounder, scene):
    assert _rels(rule_grounder.ground("put the apple in the bowl", scene)) == [("inside", "bowl_0", None)]
    rels = _rels(rule_grounder.ground("put the apple in the bowl, near the left edge", scene))
    assert rels == [("inside", "bowl_0", None), ("near", "bowl_0", "left")]


def test_an_escape_inside_a_word_cannot_make_it_another_object(rule_grounder, scene):
    """'put the ba<ESC>[2Jnana in the bowl' was matched to the apple (0.52) and the apple moved."""
    with pytest.raises(GroundingError, match="control character"):
        rule_grounder.ground("put the ba\x1b[2Jnana in the bowl", scene)
    with pytest.raises(GroundingError, match="no 'banana'"):
        rule_grounder.ground("put the banana in the bowl", scene)
