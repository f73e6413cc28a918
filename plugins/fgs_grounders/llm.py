"""``grounder=llm``: grounding through any OpenAI-compatible chat-completions endpoint.

The request carries the instruction and the scene's object list (ids, labels, centroids, sizes,
support kinds, colour names) and asks for JSON matching ``task_schema()`` (``response_format``
``json_schema`` when ``structured_output`` is set; a server that refuses it is asked again with
``json_object``, then with no ``response_format``). The reply is parsed as JSON data and
validated against the scene: it is never executed. An invalid reply is sent back once (``retries``)
with the validation error; if it is still invalid, ``GroundingError`` carries the reply.

The API key is read from the environment variable named by ``api_key_env`` at request time. It is
not stored on the grounder, in the cache, in notes or in error messages.

With ``cache_dir`` set, each reply is stored as ``<sha256 of the request>.json`` (the request
body and the reply, no headers), so a rerun of the same requests is offline and reproducible.
HTTP goes through ``fgs_grounders.bounded_http`` (the standard library's ``http.client``, bounded).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path
from typing import Any

from fgs_core.app.atomic import write_json
from fgs_core.app.records import read_cache_entry
from fgs_core.config import component_options
from fgs_core.errors import ConfigError, GroundingError
from fgs_core.relations import relation_kinds, relation_plugins
from fgs_core.safe_text import clean_text, printable
from fgs_core.types import Relation, Scene, TaskSpec
from fgs_grounders.config import LLMGrounderConfig
from fgs_grounders.matching import describe_colors, describe_scene
from fgs_grounders.parse import instruction_nouns
from fgs_grounders.relations import fit_relation_to_reference, support_kind, support_note

__all__ = ["LLMGrounder", "LLMConnectionError", "InvalidReply", "task_schema", "system_prompt", "validate_reply", "extract_json"]

log = logging.getLogger(__name__)

SIDES = ("left", "right", "front", "back", "center")


def task_schema() -> dict[str, Any]:
    """The JSON schema of a reply: its relation kinds are the registered ones
    (``fgs_core.relations.relation_kinds()``), a plugin's included."""
    return {
        "type": "object",
        "additionalProperties": False,
        "required": ["object", "object_phrase", "relations", "error"],
        "properties": {
            "object": {"type": ["string", "null"], "description": "id of the object to move (from the object list)"},
            "object_phrase": {"type": ["string", "null"], "description": "the words of the instruction that name it"},
            "relations": {
                "type": "array",
                "items": {
                    "type": "object",
                    "additionalProperties": False,
                    "required": ["kind", "reference", "reference_phrase", "side", "frame", "weight"],
                    "properties": {
                        "kind": {"type": "string", "enum": list(relation_kinds())},
                        "reference": {"type": ["string", "null"], "description": "id of the reference object; null only for upright"},
                        "reference_phrase": {"type": ["string", "null"]},
                        "side": {"type": ["string", "null"], "enum": [*SIDES, None], "description": "for near/next_to: a side of the reference"},
                        "frame": {"type": ["string", "null"], "description": "robot or camera:NAME, for left_of/right_of/in_front_of/behind"},
                        "weight": {"type": ["number", "null"]},
                    },
                },
            },
            "error": {"type": ["string", "null"], "description": "why the instruction cannot be grounded, else null"},
        },
    }


_PROMPT = """You ground pick-and-place instructions for a robot arm in a tabletop scene.
You receive JSON with the instruction and the scene's objects (id, label, centroid and size in metres,
support: "container", "flat" or null, colour). Reply with ONE JSON object and nothing else:
{"object": <id of the ONE object to move>, "object_phrase": <its words in the instruction>,
 "relations": [{"kind": <one of %(kinds)s>, "reference": <id or null (upright only)>,
                "reference_phrase": <words>, "side": <left|right|front|back|center|null>,
                "frame": <"robot" or "camera:NAME" or null>, "weight": <number or null>}],
 "error": null}
Conventions: world z up; the robot is at the origin looking along +x; left is +y, right is -y,
in front of is towards the robot (-x), behind is away from it (+x). "inside" needs a container,
"on" a flat support. A region of a reference ("in the bowl, near the left edge") is a second relation
{"kind": "near", "reference": <the same id>, "side": "left"}. Use only ids from the list.
If the instruction names an object that is not in the list, moves more than one object, or is not an
instruction, reply {"object": null, "object_phrase": null, "relations": [], "error": <short reason>}."""


