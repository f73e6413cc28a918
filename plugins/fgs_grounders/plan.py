"""Instructions with several goals, grounded into a ``fgs_core.taskplan.TaskPlan``.

The instruction is cut into goal segments where a new goal begins: after "and", "then" or a
comma (", then", "and then", "and finally" ...), when what follows is a placing verb with an
object of its own ("... and put the sponge on the tray"; not "and put it ..."), or a noun phrase
followed by a goal ("... and the sponge on the tray", "then the green one on top"). Each segment
is grounded by the rule grounder as one instruction, so each goal is the ``TaskSpec`` a single
instruction gives. Within a segment:

* a conjoined moved phrase ("the apple and the lemon in the bowl") is one goal per object;
* a plural or a quantifier over a category ("all the fruit", "every block", "everything",
  "clear the table into the bin") is one goal per scene object whose names fall under the noun
  (``CATEGORY_MEMBERS``, the noun itself, its singular), the references left out; the members
  are listed in the plan's notes. A plural that covers nothing is refused;
* a goal with no reference of its own ("then the green one on top", "on it") takes the object
  the previous goal moved as its reference.

An instruction with one segment and none of these is grounded by ``ground`` exactly as before
(the same ``TaskSpec``, the same errors). ``fgs_core.taskplan.check_plan`` then refuses
contradictory goals and cycles.
"""

from __future__ import annotations

from typing import Any, Sequence

from fgs_core.errors import GroundingError
from fgs_core.taskplan import TaskPlan, check_plan
from fgs_core.types import Scene, TaskSpec
from fgs_grounders import lexicon as L
from fgs_grounders.matching import _scene_synonyms, describe_scene
from fgs_grounders.parse import _Parser, _relation_at, parse, tokenize
from fgs_grounders.relations import TABLE_WORDS

__all__ = ["CATEGORY_MEMBERS", "split_goals", "ground_plan", "category_members"]

#: category noun -> the names that fall under it (a scene object whose label or synonyms carry
#: one of them, or the noun itself, is a member)
CATEGORY_MEMBERS: dict[str, tuple[str, ...]] = {
    "fruit": ("apple", "lemon", "orange", "banana", "pear", "peach", "plum", "lime", "mango", "kiwi", "apricot", "grape", "strawberry"),
    "block": ("block", "cube", "brick"),
    "cube": ("cube", "block"),
    "toy": ("toy", "car", "ball", "block", "doll", "duck"),
    "can": ("can", "tin"),
    "dish": ("plate", "bowl", "cup", "mug", "dish"),
    "utensil": ("fork", "spoon", "knife", "spatula"),
    "tool": ("cutter", "knife", "screwdriver", "hammer", "wrench", "pliers", "scissors"),
}
#: words that cover every object not used as a reference ("everything", "all the objects")
_EVERYTHING = frozenset("everything object objects thing things item items stuff".split())
_LINKS = ("and", "then", ",", "also", "finally", "next", "lastly", "afterwards")
_EXTRA_VERBS = frozenset("stack stacking".split())
_ON_TOP = (("on", "top", "of", "it"), ("on", "top", "of", "that"), ("on", "top"), ("on", "it"), ("in", "it"), ("into", "it"), ("onto", "it"), ("inside", "it"))


def _singular(word: str) -> str:
    if word.endswith("ies") and len(word) > 4:
        return word[:-3] + "y"
    if word.endswith(("ches", "shes", "xes", "sses")):
        return word[:-2]
    if word.endswith("s") and not word.endswith("ss") and len(word) > 3:
        return word[:-1]
    return word


class _Segment:
    def __init__(self, tokens: list[str], connector: str, dependent: bool = False) -> None:
        self.tokens = tokens
        self.connector = connector
        self.dependent = dependent  # no reference of its own: the previous goal's object

    @property
    def text(self) -> str:
        return " ".join(t for t in self.tokens).replace(" ,", ",")


def _verb_start(tokens: list[str], j: int) -> bool:
    """A placing verb at j with an object of its own (not "put it")."""
    t = tokens[j] if j < len(tokens) else ""
    if t not in L.PLACE_VERBS and t not in L.PICK_VERBS and t not in _EXTRA_VERBS:
        return False
    k = j + 1
    while k < len(tokens) and tokens[k] in L.PARTICLES:
        k += 1
    return k < len(tokens) and tokens[k] not in L.PRONOUNS


