"""The LLM's grounding passes the rule grounder's matching check against the instruction's
own noun phrases (issue 32, finding 2): "the fridge" chosen as the tray (similarity 0.36) and
"the bowl" chosen as the cup were accepted without a note."""

from __future__ import annotations

import pytest
from llm_chat_server import TEST_KEY as KEY
from llm_chat_server import TEST_KEY_ENV as ENV
from llm_chat_server import ChatServer

from fgs_core.errors import GroundingError
from fgs_core.testing.scenes import WORKSPACE, _obj, box_points, sphere_points
from fgs_core.types import Scene
from fgs_grounders.llm import LLMGrounder


@pytest.fixture(scope="module")
def scene():
    apple = sphere_points([0.5, 0.15, 0.04], 0.04)
    tray = box_points([0.5, -0.12, 0.01], [0.2, 0.14, 0.02])
    cup = box_points([0.38, 0.0, 0.04], [0.06, 0.06, 0.08])
    objs = [_obj("apple_0", "apple", apple, [0.8, 0.1, 0.1], 0), _obj("tray_0", "tray", tray, [0.5, 0.4, 0.2], len(apple)),
            _obj("cup_0", "cup", cup, [0.9, 0.9, 0.9], len(apple) + len(tray))]
    return Scene(objects=objs, background=None, workspace=WORKSPACE, table_height=0.0)



def _reply(obj, kind, ref, obj_phrase="the apple", ref_phrase=None):
    return {"object": obj, "object_phrase": obj_phrase, "error": None,
            "relations": [{"kind": kind, "reference": ref, "reference_phrase": ref_phrase, "side": None, "frame": None, "weight": 1.0}]}


def _ground(reply, instruction, scene):
    with ChatServer(api_key=KEY, reply_object=reply) as srv:
        g = LLMGrounder(base_url=srv.url, model="tiny-grounder", api_key_env=ENV, timeout_s=10)
        return g.ground(instruction, scene)


def test_the_fridge_chosen_as_the_tray_is_refused_with_the_matchers_reason(scene, key_env):
    with pytest.raises(GroundingError, match=r"reference tray_0 fails the matcher's check .*no object in the scene matches "
                                             r"'the fridge' \(best: tray \(tray_0\) 0\.3\d"):
        _ground(_reply("apple_0", "on", "tray_0", ref_phrase="the tray"), "put the apple in the fridge", scene)


def test_the_bowl_chosen_as_the_cup_is_refused(scene, key_env):
    with pytest.raises(GroundingError, match=r"reference cup_0 fails the matcher's check .*there is no 'bowl' in the scene"):
        _ground(_reply("apple_0", "inside", "cup_0", ref_phrase="the bowl"), "put the apple in the bowl", scene)


def test_a_moved_object_the_instruction_does_not_name_is_refused(scene, key_env):
    with pytest.raises(GroundingError, match=r"the model moves cup_0, which fails the matcher's check of the instruction's 'the apple'"):
        _ground(_reply("cup_0", "on", "tray_0", obj_phrase="the apple"), "put the apple on the tray", scene)


def test_an_honest_reply_passes_the_check(scene, key_env):
    spec = _ground(_reply("apple_0", "on", "tray_0", ref_phrase="the tray"), "put the apple on the tray", scene)
    assert spec.object_id == "apple_0" and spec.reference_ids == ("tray_0",)


def test_when_the_parser_cannot_read_it_the_models_phrases_must_be_the_instructions_words(scene, key_env):
    # no verb, no preposition the grammar knows: the model's phrases stand in, if they are in the instruction
    spec = _ground(_reply("apple_0", "on", "tray_0", obj_phrase="apple", ref_phrase="tray"), "apple -> tray", scene)
    assert spec.object_id == "apple_0"
    with pytest.raises(GroundingError, match="no words of the instruction name tray_0"):
        _ground(_reply("apple_0", "on", "tray_0", obj_phrase="apple", ref_phrase="tray"), "apple -> fridge", scene)


def test_an_instruction_with_a_control_character_is_refused_before_any_request(scene, key_env):
    with ChatServer(api_key=KEY) as srv:
        g = LLMGrounder(base_url=srv.url, model="tiny-grounder", api_key_env=ENV, timeout_s=10)
        with pytest.raises(GroundingError, match=r"holds the control character \\x1b at position 11"):
            g.ground("put the ban\x1b[2Jana on the tray", scene)
        assert srv.requests == []