def system_prompt() -> str:
    """The system prompt: the registered kinds, and for a kind a plugin registers (not
    ``fgs_relations``, whose kinds the conventions already explain) its summary."""
    kinds = relation_kinds()
    text = _PROMPT % {"kinds": ", ".join(kinds)}
    by = relation_plugins()
    extra = [f'"{k}": {v.summary}' + ("" if v.needs_reference else " (no reference)")
             for k, v in kinds.items() if not by[k].startswith("fgs_relations")]
    if extra:
        text += "\nOther kinds: " + "; ".join(extra) + "."
    return text


class InvalidReply(GroundingError, ValueError):
    """The model's reply does not match the schema or the scene; its message is what the
    grounder sends back to the model when it asks again (an ``FgsError``, and a ``ValueError``
    for callers of ``extract_json``/``validate_reply`` that catch that)."""


class LLMConnectionError(GroundingError):
    """The endpoint could not be reached, timed out or answered with an HTTP error."""


# ----------------------------------------------------------------------------- parsing


def extract_json(text: str) -> Any:
    """The first JSON object in ``text`` (code fences and surrounding prose allowed), parsed
    with ``json`` (data only). Raises ``InvalidReply`` when there is none."""
    if not isinstance(text, str) or not text.strip():
        raise InvalidReply("the reply is empty")
    s = text.strip()
    if s.startswith("```"):
        s = s.split("\n", 1)[1] if "\n" in s else s[3:]
        s = s.rsplit("```", 1)[0]
    dec = json.JSONDecoder()
    start = s.find("{")
    while start >= 0:
        try:
            obj, _ = dec.raw_decode(s[start:])
            return obj
        except json.JSONDecodeError:
            start = s.find("{", start + 1)
    raise InvalidReply("the reply contains no JSON object")