def _np_goal_start(tokens: list[str], j: int) -> tuple[bool, bool]:
    """(a noun phrase with a goal of its own starts at j, the goal has no reference)."""
    if j >= len(tokens) or not (tokens[j] in L.DETERMINERS or tokens[j] in L.QUANTIFIERS):
        return False, False
    p = _Parser(" ".join(tokens), tokens)
    try:
        np_, k = p.parse_np(j, goal=True)
    except GroundingError:
        return False, False
    if not np_.text or np_.pronoun:
        return False, False
    for tail in _ON_TOP:
        if tuple(tokens[k:k + len(tail)]) == tail and (k + len(tail) == len(tokens) or tokens[k + len(tail)] in _LINKS):
            return True, True
    return _relation_at(tokens, k) is not None, False


def _has_goal(tokens: list[str]) -> bool:
    return any(_relation_at(tokens, k) is not None for k in range(1, len(tokens)))


def split_goals(instruction: str) -> list[_Segment]:
    """The goal segments of an instruction (see the module doc); one segment when it has one goal."""
    tokens = tokenize(instruction)
    segments: list[_Segment] = []
    start, conn = 0, ""
    i = 0
    while i < len(tokens):
        if tokens[i] in ("and", "then", ","):
            j = i
            words: list[str] = []
            while j < len(tokens) and tokens[j] in _LINKS:
                words.append(tokens[j])
                j += 1
            left = tokens[start:i]
            if j < len(tokens) and _has_goal(left):
                verb = _verb_start(tokens, j)
                np_goal, dependent = (False, False) if verb else _np_goal_start(tokens, j)
                if verb or np_goal:
                    segments.append(_Segment(left, conn))
                    conn = "then" if {"then", "next", "finally", "lastly", "afterwards"} & set(words) else "and"
                    if not verb:  # "then the green one on top" -> "put the green one on top"
                        tokens = tokens[:j] + ["put"] + tokens[j:]
                    start = i = j
                    continue
            i = j if j > i else i + 1
            continue
        i += 1
    segments.append(_Segment(tokens[start:], conn))
    for s in segments:
        s.dependent = _dependent_tail(s.tokens)
    return segments


def _dependent_tail(tokens: list[str]) -> bool:
    for k in range(len(tokens)):
        for tail in _ON_TOP:
            if tuple(tokens[k:k + len(tail)]) == tail and k + len(tail) == len(tokens):
                return True
    return False


def _reference_placeholder(tokens: list[str]) -> list[str]:
    """"put the green one on top" -> "put the green one on the object" (its reference is fixed by id)."""
    for k in range(len(tokens)):
        for tail in _ON_TOP:
            if tuple(tokens[k:k + len(tail)]) == tail and k + len(tail) == len(tokens):
                rel = "in" if tail[0] in ("in", "into", "inside") else "on"
                return tokens[:k] + [rel, "the", "object"]
    return tokens


def category_members(noun: str, scene: Scene, exclude: Sequence[str] = ()) -> list[str]:
    """The ids of the scene's objects whose names fall under ``noun`` (its singular too):
    every object for "everything"/"objects"; ``exclude`` left out."""
    words = [_singular(w) for w in noun.lower().split()]
    head = words[-1] if words else ""
    synonyms = _scene_synonyms(scene)
    out: list[str] = []
    for o in scene.objects:
        if o.id in exclude:
            continue
        if not head or head in {_singular(w) for w in _EVERYTHING} or noun.lower() in _EVERYTHING:
            out.append(o.id)
            continue
        names = [o.label.lower().replace("_", " "), *(s.lower() for s in synonyms.get(o.label.lower().replace("_", " "), []))]
        name_words = {_singular(w) for n in names for w in n.split()}
        under = set(CATEGORY_MEMBERS.get(head, ())) | {head}
        modifiers = words[:-1]
        if under & name_words and all(m in name_words for m in modifiers):
            out.append(o.id)
    return out


def _references(grounder: Any, parsed, scene: Scene) -> list[str]:
    refs: list[str] = []
    for c in parsed.clauses:
        if c.np is None or c.np.part_of_previous or c.np.pronoun:
            continue
        if c.np.head in TABLE_WORDS and not any(c.np.head in o.label.lower().split() for o in scene.objects):
            continue
        m = grounder.matcher.resolve(c.np, scene, role="reference")
        refs.append(m.object_id)
    return refs


