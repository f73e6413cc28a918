"""The grammar of grounder=rule, without a scene (no text model needed)."""

from __future__ import annotations

import pytest

from fgs_core.errors import GroundingError
from fgs_grounders.parse import parse, tokenize


def test_tokenize_normalises():
    assert tokenize("Could you put the Apple into the bowl?!") == ["could", "you", "put", "the", "apple", "into", "the", "bowl"]
    assert tokenize("put it on to the centre") == ["put", "it", "onto", "the", "center"]


@pytest.mark.parametrize(
    "text, moved, kinds",
    [
        ("put the apple in the bowl", "apple", ["inside"]),
        ("I'd like you to put the sponge on top of the tray, please", "sponge", ["on"]),
        ("Please pick up the cutter and place it in the box", "cutter", ["inside"]),
        ("grab the red apple, then drop it into the bowl", "apple", ["inside"]),
        ("the apple should go in the bowl", "apple", ["inside"]),
        ("move the mug to the left of the plate", "mug", ["left_of"]),
        ("place the mug on the left side of the plate", "mug", ["left_of"]),
        ("put the apple in the bowl, near the left edge", "apple", ["inside"]),
        ("put the apple in the middle of the tray", "apple", ["within"]),
        ("move the apple away from the cup", "apple", ["away_from"]),
        ("take the apple to the bowl", "apple", ["default"]),
        ("stand the mug upright next to the plate", "mug", ["upright", "next_to"]),
        ("put the cutter in the box and align it with the box", "cutter", ["inside", "aligned_with"]),
    ],
)
def test_structure(text, moved, kinds):
    p = parse(text)
    assert p.moved.core == moved
    assert [c.kind for c in p.clauses] == kinds


def test_noun_phrase_attributes():
    p = parse("put the larger red box on the left into the bowl")
    np_ = p.moved
    assert (np_.core, np_.colors, np_.sizes, np_.post_positions) == ("box", ["red"], [("volume", 1)], [("left", False)])
    assert parse("put the box cutter in the box").moved.head == "cutter"
    assert parse("put a piece of fruit in the bowl").moved.core == "fruit"
    assert parse("put the one on the right in the bowl").moved.generic


def test_regions_and_frames():
    p = parse("put the apple in the bowl, in the back left corner")
    assert p.clauses[0].regions == ["back_left_corner"]
    p = parse("put the mug behind the plate as seen from camera front")
    assert p.frame == {"frame": "camera:front"} and p.clauses[0].np.core == "plate"


@pytest.mark.parametrize("text", ["", "   ", "x" * 400, "pick up the apple", "Mets la pomme dans le bol", "put it in the bowl"])
def test_parse_errors(text):
    with pytest.raises(GroundingError):
        parse(text)


def test_second_moved_object_in_the_goal():
    with pytest.raises(GroundingError, match="one object at a time"):
        parse("put the apple in the bowl and the sponge on the tray")
    assert [n.core for n in parse("put the apple and the sponge in the bowl").moved.conjoined] == ["sponge"]