def validate_reply(data: Any, scene: Scene, instruction: str, default_frame: str = "robot") -> tuple[str, list[Relation], dict, list[str]]:
    """Check a parsed reply against ``TASK_SCHEMA`` and the scene. Returns the moved object id,
    the relations (container/flat reinterpretation applied), the match scores per phrase and
    notes. Raises ``InvalidReply`` (a message fit to send back to the model) when invalid, and
    ``GroundingError`` when the model itself says the instruction cannot be grounded."""
    if not isinstance(data, dict):
        raise InvalidReply(f"the reply must be a JSON object, got {type(data).__name__}")
    schema = task_schema()
    kinds = relation_kinds()
    unknown = set(data) - set(schema["properties"])
    if unknown:
        raise InvalidReply(f"unknown keys {sorted(unknown)}; allowed: {sorted(schema['properties'])}")
    ids = [o.id for o in scene.objects]
    err = data.get("error")
    if err not in (None, ""):
        if data.get("object") in (None, ""):
            raise GroundingError(f"the language model could not ground {instruction!r}: {printable(err)}; the scene has: {describe_scene(scene)}",
                                 candidates=ids)
        raise InvalidReply("'error' must be null when 'object' is given")
    obj = data.get("object")
    if not isinstance(obj, str) or obj not in ids:
        raise InvalidReply(f"'object' must be one of the ids {ids}, got {obj!r}")
    rels = data.get("relations")
    if not isinstance(rels, list) or not rels:
        raise InvalidReply("'relations' must be a non-empty list")
    notes: list[str] = []
    relations: list[Relation] = []
    match_scores: dict[str, dict[str, float]] = {}
    phrase = data.get("object_phrase")
    if isinstance(phrase, str) and phrase.strip():
        match_scores[phrase.strip()] = {k: round(float(v), 4) for k, v in scene.query(phrase).items()}
    for k, r in enumerate(rels):
        where = f"relations[{k}]"
        if not isinstance(r, dict):
            raise InvalidReply(f"{where} must be an object")
        extra = set(r) - set(schema["properties"]["relations"]["items"]["properties"])
        if extra:
            raise InvalidReply(f"{where}: unknown keys {sorted(extra)}")
        kind = r.get("kind")
        if not isinstance(kind, str) or kind not in kinds:
            raise InvalidReply(f"{where}.kind must be one of {list(kinds)}, got {kind!r}")
        spec = kinds[kind]
        ref = r.get("reference")
        if not spec.needs_reference:
            if ref not in (None, ""):
                raise InvalidReply(f"{where}: {kind} takes no reference (null), got {ref!r}")
            ref = None
        else:
            if not isinstance(ref, str) or ref not in ids:
                raise InvalidReply(f"{where}.reference must be one of the ids {ids}, got {ref!r}")
            if ref == obj:
                raise InvalidReply(f"{where}.reference is the moved object {obj!r} itself")
        params: dict[str, Any] = {}
        side = r.get("side")
        if side not in (None, ""):
            if "side" not in spec.params or side not in SIDES:
                with_side = [k for k, v in kinds.items() if "side" in v.params]
                raise InvalidReply(f"{where}.side must be null, or one of {list(SIDES)} for {'/'.join(with_side)}, got {side!r} for {kind}")
            params["side"] = side
        frame = r.get("frame")
        if spec.direction is not None or "side" in params:
            frame = frame or default_frame
            if not isinstance(frame, str) or not (frame == "robot" or (frame.startswith("camera:") and len(frame) > 7)):
                raise InvalidReply(f"{where}.frame must be 'robot' or 'camera:NAME', got {frame!r}")
            params["frame"] = frame
        w = r.get("weight")
        if w is None:
            w = 1.0
        if not isinstance(w, (int, float)) or isinstance(w, bool) or not (0.0 < float(w) <= 10.0):
            raise InvalidReply(f"{where}.weight must be a number in (0, 10] or null, got {w!r}")
        if ref is not None and kind in ("inside", "on"):
            if support_note(scene.object(ref)) not in notes:  # shape or label: say which decided
                notes.append(support_note(scene.object(ref)))
            kind2, note = fit_relation_to_reference(kind, kind, scene.object(ref))
            if note:
                notes.append(note)
            kind = kind2
        relations.append(Relation(kind=kind, subject=obj, reference=ref, params=params, weight=float(w)))
        rp = r.get("reference_phrase")
        if ref is not None and isinstance(rp, str) and rp.strip() and rp.strip() not in match_scores:
            match_scores[rp.strip()] = {i: round(float(v), 4) for i, v in scene.query(rp).items()}
    return obj, relations, match_scores, notes


# ----------------------------------------------------------------------------- grounder


