"""The LLM grounder's HTTP has hard bounds (issue 32, finding 1), against a real loopback
server speaking HTTP: one deadline for the whole exchange (an error body that drips too), a cap
on the answer's size (a 400 MB answer is refused unread), the URL's port checked (never wrapped
onto another port), the key only to the configured origin."""

from __future__ import annotations

import socket
import time
import tracemalloc

import pytest
from llm_chat_server import TEST_KEY as KEY
from llm_chat_server import TEST_KEY_ENV as ENV
from llm_chat_server import ChatServer

from fgs_core.errors import ConfigError
from fgs_grounders.bounded_http import BadURL, parse_endpoint
from fgs_grounders.llm import LLMConnectionError, LLMGrounder


def _grounder(url, **kw):
    return LLMGrounder(base_url=url, model="tiny-grounder", api_key_env=ENV, text_encoder="hash", **kw)


def test_an_error_body_that_drips_ends_at_the_deadline(scene, key_env):
    """A 500 whose body comes one byte every 2 s: the error used to be read outside the
    request's deadline, with no bound at all."""
    with ChatServer(api_key=KEY, error_drip_s=2.0) as srv:
        t0 = time.monotonic()
        with pytest.raises(LLMConnectionError, match=r"no complete reply .* within 1.5 s \(grounder.timeout_s\)"):
            _grounder(srv.url, timeout_s=1.5).ground("put the apple in the bowl", scene)
        assert time.monotonic() - t0 < 2.5


def test_a_quick_error_body_is_still_shown(scene, key_env):
    with ChatServer(api_key=KEY, status=503) as srv:
        with pytest.raises(LLMConnectionError, match="HTTP 503: .*server had an error"):
            _grounder(srv.url, timeout_s=5).ground("put the apple in the bowl", scene)


@pytest.mark.parametrize("announce", [True, False])
def test_a_400_mb_answer_is_refused_without_being_read(scene, key_env, announce):
    n = 400 * 1024 * 1024
    with ChatServer(api_key=KEY, huge=(n, announce)) as srv:
        tracemalloc.start()
        try:
            with pytest.raises(LLMConnectionError, match="above grounder.max_reply_bytes=4000000"):
                _grounder(srv.url, timeout_s=20).ground("put the apple in the bowl", scene)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        time.sleep(0.2)
        sent = getattr(srv, "huge_sent", 0)
    assert peak < 30e6, f"{peak / 1e6:.0f} MB allocated while refusing the answer"
    assert sent < 64e6, f"the server got {sent / 1e6:.0f} MB out: the answer was read"


def test_the_size_cap_is_an_option(scene, key_env):
    with ChatServer(api_key=KEY) as srv:  # an ordinary answer is about 600 bytes
        with pytest.raises(LLMConnectionError, match="max_reply_bytes=200"):
            _grounder(srv.url, timeout_s=5, max_reply_bytes=200).ground("put the apple in the bowl", scene)
        assert _grounder(srv.url, timeout_s=5).ground("put the apple in the bowl", scene).object_id == "apple_0"


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_a_port_out_of_range_is_refused_and_nothing_is_sent_to_another_port(key_env):
    """``:99999`` was sent, key and all, to port 99999 - 65536 = 34463."""
    try:
        other = ChatServer(port=99999 - 65536)
        other.__enter__()
    except OSError:  # that port is taken here: the refusal is still checked
        other = None
    try:
        with pytest.raises(ConfigError, match=r"grounder.base_url=.*port 99999, outside 1..65535"):
            _grounder("http://127.0.0.1:99999/v1")
        if other is not None:
            assert other.requests == []
    finally:
        if other is not None:
            other.__exit__(None, None, None)


@pytest.mark.parametrize("url, why", [
    ("http://127.0.0.1:0/v1", "outside 1..65535"),
    ("http://127.0.0.1:-1/v1", "not a number"),
    ("http://127.0.0.1:80a/v1", "not a number"),
    ("http://user:pw@127.0.0.1:8080/v1", "user name or password"),
    ("http:///v1", "names no host"),
    ("ftp://127.0.0.1/v1", "scheme 'ftp'"),
    ("http://127.0.0.1:8080/v1?x=1", "query"),
    ("http://127.0.0.1:8080/v1\r\nX: y", "control characters"),
    ("http://exa mple.com/v1", "white space"),
])
def test_urls_are_parsed_and_checked(url, why):
    with pytest.raises(ConfigError, match=why):
        _grounder(url)


def test_a_good_url_keeps_its_origin():
    ep = parse_endpoint("https://API.example.com/v1/")
    assert ep.origin == ("https", "api.example.com", 443) and ep.join("chat/completions").path == "/v1/chat/completions"
    assert parse_endpoint("http://[::1]:8080/v1").port == 8080
    with pytest.raises(BadURL):
        parse_endpoint("http://127.0.0.1:65536/v1")


def test_a_redirect_to_another_port_of_the_same_host_gets_no_key(scene, key_env):
    with ChatServer() as elsewhere:
        with ChatServer(api_key=KEY, redirect=(307, elsewhere.url.replace("127.0.0.1", "localhost") + "/chat/completions")) as srv:
            with pytest.raises(LLMConnectionError, match="another origin"):
                _grounder(srv.url, timeout_s=5).ground("put the apple in the bowl", scene)
        assert elsewhere.requests == []


def test_a_redirect_loop_ends(scene, key_env):
    with ChatServer(api_key=KEY) as srv:
        srv.modes["redirect"] = (307, srv.url + "/chat/completions")
        with pytest.raises(LLMConnectionError, match="more than 3 redirects"):
            _grounder(srv.url, timeout_s=5).ground("put the apple in the bowl", scene)
        assert len(srv.requests) == 4
