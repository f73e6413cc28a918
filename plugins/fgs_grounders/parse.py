"""A small grammar for pick-and-place instructions (no model).

    instruction := polite* frame? object-part goal-part polite*
    object-part := PLACE_VERB particle? NP particle?
                 | PICK_VERB particle? NP particle? ("and" | "," | "then")+ PLACE_VERB PRONOUN?
                 | OBJECT_FRAME? NP COPULA?
    goal-part   := clause ((","|"and"|"but"|"with"...) clause)*
    clause      := RELATION_PHRASE NP | REGION_PHRASE ("of" NP)? | UPRIGHT_PHRASE | FRAME_PHRASE
    NP          := QUANT? DET? (COLOUR | SIZE | POSITION | ADJ)* NOUN* post-modifier*
    post-mod    := ("on"|"to"|"at"|"in") "the" POSITION ("side"|"one")?  |  ("that"|"which") "is" ATTR+

``parse`` returns a ``Parsed`` (the moved noun phrase, the goal clauses, what was not
understood) or raises ``GroundingError``. Object words are not interpreted here: the matcher
(``fgs_grounders.matching``) resolves noun phrases against the scene.
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass, field

from fgs_core.errors import GroundingError
from fgs_core.safe_text import clean_text
from fgs_grounders import lexicon as L

__all__ = ["NounPhrase", "Clause", "Parsed", "parse", "tokenize", "instruction_nouns"]


@dataclass
class NounPhrase:
    """A noun phrase: ``text`` as written, ``core`` the words that name the object
    (attributes removed, "" for "the one"), ``head`` the last noun of ``core``."""

    text: str
    core: str = ""
    head: str = ""
    colors: list[str] = field(default_factory=list)  # "green|yellow": either matches
    sizes: list[tuple[str, int]] = field(default_factory=list)
    positions: list[str] = field(default_factory=list)
    post_positions: list[tuple[str, bool]] = field(default_factory=list)  # (position, written with a region noun)
    other: bool = False
    quantified: bool = False
    pronoun: bool = False
    conjoined: list["NounPhrase"] = field(default_factory=list)
    part_of_previous: str = ""  # "its long side": a part of the previous reference
    regions: list[str] = field(default_factory=list)  # "the bowl's left side": regions of this object (REGIONS names)
    unplaced: list[str] = field(default_factory=list)  # place words after a possessive that name no region ("the bowl's corner")

    @property
    def generic(self) -> bool:
        return not self.core


@dataclass
class Clause:
    """One goal clause: a relation ``kind`` (or ``"default"``: the reference's natural
    relation, or ``"region"``: a region of the previous reference) with its noun phrase."""

    kind: str  # a relation kind, "default", "within" (a region of the reference) or "region"
    phrase: str
    np: NounPhrase | None = None
    params: dict = field(default_factory=dict)
    regions: list[str] = field(default_factory=list)


@dataclass
class Parsed:
    moved: NounPhrase
    clauses: list[Clause]
    unparsed: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    frame: dict | None = None


# ----------------------------------------------------------------------------- tokens

_TOKEN = re.compile(r"[a-z0-9_]+(?:['\-][a-z0-9_]+)*|,")
_REPLACEMENTS = [
    (r"\bcentre\b", "center"),
    (r"\bgrey\b", "gray"),
    (r"\bon to\b", "onto"),
    (r"\bin to\b", "into"),
    (r"\bleft hand\b", "left-hand"),
    (r"\bright hand\b", "right-hand"),
    (r"\bi would\b", "i'd"),
    (r"\blet us\b", "let's"),
    (r"\bthat's\b", "that is"),
    (r"\bit's\b", "it is"),
    (r"\bwhich's\b", "which is"),
    (r"[;:!?.]+", ","),
]


def tokenize(text: str) -> list[str]:
    """Lower-case word tokens; sentence punctuation becomes ``,``."""
    s = unicodedata.normalize("NFKC", text).lower().replace("\u2019", "'").replace("\u2018", "'")
    for pat, rep in _REPLACEMENTS:
        s = re.sub(pat, rep, s)
    toks = _TOKEN.findall(s)
    # collapse repeated commas
    out: list[str] = []
    for t in toks:
        if t == "," and (not out or out[-1] == ","):
            continue
        out.append(t)
    while out and out[-1] == ",":
        out.pop()
    return out


def _match_at(tokens: list[str], i: int, phrases) -> tuple[str, ...] | None:
    """The longest phrase of ``phrases`` that starts at ``tokens[i]``."""
    best = None
    for p in phrases:
        if tuple(tokens[i : i + len(p)]) == p and (best is None or len(p) > len(best)):
            best = p
    return best


_PHRASES: list = [None, None]  # (the plugins' phrases, (phrase table, phrases longest first))


def relation_phrases() -> dict[tuple[str, ...], tuple[str, dict]]:
    """The lexicon's relation phrases, and those of every registered kind that brings its own
    (``RelationKind.phrases``, from a plugin): a plugin's phrase replaces the lexicon's."""
    from fgs_core.relations import relation_kinds

    key = tuple((k, v.phrases) for k, v in relation_kinds().items() if v.phrases)
    if _PHRASES[0] != key:
        table = dict(L.RELATION_PHRASES)
        for kind, phrases in key:
            for phrase in phrases:
                words = tuple(tokenize(phrase))
                if words:
                    table[words] = (kind, {})
        _PHRASES[0], _PHRASES[1] = key, (table, sorted(table, key=len, reverse=True))
    return _PHRASES[1][0]


def _relation_at(tokens: list[str], i: int) -> tuple[tuple[str, ...], str, dict] | None:
    relation_phrases()
    table, by_len = _PHRASES[1]
    for p in by_len:
        if tuple(tokens[i : i + len(p)]) == p:
            kind, params = table[p]
            return p, kind, dict(params)
    return None


def _color_word(tok: str) -> str | None:
    if tok in L.COLORS:
        return {"grey": "gray", "violet": "purple"}.get(tok, tok)
    for suf in L.COLOR_SUFFIXES:
        if tok.endswith(suf) and tok[: -len(suf)] in L.COLORS:
            return tok[: -len(suf)]
    return None


# ----------------------------------------------------------------------------- parser


class _Parser:
    def __init__(self, text: str, tokens: list[str]):
        self.text = text
        self.t = tokens
        self.n = len(tokens)
        self.unparsed: list[str] = []
        self.notes: list[str] = []
        self.frame: dict | None = None

    # -- helpers
    def peek(self, i: int, k: int = 0) -> str:
        j = i + k
        return self.t[j] if 0 <= j < self.n else ""

    def _position_modifier_at(self, i: int) -> tuple[int, str, bool] | None:
        """``on the left (side|one)`` and the like after a noun: (end, position, region noun?)."""
        j = i
        if self.peek(j) not in ("on", "to", "at", "in", "from", "towards", "toward", "nearest", "closest"):
            return None
        j += 1
        if self.peek(j) in L.DETERMINERS:
            j += 1
        if self.peek(j) in L.INTENSIFIERS and self.peek(j + 1) in L.POSITIONS:
            j += 1  # "the far left", "the very back"
        word = self.peek(j)
        pos = L.POSITIONS.get(word)
        if pos is None:
            return None
        j += 1
        region_noun = False
        if self.peek(j) in ("one", "side", "hand"):
            if self.peek(j) == "hand" and self.peek(j + 1) == "side":
                j += 1
            region_noun = self.peek(j) == "side"
            j += 1
        elif self.peek(j) in L.REGION_NOUNS:
            region_noun = True
            j += 1
        if self.peek(j) == "of":  # "to the left of X": a relation, not a modifier
            return None
        return j, pos, region_noun

    def _np_stop(self, i: int) -> bool:
        tok = self.peek(i)
        if tok in ("", ","):
            return True
        if _relation_at(self.t, i) is not None and self._position_modifier_at(i) is None:
            return True
        if _match_at(self.t, i, L.UPRIGHT_PHRASES) is not None and tok != "standing":
            return True
        if tok in L.PARTICLES and (i + 1 >= self.n or _relation_at(self.t, i + 1) is not None or self.peek(i + 1) in (",", "and")):
            return True
        if tok in L.PARTICLES and _relation_at(self.t, i) is not None:
            return True
        if _match_at(self.t, i, L.COPULA) is not None and tok not in ("go",):
            return True
        if tok in ("then", "and", "but", "while", "so", "with", "keeping", "making"):
            return True
        if self._frame_at(i) is not None:
            return True
        return False

    # -- noun phrases
    def parse_np(self, i: int, goal: bool = False) -> tuple[NounPhrase, int]:
        """A noun phrase from ``tokens[i]``. In a goal (``goal=True``), "X and Y" followed by
        another relation is left to the clause loop (a second moved object)."""
        start = i
        words: list[str] = []
        np_ = NounPhrase(text="")
        while i < self.n:
            tok = self.t[i]
            mod = self._position_modifier_at(i)
            if mod is not None and (words or np_.colors or np_.sizes or np_.positions):
                end, pos, region_noun = mod
                np_.post_positions.append((pos, region_noun))
                i = end
                continue
            if tok in ("that", "which", "who") and self.peek(i + 1) in ("is", "are", "looks", "has"):
                i += 2
                continue
            if self._np_stop(i):
                # "X and Y": a second object, unless a verb, pronoun or goal follows the "and"
                # "the green and yellow sponge": colours joined by "and" describe one object
                if tok == "and" and words and _color_word(words[-1]) and _color_word(self.peek(i + 1)):
                    words.append("|")
                    i += 1
                    continue
                if tok == "and" and words:
                    nxt = self.peek(i + 1)
                    if nxt and nxt not in L.PLACE_VERBS and nxt not in L.PRONOUNS and nxt not in _CLAUSE_VERBS and _relation_at(self.t, i + 1) is None \
                            and _match_at(self.t, i + 1, L.UPRIGHT_PHRASES) is None and nxt not in L.FILLER:
                        other, i2 = self.parse_np(i + 1, goal=goal)
                        if goal and _relation_at(self.t, i2) is not None:
                            break
                        if other.core or other.colors:
                            np_.conjoined.append(other)
                            i = i2
                            continue
                break
            words.append(tok)
            i += 1
        np_.text = " ".join(self.t[start:i])
        self._classify(np_, words)
        return np_, i

    def _classify(self, np_: NounPhrase, words: list[str]) -> None:
        if len(words) >= 2 and words[0] in ("its", "their") and words[-1] in L.PART_NOUNS:
            np_.part_of_previous = " ".join(words[1:])  # "its long side"
            return
        words = _possessive_region(np_, words)
        core: list[str] = []
        for k, w in enumerate(words):
            if w in L.DETERMINERS and not core:
                continue
            if w in L.QUANTIFIERS and not core:
                np_.quantified = True
                continue
            if w in L.OTHER_WORDS and not core:
                np_.other = True
                continue
            if w in L.PRONOUNS and len(words) == 1:
                np_.pronoun = True
                continue
            if w in L.FILLER:
                continue
            last = k == len(words) - 1
            if w == "|":  # join this colour to the previous one: either may match
                continue
            if w in L.INTENSIFIERS and k + 1 < len(words) and words[k + 1] in L.POSITIONS:
                continue
            c = _color_word(w)
            if c is not None and k > 0 and words[k - 1] == "|" and np_.colors:
                np_.colors[-1] = np_.colors[-1] + "|" + c
                continue
            if c is not None and not (last and not core and w in ("orange",)):
                np_.colors.append(c)
                continue
            if w in L.COLOR_MODIFIERS and k + 1 < len(words) and _color_word(words[k + 1]):
                continue
            if w in L.SIZES and not (last and not core):
                np_.sizes.append(L.SIZES[w])
                continue
            if w in L.POSITIONS and not last and not core:
                np_.positions.append(L.POSITIONS[w])
                continue
            if w in ("most",) and k + 1 < len(words):
                continue
            core.append(w)
        # "piece of fruit" -> "fruit"; "the box of tissues" keeps its head "box"
        if len(core) >= 3 and core[0] in L.PARTITIVES and core[1] == "of":
            core = core[2:]
        if core and core[-1] in L.GENERIC_HEADS:
            core = core[:-1]
        if core[:1] == ["of"] and np_.positions and not np_.regions:  # "the front of the bowl": a region of the bowl
            place = ["middle" if p == "middle" else p for p in np_.positions]
            region = "center" if place == ["middle"] else _region_of(place)
            if region is None:
                np_.unplaced.extend(np_.positions)
            else:
                np_.regions.append(region)
            np_.positions = []
            core = [w for w in core[1:] if w not in L.DETERMINERS]
        np_.core = " ".join(core)
        if "of" in core:
            np_.head = core[core.index("of") - 1] if core.index("of") > 0 else core[-1]
        else:
            np_.head = core[-1] if core else ""

    # -- goal clauses
    def _region_at(self, i: int, after_comma: bool) -> tuple[int, str] | None:
        """``near the left edge``, ``in the middle``, ``at the front-left corner``: (end, region)."""
        if self.peek(i) not in L.REGION_PREPS:
            return None
        j = i + 1
        if self.peek(j) in L.DETERMINERS or self.peek(j) in ("its", "their"):
            j += 1
        if self.peek(j) in L.CENTER_WORDS:
            return j + 1, "center"
        dirs: list[str] = []
        while True:
            tok = self.peek(j)
            parts = tok.split("-")
            if tok and all(p in L.REGION_DIRECTIONS for p in parts):
                dirs.extend(L.REGION_DIRECTIONS[p] for p in parts)
                j += 1
                continue
            break
        if not dirs:
            return None
        if self.peek(j) in L.REGION_NOUNS:
            noun = self.peek(j)
            j += 1
            if noun == "side" and self.peek(i) in ("on", "to") and self.peek(j) == "of":
                return None  # "on the left side of X": beside X (left_of), not a region of X
        elif after_comma and (self.peek(j) in ("", ",", "and")):
            noun = "side"
        else:
            return None
        order = {"front": 0, "back": 0, "left": 1, "right": 1}
        dirs = sorted(dict.fromkeys(dirs), key=lambda d: order[d])
        if noun == "corner" or len(dirs) == 2:
            return j, "_".join(dirs) + "_corner"
        return j, dirs[0] + "_edge"

    def _frame_at(self, i: int) -> tuple[int, dict] | None:
        """``from the robot's view``, ``as seen from camera front``: (end, frame params)."""
        j = i
        if self.peek(j) == "as" and self.peek(j + 1) == "seen":
            j += 2
            if self.peek(j) in ("from", "by"):
                j += 1
        elif self.peek(j) == "from":
            j += 1
        else:
            return None
        if self.peek(j) in L.DETERMINERS:
            j += 1
        tok = self.peek(j)
        if tok in ("robot's", "robot", "my", "your", "the"):
            j += 1
            frame: dict = {"frame": "robot"}
        elif tok == "camera" or tok.endswith("camera") or self.peek(j + 1) in ("camera", "camera's"):
            if tok == "camera":
                name = self.peek(j + 1)
                j += 2
            else:
                name = tok
                j += 2
            frame = {"frame": "camera:" + name.replace("'s", "")}
        else:
            return None
        while self.peek(j) in ("point", "of", "view", "perspective", "side", "viewpoint", "pov"):
            j += 1
        return j, frame

    def parse_goal(self, i: int) -> list[Clause]:
        clauses: list[Clause] = []
        after_sep = False
        while i < self.n:
            tok = self.t[i]
            if tok in (",", "and", "but", "then", "while", "so", "with", "keeping", "making", "sure", "it", "is", "being", "that", "also", "make", "ensure", "leave", "leaving", "place", "put", "set", "ideally", "preferably", "somewhere", "exactly", "right", "directly", "just", "stand", "stands", "be", "keep", "should", "stays", "stay", "remains", "remain", "facing", "sitting", "sits") and _relation_at(self.t, i) is None:
                # skipped unless a relation starts here ("right of the tray" is right_of, "right next to" skips "right")
                # "and the sponge in the tray": a second moved object
                if tok == "and" and i + 1 < self.n and self.peek(i + 1) in L.DETERMINERS:
                    other, j = self.parse_np(i + 1)
                    if other.core and j < self.n and _relation_at(self.t, j) is not None:
                        raise GroundingError(
                            f"the instruction {self.text!r} moves two objects ({other.text!r} as well); "
                            "one object at a time is supported: give one instruction per object"
                        )
                after_sep = True
                i += 1
                continue
            if tok in L.FILLER:
                i += 1
                continue
            fr = self._frame_at(i)
            if fr is not None:
                if self.peek(i + 1) == "my" or self.peek(i + 2) == "my":
                    self.notes.append("'my view' is read as the robot's view (the robot frame)")
                i, self.frame = fr
                continue
            up = _match_at(self.t, i, L.UPRIGHT_PHRASES)
            if up is not None:
                clauses.append(Clause(kind="upright", phrase=" ".join(up)))
                i += len(up)
                continue
            reg = self._region_at(i, after_sep or bool(clauses))
            if reg is not None:
                j, region = reg
                if self.peek(j) == "of":
                    np_, j2 = self.parse_np(j + 1, goal=True)
                    clauses.append(Clause(kind="within", phrase=" ".join(self.t[i : j + 1]), np=np_, regions=[region]))
                    i = j2
                elif clauses and clauses[-1].np is not None:
                    clauses[-1].regions.append(region)
                    i = j
                else:
                    clauses.append(Clause(kind="region", phrase=" ".join(self.t[i:j]), regions=[region]))
                    i = j
                after_sep = False
                continue
            rel = _relation_at(self.t, i)
            if rel is not None:
                phrase, kind, params = rel
                np_, j = self.parse_np(i + len(phrase), goal=True)
                if not np_.text:
                    self.unparsed.append(" ".join(phrase))
                    i = i + len(phrase)
                    continue
                regions = []
                if "region" in params:
                    regions.append(params.pop("region"))
                clauses.append(Clause(kind=kind, phrase=" ".join(phrase), np=np_, params=params, regions=regions))
                i = j
                after_sep = False
                continue
            self.unparsed.append(tok)
            i += 1
        return clauses

    # -- whole instruction
    def _skip_particles(self, i: int) -> int:
        while (self.peek(i) in L.PARTICLES or self.peek(i) in L.FILLER) and _relation_at(self.t, i) is None:
            i += 1
        return i

    def strip_framing(self) -> None:
        changed = True
        while changed and self.t:
            changed = False
            p = _match_at(self.t, 0, L.POLITE_PREFIXES)
            if p is not None:
                self.t = self.t[len(p) :]
                changed = True
            for s in sorted(L.POLITE_SUFFIXES, key=len, reverse=True):
                if len(self.t) > len(s) and tuple(self.t[-len(s) :]) == s:
                    self.t = self.t[: -len(s)]
                    changed = True
                    break
        self.n = len(self.t)

    def parse(self) -> Parsed:
        self.strip_framing()
        if not self.t:
            raise GroundingError(f"the instruction {self.text!r} names no object to move")
        i = 0
        tok = self.t[0]
        if tok in L.PICK_VERBS and tok not in L.PLACE_VERBS:
            i = 1
            if self.peek(i) in L.PARTICLES:
                i += 1
            moved, i = self.parse_np(i)
            i = self._skip_particles(i)
            saw_link = False
            while self.peek(i) in ("and", ",", "then"):
                i += 1
                saw_link = True
            if saw_link:
                if self.peek(i) in L.PLACE_VERBS or self.peek(i) in L.PICK_VERBS:
                    i += 1
                    while self.peek(i) in L.PARTICLES:
                        i += 1
                    if self.peek(i) in L.PRONOUNS:
                        i += 1
                    elif self.peek(i) in L.DETERMINERS:
                        again, j = self.parse_np(i)
                        self.notes.append(f"{again.text!r} taken to be {moved.text!r}")
                        i = j
                    while self.peek(i) in L.PARTICLES:
                        i += 1
                else:
                    raise GroundingError(f"after {' '.join(self.t[:i])!r} the instruction {self.text!r} does not say where to put it")
        elif tok in L.PLACE_VERBS:
            i = 1
            if self.peek(i) in L.PARTICLES and self.peek(i + 1) in L.DETERMINERS:
                i += 1
            moved, i = self.parse_np(i)
            i = self._skip_particles(i)
        else:
            f = _match_at(self.t, 0, L.OBJECT_FRAMES)
            if f is not None:
                i = len(f)
            moved, i = self.parse_np(i)
            c = _match_at(self.t, i, L.COPULA)
            if c is not None:
                i += len(c)
            if self.peek(i) == "placed" or self.peek(i) == "put":
                i += 1
            if f is None and c is None:
                self.notes.append("no verb: read as a placement of the first noun phrase")
        if moved.pronoun:
            raise GroundingError(f"the instruction {self.text!r} refers to {moved.text!r} without saying which object it is")
        if not moved.text:
            raise GroundingError(f"the instruction {self.text!r} names no object to move")
        clauses = self.parse_goal(i)
        if not clauses:
            if _english_fraction(self.t) < 0.5:
                raise GroundingError(
                    f"the instruction {self.text!r} does not look like English (no known verb or preposition); "
                    "only English instructions are supported", unparsed=" ".join(self.t))
            raise GroundingError(
                f"the instruction {self.text!r} says what to move ({moved.text!r}) but not where; add a goal "
                "such as 'in the bowl', 'on the tray' or 'next to the mug'", unparsed=" ".join(self.unparsed))
        return Parsed(moved=moved, clauses=clauses, unparsed=self.unparsed, notes=self.notes, frame=self.frame)