class LLMGrounder:
    """Grounds instructions with a chat-completions model (see the module docstring).

    Constructor arguments are the fields of ``LLMGrounderConfig``.
    """

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_grounders.config.LLMGrounderConfig``, declared there once."""
        opt = self.options = component_options(LLMGrounderConfig, options, "grounder=llm")
        from fgs_grounders.bounded_http import BadURL, parse_endpoint

        try:
            self.endpoint = parse_endpoint(opt.base_url).join("chat/completions")
        except BadURL as exc:
            raise ConfigError(f"grounder.base_url={printable(opt.base_url)!r} {exc}") from None
        if opt.api_key_env is not None and (not isinstance(opt.api_key_env, str) or not opt.api_key_env.replace("_", "").isalnum()):
            raise ConfigError(
                "grounder.api_key_env is the NAME of an environment variable (e.g. OPENAI_API_KEY), not the key; got an invalid name"
            )
        if any(k.lower() == "authorization" for k in (opt.extra_headers or {})):
            raise ConfigError("grounder.extra_headers must not hold Authorization: put the key in the variable named by api_key_env")
        self.base_url = opt.base_url.rstrip("/")
        self.model = str(opt.model)
        self.api_key_env = opt.api_key_env
        self.timeout_s = opt.timeout_s
        self.max_reply_bytes = opt.max_reply_bytes
        self.temperature = opt.temperature
        self.max_tokens = opt.max_tokens
        self.retries = max(0, opt.retries)
        self.cache_dir = Path(opt.cache_dir) if opt.cache_dir else None
        self.max_chars = opt.max_chars
        self.default_frame = opt.default_frame
        self.extra_headers = dict(opt.extra_headers or {})
        self.extra_body = dict(opt.extra_body or {})
        from fgs_grounders.matching import ObjectMatcher

        self.matcher = ObjectMatcher(encoder=opt.text_encoder, min_score=opt.min_score, margin=opt.ambiguity_margin, pick_best=opt.pick_best,
                                     confidence_margin=opt.confidence_margin)  # checks the model's choice (llm_check)
        # response_format levels, best first; a server that refuses one moves down the list
        self._formats: list[str] = ["json_schema", "json_object", "none"] if opt.structured_output else ["none"]
        self.requests_sent = 0
        self.cache_hits = 0

    # -- request
    @property
    def url(self) -> str:
        return f"{self.base_url}/chat/completions"

    def scene_payload(self, scene: Scene) -> list[dict]:
        """The object list the model sees: ids, labels, centroids and sizes (m), supports, colours."""
        out = []
        for o in scene.objects:
            ext = o.bounds.extent
            out.append(
                {
                    "id": o.id,
                    "label": o.label,
                    "centroid": [round(float(v), 3) for v in o.centroid],
                    "size": [round(float(v), 3) for v in ext],
                    "support": support_kind(o),
                    "color": describe_colors(o),
                }
            )
        return out

    def _body(self, messages: list[dict], fmt: str) -> dict:
        body: dict[str, Any] = {"model": self.model, "messages": messages, "temperature": self.temperature, "max_tokens": self.max_tokens}
        if fmt == "json_schema":
            body["response_format"] = {"type": "json_schema", "json_schema": {"name": "task_spec", "strict": True, "schema": task_schema()}}
        elif fmt == "json_object":
            body["response_format"] = {"type": "json_object"}
        body.update(self.extra_body)
        return body

    def _key(self) -> str | None:
        if not self.api_key_env:
            return None
        return os.environ.get(self.api_key_env) or None

    def _redact(self, text: str) -> str:
        key = self._key()
        return text.replace(key, "***") if key else text

    def _post(self, body: dict) -> dict:
        """POST ``body`` and parse the JSON answer, through ``fgs_grounders.bounded_http``: one
        deadline (``timeout_s``) for the whole exchange, error bodies included; an answer above
        ``max_reply_bytes`` refused unread; a redirect followed only to the configured origin
        with its method kept (307/308), so the key reaches no other host or port; what the
        server sends shown with its control characters escaped."""
        from fgs_grounders import bounded_http as H

        data = json.dumps(body).encode("utf-8")
        headers = {"Content-Type": "application/json", "Accept": "application/json", **self.extra_headers}
        key = self._key()
        if key:
            headers["Authorization"] = f"Bearer {key}"
        self.requests_sent += 1
        try:
            answer = H.post(self.endpoint, data, headers, timeout_s=self.timeout_s, max_bytes=self.max_reply_bytes)
        except H.Timeout:
            raise LLMConnectionError(f"no complete reply from {self.url} within {self.timeout_s:g} s (grounder.timeout_s)") from None
        except H.TooLarge as e:
            how = "announces" if e.announced else "sent more than"
            raise LLMConnectionError(f"{self.url} {how} {e.size if e.announced else e.cap} bytes, above grounder.max_reply_bytes="
                                     f"{e.cap}; refused without reading it (raise max_reply_bytes if the server is right)") from None
        except H.RedirectRefused as e:
            raise LLMConnectionError(f"{self.url} redirected ({e.code}) to {printable(e.target)}: {e.why}; "
                                     "set grounder.base_url to the address that answers") from None
        except H.Unreachable as e:
            raise LLMConnectionError(f"cannot reach {self.url}: {printable(self._redact(str(e)))} "
                                     "(check grounder.base_url and that the server runs)") from None
        except H.Broken as e:
            raise LLMConnectionError(f"the connection to {self.url} broke: {printable(self._redact(str(e)))[:200]}") from None
        text = answer.body.decode("utf-8", errors="replace")
        if not 200 <= answer.status < 300:
            raise _HTTPStatus(answer.status, printable(self._redact(text[:500])))
        try:
            return json.loads(text)
        except (json.JSONDecodeError, RecursionError):
            raise LLMConnectionError(f"{self.url} answered with something that is not JSON: {printable(self._redact(text[:200]))}") from None

    def _cache_path(self, body: dict) -> Path | None:
        if self.cache_dir is None:
            return None
        h = hashlib.sha256(json.dumps({"url": self.url, "body": body}, sort_keys=True).encode("utf-8")).hexdigest()
        return self.cache_dir / f"{h}.json"

    def _complete(self, messages: list[dict]) -> str:
        """The assistant's reply text for ``messages`` (cached when ``cache_dir`` is set)."""
        while True:
            fmt = self._formats[0]
            body = self._body(messages, fmt)
            path = self._cache_path(body)
            cached = read_cache_entry(str(path), {"reply": str}) if path is not None and path.is_file() else None
            if cached is not None:  # a corrupt entry is a miss (with a warning) and is written again
                self.cache_hits += 1
                return cached["reply"]
            try:
                resp = self._post(body)
            except _HTTPStatus as e:
                if e.code in (400, 422) and fmt != "none" and len(self._formats) > 1 and _mentions_format(e.detail):
                    log.info("%s refused response_format %s; retrying with %s", self.url, fmt, self._formats[1])
                    self._formats.pop(0)
                    continue
                hint = {401: " (check the key in the variable named by grounder.api_key_env)", 403: " (the key is not allowed to use this model)",
                        404: " (check grounder.base_url and grounder.model)", 429: " (rate limited: try again later)"}.get(e.code, "")
                raise LLMConnectionError(f"{self.url} answered HTTP {e.code}{hint}: {e.detail}") from None
            reply = _reply_text(resp)
            if reply is None:
                raise LLMConnectionError(f"{self.url} sent no message content: {self._redact(json.dumps(resp)[:300])}")
            if path is not None:
                self.cache_dir.mkdir(parents=True, exist_ok=True)
                write_json(str(path), {"request": body, "reply": reply}, indent=1)
            return reply

    def _check_choice(self, instruction: str, scene: Scene, data: dict, obj: str, relations: list[Relation]) -> list[str]:
        """The model's objects through the rule grounder's matcher (``fgs_grounders.llm_check``);
        ``ChoiceRefused`` (an ``InvalidReply``: asked again) when one fails."""
        from fgs_grounders.llm_check import check_choice

        refs = [r.reference for r in relations if r.reference is not None]
        phrases = [r.get("reference_phrase") for r in data.get("relations") or () if isinstance(r, dict)]
        return check_choice(self.matcher, instruction, scene, obj, refs, data.get("object_phrase"), phrases)

    # -- grounding
    def nouns(self, instruction: str) -> list[str]:
        """The object names ``instruction`` uses, for a detector's vocabulary: read by the rule
        grounder's parser (no request is sent before the scene exists)."""
        return instruction_nouns(instruction, max_chars=self.max_chars)

    def ground_plan(self, instruction: str, scene: Scene):
        """A ``TaskPlan``: several goals asked as a plan (``fgs_grounders.llm_plan``); an
        instruction with one goal is exactly ``ground``'s request and reply."""
        from fgs_grounders.llm_plan import ground_plan_llm

        return ground_plan_llm(self, instruction, scene)

    def ground(self, instruction: str, scene: Scene) -> TaskSpec:
        """Ask the model, validate its JSON reply against the scene, retry once with the error."""
        instruction = clean_text(instruction if instruction is None or isinstance(instruction, str) else str(instruction),
                                 "instruction", GroundingError)
        if not instruction:
            raise GroundingError("the instruction is empty; say which object to move and where, e.g. 'put the apple in the bowl'")
        if len(instruction) > self.max_chars:
            raise GroundingError(f"the instruction is {len(instruction)} characters long (limit {self.max_chars})")
        if not scene.objects:
            raise GroundingError(f"the scene has no objects to ground {instruction!r} in")
        user = json.dumps({"instruction": instruction, "objects": self.scene_payload(scene)})
        messages = [{"role": "system", "content": system_prompt()}, {"role": "user", "content": user}]
        notes: list[str] = []
        for attempt in range(self.retries + 1):
            reply = self._complete(messages)
            try:
                data = extract_json(reply)
                obj, relations, match_scores, vnotes = validate_reply(data, scene, instruction, self.default_frame)
                vnotes += self._check_choice(instruction, scene, data, obj, relations)
            except InvalidReply as e:  # before GroundingError, which it is: this one asks again
                if attempt >= self.retries:
                    raise GroundingError(
                        f"the language model's reply for {instruction!r} is invalid after {attempt + 1} tries: {e}",
                        reply=reply,
                    ) from None
                notes.append(f"reply {attempt + 1} was invalid ({e}); asked again")
                messages = messages + [
                    {"role": "assistant", "content": reply},
                    {"role": "user", "content": f"That reply is invalid: {e}. Reply again with only the JSON object described."},
                ]
                continue
            except GroundingError as e:  # the model says the instruction cannot be grounded
                e.reply = reply
                raise
            checks = _cross_checks(reply, instruction, scene, obj)
            for n in checks:
                log.warning("%s", n)
            notes += checks
            refs = tuple(dict.fromkeys(r.reference for r in relations if r.reference is not None))
            return TaskSpec(
                instruction=instruction,
                object_id=obj,
                reference_ids=refs,
                relations=tuple(relations),
                match_scores=match_scores,
                notes=tuple(notes + vnotes + [f"grounded by {self.model} at {self.base_url}"]),
            )
        raise AssertionError("unreachable")  # pragma: no cover


