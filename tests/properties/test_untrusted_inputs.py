"""Property tests over the inputs a user does not write: random corruptions of valid task
files, capture manifests and model replies give a valid result or one clear error (an
``FgsError``: for a reply, ``InvalidReply``, which asks the model again), one line, never another
exception."""

from __future__ import annotations

import copy
import json
import os
import warnings

import pytest
from corruption import corrupted
from hypothesis import HealthCheck, given, settings

from fgs_core.errors import FgsError

EXAMPLES = int(os.environ.get("FGS_PROPERTY_EXAMPLES", "1500"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def _one_line(exc: BaseException) -> None:
    text = str(exc)
    assert text and "\n" not in text.strip() and "Traceback" not in text, text


# --------------------------------------------------------------------------- task files

pytest.importorskip("pybullet")
import yaml  # noqa: E402

CONF = os.path.join(os.path.dirname(__file__), "..", "..", "conf")
with open(os.path.join(CONF, "task", "apple_to_bowl.yaml")) as _f:
    APPLE = yaml.safe_load(_f)


@SETTINGS
@given(task=corrupted(APPLE))
def test_a_corrupted_task_is_valid_or_one_config_error(task):
    from fgs_sim.task import parse_task

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            t = parse_task(task)
        except FgsError as exc:
            _one_line(exc)
            return
    assert t.name and t.objects


# --------------------------------------------------------------------------- capture manifests


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    from fgs_core.testing.frames import make_observation
    from fgs_recorded.capture import write_capture

    folder = tmp_path_factory.mktemp("cap")
    write_capture(make_observation()[0], str(folder), instruction="put the ball on the box", task="synthetic", seed=1)
    with open(folder / "capture.json") as f:
        return folder, json.load(f)


@SETTINGS
@given(data=__import__("hypothesis").strategies.data())
def test_a_corrupted_capture_manifest_loads_or_is_one_observation_error(capture, data):
    from fgs_core.validation import validate_observation
    from fgs_recorded.capture import read_capture

    folder, manifest = capture
    bad = data.draw(corrupted(manifest))
    path = folder / "capture.json"
    path.write_text(json.dumps(bad))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            obs = read_capture(str(folder))
            validate_observation(obs)  # what every representation runs next
    except FgsError as exc:
        _one_line(exc)
    finally:
        path.write_text(json.dumps(manifest))


# --------------------------------------------------------------------------- model replies

from fgs_core.testing.scenes import make_tabletop_scene  # noqa: E402

SCENE = make_tabletop_scene()
REPLY = {"object": "apple_0", "object_phrase": "the apple", "error": None,
         "relations": [{"kind": "inside", "reference": "bowl_0", "reference_phrase": "the bowl", "side": None, "frame": None, "weight": 1.0},
                       {"kind": "near", "reference": "bowl_0", "reference_phrase": None, "side": "left", "frame": "robot", "weight": 0.5}]}


@SETTINGS
@given(reply=corrupted(REPLY))
def test_a_corrupted_reply_validates_or_asks_again_in_one_line(reply):
    from fgs_grounders.llm import validate_reply

    try:
        validate_reply(copy.deepcopy(reply), SCENE, "put the apple in the bowl")
    except FgsError as exc:  # InvalidReply (asked again) or GroundingError (the model says it cannot)
        _one_line(exc)