def _segment_goals(grounder: Any, seg: _Segment, scene: Scene, previous: TaskSpec | None, notes: list[str], heads: list[str]) -> list[TaskSpec]:
    """The goals of one segment; ``heads`` collects each segment's moved head noun, so that
    "the green one" after "the red block" is the green block."""
    tokens = list(seg.tokens)
    if heads and heads[-1] and "one" in tokens:  # "then the green one on top": one of the previous kind
        k = tokens.index("one")
        if k > 0 and (tokens[k - 1] in L.DETERMINERS or tokens[k - 1] in L.COLORS or tokens[k - 1] in L.SIZES):
            tokens[k] = heads[-1]
            notes.append(f"{' '.join(seg.tokens[max(0, k - 2):k + 1])!r} read as {' '.join(tokens[max(0, k - 2):k + 1])!r}")
    if tokens and tokens[0] in ("clear", "empty", "tidy") and _relation_at(tokens, len(tokens) - 1) is None:
        # "clear the table into the bin": everything on it into the bin
        k = 1
        while k < len(tokens) and (tokens[k] in L.DETERMINERS or tokens[k] in TABLE_WORDS or tokens[k] in ("off", "up")):
            k += 1
        tokens = ["put", "everything", *tokens[k:]]
    reference_id = None
    if seg.dependent:
        if previous is None:
            raise GroundingError(f"{seg.text!r}: on top of what? The first goal needs a reference; name it")
        reference_id = previous.object_id
        tokens = _reference_placeholder(tokens)
    text = " ".join(tokens).replace(" ,", ",")
    parsed = parse(text, max_chars=max(grounder.options.max_chars, len(text)))
    moved = parsed.moved
    heads.append(moved.head)
    phrases = [moved, *moved.conjoined]
    plural = moved.quantified or moved.core in _EVERYTHING or (not moved.conjoined and _plural_head(moved.head, scene))
    refs = [reference_id] if reference_id is not None else _references(grounder, parsed, scene)
    if plural:
        noun = moved.core
        members = category_members(noun, scene, exclude=refs)
        if not members:
            raise GroundingError(
                f"{moved.text!r} in {seg.text!r} covers no object of the scene (no name falls under {noun or 'it'!r}); "
                f"the scene has: {describe_scene(scene)}"
            )
        notes.append(f"{moved.text!r}: {', '.join(members)} (the objects whose names fall under {noun or 'everything'!r}" +
                     (f", {', '.join(refs)} left out as the reference" if refs else "") + ")")
        ids = members
    elif len(phrases) > 1:
        ids = []
        for np_ in phrases:
            np_.conjoined = []
            ids.append(grounder.matcher.resolve(np_, scene, exclude=refs, role="object").object_id)
    elif reference_id is not None:
        ids = [grounder.matcher.resolve(moved, scene, exclude=[reference_id], role="object").object_id]
    else:
        return [grounder.ground(text, scene)]
    return [grounder.ground(text, scene, moved_id=i, reference_id=reference_id) for i in ids]


def ground_plan(grounder: Any, instruction: str, scene: Scene) -> TaskPlan:
    """The ``TaskPlan`` of ``instruction`` (module doc); with one goal, exactly ``grounder.ground``'s."""
    try:  # reading the plan's shape only parses; anything it trips on leaves the one-goal path
        segments = split_goals(instruction)
        simple = len(segments) == 1 and not segments[0].dependent and not _is_plural(segments[0], scene)
    except Exception:
        segments, simple = [], True
    if not segments or simple:
        task = grounder.ground(instruction, scene)
        return TaskPlan(instruction, (task,), ("",))
    notes: list[str] = []
    goals: list[TaskSpec] = []
    connectors: list[str] = []
    heads: list[str] = []
    for seg in segments:
        found = _segment_goals(grounder, seg, scene, goals[-1] if goals else None, notes, heads)
        goals += found
        connectors += [seg.connector] + ["and"] * (len(found) - 1)
    return check_plan(TaskPlan(instruction, tuple(goals), tuple(connectors), tuple(notes)))


def _plural_head(head: str, scene: Scene) -> bool:
    """A head written in the plural: its singular differs and no object's name carries it as written."""
    if not head or _singular(head) == head:
        return False
    return not any(head in o.label.lower().replace("_", " ").split() for o in scene.objects)


def _is_plural(seg: _Segment, scene: Scene) -> bool:
    tokens = seg.tokens
    if tokens and tokens[0] in ("clear", "empty", "tidy"):
        return True
    try:
        parsed = parse(seg.text)
    except GroundingError:
        return False
    m = parsed.moved
    return bool(m.quantified or m.conjoined or m.core in _EVERYTHING or _plural_head(m.head, scene))
