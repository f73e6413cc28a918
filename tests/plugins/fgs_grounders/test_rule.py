"""grounder=rule: the conformance suite and the behaviours the docs promise."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.interfaces import GroundingError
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