def _region_of(place: list[str]) -> str | None:
    """The region (``relations.REGIONS``) that place words name ("left side" -> left_edge,
    "front-left corner", "middle"), or None when they name none exactly ("corner": which?)."""
    if len(place) == 1 and place[0] in L.CENTER_WORDS:
        return "center"
    dirs: list[str] = []
    noun = None
    for w in place:
        parts = w.split("-")
        if all(p in L.REGION_DIRECTIONS for p in parts):
            dirs.extend(L.REGION_DIRECTIONS[p] for p in parts)
        elif w in L.REGION_NOUNS and noun is None:
            noun = w
        elif w in L.INTENSIFIERS:
            continue
        else:
            return None
    dirs = list(dict.fromkeys(dirs))
    if not dirs or len(dirs) > 2 or (len(dirs) == 2 and {dirs[0], dirs[1]} in ({"left", "right"}, {"front", "back"})):
        return None
    order = {"front": 0, "back": 0, "left": 1, "right": 1}
    dirs.sort(key=lambda d: order[d])
    if noun == "corner" or len(dirs) == 2:
        return "_".join(dirs) + "_corner" if len(dirs) == 2 else None
    return dirs[0] + "_edge"


def _possessive_region(np_: NounPhrase, words: list[str]) -> list[str]:
    """"the bowl's left side": the words up to the possessive name the object ("the bowl"), the
    place words after it a region of it (``np_.regions``), or, when they name no region
    exactly, ``np_.unplaced`` (the grounder refuses those)."""
    for k, w in enumerate(words[:-1]):
        if w.endswith("'s") and len(w) > 2 and w not in L.DETERMINERS:
            place = words[k + 1 :]
            if not all(L.is_place_word(p) or p in L.INTENSIFIERS or p in L.DETERMINERS for p in place):
                return words
            place = [p for p in place if p not in L.DETERMINERS]
            region = _region_of(place)
            if region is None:
                np_.unplaced.extend(place)
            else:
                np_.regions.append(region)
            return words[:k] + [w[:-2]]
    return words