def _cross_checks(reply: str, instruction: str, scene: Scene, obj: str) -> list[str]:
    """Notes where the reply does not look like an answer to this instruction: text around
    its JSON (where an injected instruction would sit), and a moved object that the
    instruction's first noun (read by the rule grounder's parser) does not match best."""
    notes = []
    s = reply.strip()
    if s.startswith("```"):
        s = s.split("\n", 1)[1] if "\n" in s else ""
        s = s.rsplit("```", 1)[0]
    start, end = s.find("{"), s.rfind("}")
    around = (s[:start] + " " + s[end + 1:]).strip() if start >= 0 else s
    if around:
        notes.append(f"the model's reply had text around its JSON, ignored: {printable(around[:120])!r}")
    nouns = instruction_nouns(instruction)
    if nouns:
        scores = scene.query(nouns[0])
        if scores:
            best = max(scores, key=scores.get)
            if best != obj and scores[best] > scores.get(obj, 0.0):
                label = {o.id: o.label for o in scene.objects}
                notes.append(
                    f"disagreement: the model moves {obj} ({label.get(obj)}) but the instruction's first noun "
                    f"{nouns[0]!r} matches {best} ({label.get(best)}) best ({scores[best]:.2f} against {scores.get(obj, 0.0):.2f}); "
                    "check the grounding before the robot acts"
                )
    return notes


class _HTTPStatus(Exception):
    def __init__(self, code: int, detail: str):
        super().__init__(code, detail)
        self.code = code
        self.detail = detail


def _mentions_format(detail: str) -> bool:
    d = detail.lower()
    return any(w in d for w in ("response_format", "json_schema", "json_object", "structured", "schema"))


def _reply_text(resp: Any) -> str | None:
    try:
        msg = resp["choices"][0]["message"]
    except (KeyError, IndexError, TypeError):
        return None
    content = msg.get("content") if isinstance(msg, dict) else None
    if isinstance(content, list):  # content parts
        content = "".join(p.get("text", "") for p in content if isinstance(p, dict))
    if not content and isinstance(msg, dict) and msg.get("refusal"):
        return json.dumps({"object": None, "object_phrase": None, "relations": [], "error": f"refused: {msg['refusal']}"})
    return content if isinstance(content, str) else None
