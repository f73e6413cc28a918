"""Property tests of the LLM grounder's HTTP (issue 32): whatever bytes a server sends back -
a valid chat completion corrupted anywhere in its JSON, its status line, its headers or its
framing (a wrong Content-Length, broken chunks, a cut-off body) - the grounder returns a task
or raises one ``FgsError`` line, never another exception, and never waits past its deadline."""

from __future__ import annotations

import copy
import json
import os
import socket
import threading
import time

import pytest
from corruption import corrupted
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fgs_core.errors import FgsError

EXAMPLES = min(1000, int(os.environ.get("FGS_PROPERTY_EXAMPLES", "1500")))  # a loopback exchange each
SETTINGS = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

REPLY = {"object": "apple_0", "object_phrase": "the apple", "error": None,
         "relations": [{"kind": "inside", "reference": "bowl_0", "reference_phrase": "the bowl", "side": None, "frame": None, "weight": 1.0}]}
ENVELOPE = {"id": "chatcmpl-1", "object": "chat.completion", "created": 0, "model": "tiny",
            "choices": [{"index": 0, "message": {"role": "assistant", "content": json.dumps(REPLY)}, "finish_reason": "stop"}]}


class RawServer:
    """Answers every connection with ``self.payload``, byte for byte, after reading the request."""

    def __init__(self):
        self.payload = b""
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.port = self.sock.getsockname()[1]
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            threading.Thread(target=self._answer, args=(conn,), daemon=True).start()

    def _answer(self, conn):
        try:
            conn.settimeout(5)
            data = b""
            while b"\r\n\r\n" not in data:
                part = conn.recv(65536)
                if not part:
                    return
                data += part
            head, _, body = data.partition(b"\r\n\r\n")
            n = next((int(line.split(b":")[1]) for line in head.split(b"\r\n") if line.lower().startswith(b"content-length:")), 0)
            while len(body) < n:
                part = conn.recv(65536)
                if not part:
                    break
                body += part
            conn.sendall(self.payload)
        except OSError:
            pass
        finally:
            conn.close()


def _response(status: bytes, headers: list[bytes], body: bytes) -> bytes:
    return b"HTTP/1.1 " + status + b"\r\n" + b"".join(h + b"\r\n" for h in headers) + b"\r\n" + body


@st.composite
def replies(draw):
    envelope = copy.deepcopy(draw(st.one_of(st.just(ENVELOPE), corrupted(ENVELOPE))))
    content = draw(st.one_of(st.none(), corrupted(REPLY)))
    if content is not None and isinstance(envelope.get("choices"), list) and envelope["choices"] and isinstance(envelope["choices"][0], dict) \
            and isinstance(envelope["choices"][0].get("message"), dict):
        envelope["choices"][0]["message"]["content"] = json.dumps(content)
    body = json.dumps(envelope).encode()
    status = draw(st.sampled_from([b"200 OK", b"200 OK", b"200 OK", b"500 Internal Server Error", b"400 Bad Request", b"301 Moved",
                                   b"307 Temporary Redirect", b"100 Continue", b"204 No Content", b"999 What", b"abc", b""]))
    framing = draw(st.sampled_from(["length", "length", "none", "short", "long", "chunked", "bad_chunk"]))
    headers = [b"Content-Type: application/json"]
    if status.startswith((b"301", b"307")):
        headers.append(b"Location: " + draw(st.sampled_from([b"/v1/chat/completions", b"http://127.0.0.1:1/x", b"http://[bad", b"", b"\x1b[2J"])))
    if framing == "length":
        headers.append(b"Content-Length: %d" % len(body))
    elif framing == "short":
        headers.append(b"Content-Length: %d" % max(0, len(body) - draw(st.integers(1, 50))))
    elif framing == "long":
        headers.append(b"Content-Length: %d" % (len(body) + draw(st.integers(1, 10**9))))
    elif framing in ("chunked", "bad_chunk"):
        headers.append(b"Transfer-Encoding: chunked")
        size = b"%x" % len(body) if framing == "chunked" else draw(st.sampled_from([b"zz", b"-5", b"ffffffffffff", b""]))
        body = size + b"\r\n" + body + b"\r\n0\r\n\r\n"
    raw = _response(status, headers, body)
    cut = draw(st.one_of(st.none(), st.integers(0, len(raw))))
    if cut is not None:
        raw = raw[:cut]
    if draw(st.booleans()) and raw:  # a few stray bytes anywhere
        at = draw(st.integers(0, len(raw)))
        raw = raw[:at] + draw(st.binary(min_size=1, max_size=8)) + raw[at:]
    return raw


@pytest.fixture(scope="module")
def server():
    return RawServer()


@pytest.fixture(scope="module")
def scene():
    from fgs_core.testing.scenes import make_tabletop_scene

    return make_tabletop_scene()


@pytest.fixture(scope="module")
def grounder(server):
    from fgs_grounders.llm import LLMGrounder

    return LLMGrounder(base_url=f"http://127.0.0.1:{server.port}/v1", api_key_env=None, timeout_s=3.0, retries=0,
                       structured_output=False, text_encoder="hash")


@SETTINGS
@given(raw=replies())
def test_any_answer_gives_a_task_or_one_line(server, scene, grounder, raw):
    """The reply path of ``LLMGrounder.ground`` (the request, its answer, the JSON, the schema,
    the scene and the matcher's check), the scene's object list built once."""
    from fgs_grounders.llm import extract_json, validate_reply

    server.payload = raw
    instruction = "put the apple in the bowl"
    messages = [{"role": "user", "content": json.dumps({"instruction": instruction})}]
    t0 = time.monotonic()
    try:
        reply = grounder._complete(messages)
        data = extract_json(reply)
        obj, relations, _, _ = validate_reply(data, scene, instruction)
        grounder._check_choice(instruction, scene, data, obj, relations)
    except FgsError as exc:
        msg = str(exc)
        assert msg and msg.isprintable(), msg
    else:
        assert obj == "apple_0"
    assert time.monotonic() - t0 < 3.5
