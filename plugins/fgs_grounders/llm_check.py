"""The LLM's choice of objects, checked the way ``grounder=rule`` checks its own.

A model reply names the object to move and the references by id. ``check_choice`` accepts the
reply only when each of those objects passes the matcher's check (``ObjectMatcher.resolve``:
the least score, open-set rejection of known names the scene lacks, colours, sizes and
positions) for a noun phrase of the instruction itself, read by the rule grounder's parser:

* the moved object: the instruction's moved noun phrase resolves to it (or to a tie that
  holds it);
* each reference: some goal noun phrase of the instruction resolves to it, the moved object
  excluded.

So "the fridge" chosen as the tray (similarity 0.36, below ``min_score``) or "the bowl" chosen
as the cup (``bowl`` is a known name the scene lacks) is refused with the matcher's reason,
just as ``grounder=rule`` refuses it. When the parser cannot read the instruction, the model's
own phrases (``object_phrase``, ``reference_phrase``) stand in, but only those whose words are
in the instruction; an object no words of the instruction name is refused.
"""

from __future__ import annotations

import re
from typing import Sequence

from fgs_core.errors import GroundingError
from fgs_core.types import Scene
from fgs_grounders.llm import InvalidReply
from fgs_grounders.matching import AmbiguousMatch, ObjectMatcher
from fgs_grounders.parse import NounPhrase, _Parser, parse, tokenize
from fgs_grounders.relations import TABLE_WORDS

__all__ = ["ChoiceRefused", "check_choice"]


class ChoiceRefused(InvalidReply):
    """The model's object for a phrase fails the matcher's check (the message says why); an
    ``InvalidReply``, so the model is asked again once with the reason."""


def _phrase_np(phrase: str) -> NounPhrase | None:
    toks = tokenize(phrase)
    if not toks:
        return None
    p = _Parser(phrase, toks)
    np_, _ = p.parse_np(0)
    return np_ if np_.text else None


def _in_instruction(phrase: object, instruction: str) -> bool:
    if not isinstance(phrase, str) or not phrase.strip():
        return False
    words = " ".join(tokenize(phrase))
    return bool(words) and re.search(rf"(^| ){re.escape(words)}( |$)", " ".join(tokenize(instruction))) is not None


def _accepts(matcher: ObjectMatcher, np_: NounPhrase, scene: Scene, oid: str, exclude: Sequence[str], role: str) -> tuple[bool, str]:
    """(accepted, why): does the matcher's check of ``np_`` land on ``oid``?"""
    try:
        m = matcher.resolve(np_, scene, exclude=exclude, role=role)
    except AmbiguousMatch as amb:
        if oid in amb.candidates:
            return True, f"{np_.text!r} matches {', '.join(amb.candidates)} equally well; the model chose {oid}"
        return False, f"{np_.text!r} matches {', '.join(amb.candidates)}, not {oid} that the model chose"
    except GroundingError as exc:
        return False, str(exc)
    if m.object_id == oid:
        return True, ""
    label = {o.id: o.label for o in scene.objects}
    return False, (f"{np_.text!r} matches {label.get(m.object_id)} ({m.object_id}, {m.scores.get(m.object_id, 0.0):.2f}), "
                   f"not {label.get(oid)} ({oid}, {m.scores.get(oid, 0.0):.2f}) that the model chose")


def check_choice(matcher: ObjectMatcher, instruction: str, scene: Scene, obj: str, references: Sequence[str],
                 object_phrase: object = None, reference_phrases: Sequence[object] = ()) -> list[str]:
    """Notes on the model's choice of ``obj`` (moved) and ``references``; ``ChoiceRefused``
    naming the phrase and the matcher's reason when one fails (see the module docstring)."""
    try:
        parsed = parse(instruction)
        moved_nps = [parsed.moved]
        goal_nps = [c.np for c in parsed.clauses
                    if c.np is not None and not c.np.pronoun and not c.np.part_of_previous and c.np.head not in TABLE_WORDS]
        source = "the instruction's"
    except GroundingError:
        moved_nps = [np_ for np_ in [_phrase_np(object_phrase)] if np_ is not None and _in_instruction(object_phrase, instruction)]
        goal_nps = [np_ for p in reference_phrases for np_ in [_phrase_np(p) if _in_instruction(p, instruction) else None] if np_ is not None]
        source = "the model's (the parser cannot read the instruction; only phrases in its words are used)"
    notes: list[str] = []
    if not moved_nps:
        raise ChoiceRefused(f"no words of the instruction name {obj}, the object the model moves; refused")
    ok, why = _accepts(matcher, moved_nps[0], scene, obj, (), "object")
    if not ok:
        raise ChoiceRefused(f"the model moves {obj}, which fails the matcher's check of {source} {moved_nps[0].text!r}: {why}")
    if why:
        notes.append(why)
    for ref in dict.fromkeys(references):
        reasons = []
        for np_ in goal_nps:
            ok, why = _accepts(matcher, np_, scene, ref, (obj,), "reference")
            if ok:
                if why:
                    notes.append(why)
                break
            reasons.append(why)
        else:
            if not goal_nps:
                raise ChoiceRefused(f"no words of the instruction name {ref}, the model's reference; refused")
            raise ChoiceRefused(f"the model's reference {ref} fails the matcher's check of {source} goal phrases: " + "; ".join(reasons))
    return notes
