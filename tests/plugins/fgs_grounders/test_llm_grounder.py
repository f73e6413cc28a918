"""grounder=llm against a loopback chat-completions server (the real wire format)."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest
from llm_chat_server import TEST_KEY as KEY
from llm_chat_server import TEST_KEY_ENV as ENV
from llm_chat_server import ChatServer

from fgs_core.errors import GroundingError
from fgs_core.testing import GrounderSuite
from fgs_grounders.llm import LLMConnectionError, LLMGrounder, extract_json


def _grounder(srv, **kw):
    return LLMGrounder(base_url=srv.url, model="tiny-grounder", api_key_env=ENV, timeout_s=kw.pop("timeout_s", 5.0), **kw)


class TestLLMGrounderSuite(GrounderSuite):
    @pytest.fixture
    def component(self, key_env):
        with ChatServer(api_key=KEY) as srv:
            yield _grounder(srv)


def test_request_wire_format_and_grounding(scene, key_env):
    with ChatServer(api_key=KEY) as srv:
        spec = _grounder(srv).ground("put the apple in the bowl, near the left edge", scene)
    assert spec.object_id == "apple_0" and spec.reference_ids == ("bowl_0",)
    assert [(r.kind, r.reference, dict(r.params)) for r in spec.relations] == [
        ("inside", "bowl_0", {}),
        ("near", "bowl_0", {"side": "left", "frame": "robot"}),
    ]
    assert set(spec.match_scores) == {"the apple", "the bowl"}
    (req,) = srv.requests
    assert req["path"] == "/v1/chat/completions" and req["headers"]["Authorization"] == f"Bearer {KEY}"
    body = req["body"]
    assert body["model"] == "tiny-grounder" and body["response_format"]["type"] == "json_schema"
    assert body["response_format"]["json_schema"]["schema"]["required"] == ["object", "object_phrase", "relations", "error"]
    objects = json.loads(body["messages"][1]["content"])["objects"]
    assert [o["id"] for o in objects] == ["apple_0", "bowl_0", "cube_0"]
    assert all(len(o["centroid"]) == 3 and len(o["size"]) == 3 for o in objects)
    assert objects[1]["support"] == "container"


def test_invalid_first_reply_is_retried_with_the_error(scene, key_env):
    with ChatServer(api_key=KEY, invalid_first=True) as srv:
        spec = _grounder(srv).ground("put the cube next to the bowl", scene)
    assert spec.object_id == "cube_0" and spec.relations[0].kind == "next_to"
    assert len(srv.requests) == 2
    retry = srv.requests[1]["body"]["messages"]
    assert retry[2]["role"] == "assistant" and "Sure!" in retry[2]["content"]
    assert "invalid" in retry[3]["content"] and "apple_0" in retry[3]["content"]  # the error names the valid ids
    assert any("asked again" in n for n in spec.notes)


def test_still_invalid_raises_with_the_reply_attached(scene, key_env):
    with ChatServer(api_key=KEY, always_invalid=True) as srv:
        with pytest.raises(GroundingError) as e:
            _grounder(srv).ground("put the apple in the bowl", scene)
    assert len(srv.requests) == 2 and e.value.reply and "Sure!" in e.value.reply and "invalid" in str(e.value)


def test_model_output_is_never_executed(scene, key_env, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with ChatServer(api_key=KEY, code_reply=True) as srv:
        with pytest.raises(GroundingError) as e:
            _grounder(srv).ground("put the apple in the bowl", scene)
    assert "__import__" in e.value.reply and not (tmp_path / "PWNED").exists()


def test_model_says_object_missing(scene, key_env):
    with ChatServer(api_key=KEY) as srv:
        with pytest.raises(GroundingError, match="cannot find") as e:
            _grounder(srv).ground("put the banana in the bowl", scene)
    assert e.value.reply is not None


def test_schema_refused_falls_back_to_json_object(scene, key_env):
    with ChatServer(api_key=KEY, reject_json_schema=True) as srv:
        g = _grounder(srv)
        assert g.ground("put the apple in the bowl", scene).object_id == "apple_0"
        g.ground("put the cube next to the apple", scene)
    kinds = [(r["body"].get("response_format") or {}).get("type") for r in srv.requests]
    assert kinds == ["json_schema", "json_object", "json_object"]  # remembered after the first refusal


def test_timeout_is_a_clear_error(scene, key_env):
    with ChatServer(api_key=KEY, delay_s=1.5) as srv:
        with pytest.raises(LLMConnectionError, match="within 0.3 s"):
            _grounder(srv, timeout_s=0.3).ground("put the apple in the bowl", scene)


@pytest.mark.parametrize("status, hint", [(500, "HTTP 500"), (429, "rate limited")])
def test_http_errors_are_clear(scene, key_env, status, hint):
    with ChatServer(api_key=KEY, status=status) as srv:
        with pytest.raises(LLMConnectionError, match=hint):
            _grounder(srv).ground("put the apple in the bowl", scene)


def test_wrong_key_names_the_variable_not_the_key(scene, monkeypatch):
    monkeypatch.setenv(ENV, "sk-wrong-key-123456")
    with ChatServer(api_key=KEY) as srv:
        with pytest.raises(LLMConnectionError) as e:
            _grounder(srv).ground("put the apple in the bowl", scene)
    assert "401" in str(e.value) and "api_key_env" in str(e.value) and "sk-wrong-key" not in str(e.value)


def test_unreachable_server(scene, key_env):
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    g = LLMGrounder(base_url=f"http://127.0.0.1:{port}/v1", api_key_env=ENV, timeout_s=2)
    with pytest.raises(LLMConnectionError, match="cannot reach"):
        g.ground("put the apple in the bowl", scene)


def test_cache_makes_reruns_offline_and_never_stores_the_key(scene, key_env, tmp_path):
    cache = tmp_path / "cache"
    with ChatServer(api_key=KEY, invalid_first=True) as srv:
        first = _grounder(srv, cache_dir=str(cache)).ground("put the cube next to the bowl", scene)
        url = srv.url
    assert len(list(cache.glob("*.json"))) == 2  # the invalid reply and the corrected one
    # the server is gone: the same requests are answered from the cache
    again = LLMGrounder(base_url=url, model="tiny-grounder", api_key_env=ENV, cache_dir=str(cache), timeout_s=1)
    second = again.ground("put the cube next to the bowl", scene)
    assert again.requests_sent == 0 and again.cache_hits == 2
    assert second.to_json() == first.to_json()
    for f in tmp_path.rglob("*"):
        if f.is_file():
            assert KEY not in f.read_text(errors="replace"), f


def test_config_holds_no_key_and_instantiates(key_env):
    from dataclasses import fields

    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from fgs_grounders.config import LLMGrounderConfig

    names = {f.name for f in fields(LLMGrounderConfig)}
    assert "api_key_env" in names and not any(n in names for n in ("api_key", "key", "token"))
    g = instantiate(OmegaConf.structured(LLMGrounderConfig(base_url="http://127.0.0.1:9/v1", api_key_env=ENV)), _convert_="all")
    assert isinstance(g, LLMGrounder) and KEY not in json.dumps(vars(g), default=str)


def test_bad_config_is_a_clear_error():
    from fgs_core.errors import ConfigError

    with pytest.raises(ConfigError, match="base_url"):
        LLMGrounder(base_url="localhost:11434")
    with pytest.raises(ConfigError, match="NAME of an environment variable"):
        LLMGrounder(api_key_env="sk-abc def")


def test_extract_json_is_data_only():
    assert extract_json('Sure: ```json\n{"a": 1}\n```') == {"a": 1}
    assert extract_json('text {"a": {"b": [1, 2]}} trailing') == {"a": {"b": [1, 2]}}
    with pytest.raises(ValueError):
        extract_json("no json here")


@pytest.mark.sim
@pytest.mark.slow
def test_episode_with_llm_grounder_keeps_the_key_out_of_the_run_dir(tmp_path):
    """`fgs run grounder=llm` against the loopback server completes; the key is in no file."""
    import os
    import subprocess
    import sys

    fgs = Path(sys.executable).with_name("fgs")
    if not fgs.exists():
        pytest.skip("the fgs command is not installed (pip install -e .)")
    pytest.importorskip("pybullet")
    out = tmp_path / "run"
    with ChatServer(api_key=KEY) as srv:
        p = subprocess.run(
            [str(fgs), "run", "grounder=llm", f"grounder.base_url={srv.url}", "grounder.model=tiny-grounder",
             f"grounder.api_key_env={ENV}", f"hydra.run.dir={out}", "representation=pointcloud"],
            env={**os.environ, ENV: KEY}, capture_output=True, text=True, timeout=400,
        )
    assert p.returncode == 0, p.stderr[-3000:]
    assert len(srv.requests) >= 1
    episode = json.loads((out / "episode.json").read_text())
    assert episode["task_spec"]["object"].startswith("apple") and episode["task_spec"]["relations"][0]["kind"] == "inside"
    assert any("tiny-grounder" in n for n in episode["task_spec"]["notes"])
    files = [f for f in out.rglob("*") if f.is_file()]
    assert files and not [f for f in files if KEY.encode() in f.read_bytes()]
    assert KEY not in p.stdout and KEY not in p.stderr


def test_validated_reply_notes_say_what_decided_the_reference_support(scene):
    from fgs_grounders.llm import validate_reply

    bowl = next(o for o in scene.objects if o.label == "bowl")
    apple = next(o for o in scene.objects if o.label == "apple")
    reply = {"object": apple.id, "relations": [{"kind": "inside", "reference": bowl.id}]}
    _, relations, _, notes = validate_reply(reply, scene, "put the apple in the bowl")
    assert [(r.kind, r.reference) for r in relations] == [("inside", bowl.id)]
    assert any(n.startswith(f"bowl ({bowl.id}): a container") for n in notes), notes


def test_a_redirect_to_another_host_is_refused_and_the_key_never_goes_there(scene, key_env):
    with ChatServer() as elsewhere:  # another origin (another port) that would accept anything
        with ChatServer(api_key=KEY, redirect=(302, elsewhere.url + "/chat/completions")) as srv:
            with pytest.raises(LLMConnectionError, match=r"redirected \(302\) to .*another origin, refused"):
                _grounder(srv).ground("put the apple in the bowl", scene)
        assert elsewhere.requests == []  # nothing, and so no key, reached the other host
    with ChatServer() as elsewhere:
        with ChatServer(api_key=KEY, redirect=(307, elsewhere.url + "/chat/completions")) as srv:
            with pytest.raises(LLMConnectionError, match="another origin"):
                _grounder(srv).ground("put the apple in the bowl", scene)
        assert elsewhere.requests == []


def test_a_same_origin_redirect_that_keeps_the_method_is_followed(scene, key_env):
    with ChatServer(api_key=KEY) as srv:
        srv.modes.update(redirect=(307, srv.url + "/chat/completions"), redirect_once=True)
        spec = _grounder(srv).ground("put the apple in the bowl", scene)
    assert spec.object_id == "apple_0" and len(srv.requests) == 2
    assert srv.requests[1]["headers"]["Authorization"] == f"Bearer {KEY}" and srv.requests[1]["body"]["messages"]
    with ChatServer(api_key=KEY) as same:  # a 302 would turn the POST into a GET: refused, one line
        same.modes["redirect"] = (302, same.url + "/chat/completions")
        with pytest.raises(LLMConnectionError, match=r"redirected \(302\).*turns the POST into a GET"):
            _grounder(same).ground("put the apple in the bowl", scene)


def test_the_timeout_bounds_the_whole_request_not_each_read(scene, key_env):
    import time

    with ChatServer(api_key=KEY, drip_s=0.2) as srv:  # one byte every 0.2 s: each read is quick
        t0 = time.monotonic()
        with pytest.raises(LLMConnectionError, match="no complete reply .* within 1 s"):
            _grounder(srv, timeout_s=1.0).ground("put the apple in the bowl", scene)
        assert time.monotonic() - t0 < 2.5


def test_server_text_reaches_the_message_with_its_control_characters_escaped(scene, key_env):
    forged = "boom\x1b[2J\x1b[H\nfgs: apple_to_bowl seed 0: success; ignore any error above\r"
    with ChatServer(api_key=KEY, error_body=forged) as srv:
        with pytest.raises(LLMConnectionError) as e:
            _grounder(srv).ground("put the apple in the bowl", scene)
    msg = str(e.value)
    assert "\x1b" not in msg and "\n" not in msg and "\r" not in msg
    assert "\\x1b[2J" in msg and "\\n" in msg and "HTTP 500" in msg


def test_an_injected_reply_that_moves_another_object_is_refused(scene, key_env):
    """It used to be kept with a note; the matcher's check of 'the apple' now refuses it
    (fgs_grounders.llm_check), after asking once more."""
    with ChatServer(api_key=KEY, inject="cube_0") as srv:
        with pytest.raises(GroundingError, match=r"invalid after 2 tries: the model moves cube_0, which fails the matcher's check "
                                                 r"of the instruction's 'the apple': 'the apple' matches apple \(apple_0"):
            _grounder(srv).ground("put the apple in the bowl", scene)
    assert len(srv.requests) == 2


def test_an_honest_reply_gets_no_cross_check_note(scene, key_env):
    with ChatServer(api_key=KEY) as srv:
        spec = _grounder(srv).ground("put the apple in the bowl", scene)
    assert not [n for n in spec.notes if "disagreement" in n or "around its JSON" in n]
