"""Configs of the grounders (dataclasses only; no heavy imports)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from fgs_core.options import in_range, non_negative, positive


@dataclass
class MatcherOptions:
    """The options of the object matcher (``fgs_grounders.matching.ObjectMatcher``) that
    every grounder shares: ``grounder=rule`` resolves its noun phrases with it, ``grounder=llm``
    checks the model's choice of objects with it (``fgs_grounders.llm_check``).

    ``text_encoder``: ``minilm`` (the packaged all-MiniLM-L6-v2) or ``hash`` (spelling only).
    ``min_score``: the least match score (cosine similarity) an object needs;
    ``ambiguity_margin``: two objects closer than this are ambiguous.
    ``pick_best``: on an ambiguous reference, take the best match instead of failing.
    ``confidence_margin``: objects that match a phrase equally well by name are told apart by
    the detector's confidence in that name when the best exceeds the others by this much
    (label scores in [0, 1]; null: never, they are ambiguous).
    """

    text_encoder: str = "minilm"
    min_score: float = in_range(0.5, 0.0, 1.0)
    ambiguity_margin: float = non_negative(0.05)
    pick_best: bool = False
    confidence_margin: Optional[float] = non_negative(0.15)


@dataclass
class RuleGrounderConfig(MatcherOptions):
    """``grounder=rule``: a grammar-based parser (no language model) with open-vocabulary
    object matching by text embeddings (the matcher's options: ``MatcherOptions``).

    ``strict``: fail on any word the grammar did not understand (else it is reported in
    ``TaskSpec.notes``). ``default_frame``: the frame of left/right/front/behind (``robot``).
    ``weights``: w_k per relation kind (default 1.0); ``region_weight``: w of a region
    sub-relation ("near the left edge"). ``aliases``: extra names per label (null: built-ins).
    ``preload``: load the text model when the grounder is built, not on its first use (off by
    default: ``fgs run`` then reaches its first stage without importing torch, and the model is
    loaded where a stage first embeds text: the features of the scene, or the instruction).
    ``resolve_by_fit``: objects that still tie by name are told apart by the placement: of two
    "box"es, the one that can take the moved object is meant (``fgs_grounders.fit``).
    """

    _target_: str = "fgs_grounders.rule.RuleGrounder"
    strict: bool = False
    max_chars: int = positive(300)
    default_frame: str = "robot"
    weights: Dict[str, float] = non_negative(factory=dict)
    region_weight: float = non_negative(0.5)
    aliases: Optional[Dict[str, List[str]]] = None
    preload: bool = False
    resolve_by_fit: bool = True


@dataclass
class LLMGrounderConfig(MatcherOptions):
    """``grounder=llm``: any OpenAI-compatible chat-completions endpoint.

    ``base_url`` is the API root (``http://localhost:11434/v1`` for Ollama, ``.../v1`` for vLLM
    or llama.cpp); ``model`` the model name; ``api_key_env`` the NAME of the environment
    variable holding the key (the key itself never goes into a config, log or output; null or
    an unset variable sends no Authorization header). ``structured_output``: ask for
    ``response_format: json_schema`` (falls back to ``json_object`` and then to plain text
    when the server refuses it). ``retries``: how many times an invalid reply is sent back with
    the validation error. ``cache_dir``: opt-in disk cache of replies keyed by a hash of the
    request (null: no cache). ``timeout_s``: seconds for the whole exchange with the server
    (connecting, sending, every byte of the answer, an error's too). ``max_reply_bytes``: the
    largest answer accepted, in bytes (a larger one is refused without being read). The
    matcher's options (``MatcherOptions``) configure the check of the model's choice of objects
    against the instruction's own noun phrases (``fgs_grounders.llm_check``).
    """

    _target_: str = "fgs_grounders.llm.LLMGrounder"
    base_url: str = "http://127.0.0.1:11434/v1"
    model: str = "llama3.1"
    api_key_env: Optional[str] = "OPENAI_API_KEY"
    timeout_s: float = positive(60.0)
    temperature: float = non_negative(0.0)
    max_tokens: int = positive(800)
    structured_output: bool = True
    retries: int = non_negative(1)
    cache_dir: Optional[str] = None
    max_chars: int = positive(300)
    default_frame: str = "robot"
    extra_headers: Dict[str, str] = field(default_factory=dict)
    extra_body: Dict[str, Any] = field(default_factory=dict)
    max_reply_bytes: int = positive(4_000_000)