_CLAUSE_VERBS = frozenset("then align aligning orient rotate turn line keep make ensure leave stand".split())

_ENGLISH = frozenset(
    "the a an to in on into onto of and it is be with from at by for this that my your please you can could would "
    "i me robot put place move set drop take pick up down".split()
)


def _english_fraction(tokens: list[str]) -> float:
    known = L.PLACE_VERBS | L.PICK_VERBS | L.DETERMINERS | _ENGLISH | frozenset(L.KNOWN_OBJECT_NAMES)
    words = [t for t in tokens if t != ","]
    return sum(1 for t in words if t in known) / max(1, len(words))


def parse(text: str, max_chars: int = 300) -> Parsed:
    """Parse an instruction (see the module docstring); raises ``GroundingError`` for empty,
    over-long or non-English text, or text with no goal."""
    text = clean_text(text if text is None or isinstance(text, str) else str(text), "instruction", GroundingError)
    if not text:
        raise GroundingError("the instruction is empty; say which object to move and where, e.g. 'put the apple in the bowl'")
    if len(text) > max_chars:
        raise GroundingError(
            f"the instruction is {len(text)} characters long (limit {max_chars}); give one short instruction, "
            "e.g. 'put the apple in the bowl'"
        )
    letters = [c for c in text if c.isalpha()]
    non_ascii = sum(1 for c in letters if ord(c) > 127)
    if letters and non_ascii / len(letters) > 0.3:
        raise GroundingError(f"the instruction {text!r} does not look like English; only English instructions are supported")
    tokens = tokenize(text)
    if not tokens:
        raise GroundingError(f"the instruction {text!r} has no words; say which object to move and where")
    return _Parser(text, tokens).parse()


def instruction_nouns(text: str, max_chars: int = 300) -> list[str]:
    """The object names an instruction uses ("the red apple" -> "apple"), moved object first,
    for a detector's vocabulary; [] when it cannot be parsed."""
    try:
        parsed = parse(text, max_chars=max_chars)
    except Exception:  # a detector's vocabulary is best effort; grounding reports the error
        return []
    phrases = [parsed.moved, *[c.np for c in parsed.clauses if c.np is not None]]
    out: list[str] = []
    for np_ in phrases:
        for p in [np_, *np_.conjoined]:
            if p.core and not p.pronoun and p.core not in out:
                out.append(p.core)
    return out
