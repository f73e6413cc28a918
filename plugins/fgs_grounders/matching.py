"""Open-vocabulary matching of noun phrases to scene objects.

An object's score for a phrase is the best of

* the scene's own ``query`` (semantic features when the representation has them; the base
  ``Scene.query`` matches label words), and
* the cosine similarity of text embeddings (the packaged MiniLM model through
  ``fgs_core.text.embed_texts``) between the phrase and each name of the object: its
  label (weight 1), its other label scores (weight: confidence relative to the best) and the
  aliases of those labels (weight 0.9). For a compound phrase the core ("box cutter") and its
  head noun ("cutter") are averaged, so the head decides.

Attributes then narrow the best-scoring objects: colours (the share of the object's points
whose nearest colour name, by CIELAB distance, is the one asked for; at least ``color_min``), sizes (bounding-box volume, height or width) and positions
(robot frame: left = +y, right = -y, front = towards the robot = -x, back = +x). A phrase that
still matches several objects equally well is ambiguous. Then the detector's confidence
decides when it is clear: an object whose label score for the name the phrase matches exceeds
every other candidate's by ``confidence_margin`` is taken (a cup mislabelled "apple" in one view
scores 0.55 against the apple's 0.85). Otherwise a ``GroundingError`` lists them, unless
``pick_best`` is set or the phrase is indefinite ("a mug"). Before giving up, a tie among
objects that all carry the asked name (scores of at least ``exact_level``) is settled by the
relation when the caller passes ``fit`` (``fgs_grounders.fit.HoldTest``): of "the box"es, the
only one that can take the moved object is meant. An ambiguity raises ``AmbiguousMatch``, a
``GroundingError`` that keeps every candidate's score.

A category word that matches no name exactly (best score below ``exact_level``) makes every
object scoring at least ``accept_level`` a candidate: "the fruit" with an apple and a banana
is ambiguous, with an apple and a bowl it is the apple.

Open-set rejection: a phrase whose head is a known concrete object name (``KNOWN_OBJECT_NAMES``:
"banana", "phone") that no scene object carries is an object the scene does not have, unless a
scene name outside that list is close to it (similarity of at least ``close_threshold``:
"knife" and "cutter"). A reference phrase that names the moved object itself is an error.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from fgs_core.errors import GroundingError
from fgs_core.types import UNNAMED_PREFIX, Scene, SceneObject
from fgs_grounders import lexicon as L
from fgs_grounders.parse import NounPhrase

__all__ = ["AmbiguousMatch", "Match", "ObjectMatcher", "describe_scene", "object_color", "color_score", "color_name", "color_shares", "describe_colors"]


class AmbiguousMatch(GroundingError):
    """A phrase names several objects equally well; ``scores`` scores every scene object and
    ``name_match`` says whether every candidate carries the asked name (not a category word)."""

    def __init__(self, message: str, *, candidates, scores: Mapping[str, float], name_match: bool):
        super().__init__(message, candidates=candidates)
        self.scores = dict(scores)
        self.name_match = bool(name_match)


def describe_scene(scene: Scene, ids: Sequence[str] | None = None) -> str:
    """``apple (apple_0), bowl (bowl_0)``: the scene's objects for error messages."""
    objs = [o for o in scene.objects if ids is None or o.id in ids]
    text = ", ".join(f"{o.label} ({o.id})" for o in objs) or "(no objects)"
    if any(o.label.startswith(UNNAMED_PREFIX) for o in objs):
        text += (
            f" ({UNNAMED_PREFIX}<k>: instances a class-agnostic detector found but nothing named; "
            "configure a labeller (labeller=clip with a local CLIP model, labeller=human_viewer to name them in the "
            "browser), or name this run's instances with `fgs view RUN_DIR --name` and rerun: docs/perception.md)"
        )
    return text


def missing_instance_hint(noun: str) -> str:
    """What to do when no instance answers ``noun``: the detector may have missed it."""
    return (f"no instance was found for {noun!r}: if it is in the views, the detector missed it; add it with "
            f"`fgs view RUN_DIR --name` (shift-drag a box over its points, *Add as a new object*, name it {noun!r}) "
            "and rerun with the command it prints")


# ----------------------------------------------------------------------------- colour


def _srgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    rgb = np.clip(np.asarray(rgb, dtype=float), 0.0, 1.0)
    lin = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    M = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    xyz = lin @ M.T / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > 0.008856, np.cbrt(xyz), 7.787 * xyz + 16 / 116)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], axis=-1)


def object_color(obj: SceneObject) -> np.ndarray:
    """The median RGB of an object's points, in [0, 1] (uint8 colours are rescaled)."""
    c = np.asarray(obj.colors, dtype=float).reshape(-1, 3)
    if c.size == 0:
        return np.array([0.5, 0.5, 0.5])
    if c.max() > 1.0:
        c = c / 255.0
    return np.median(c, axis=0)


def color_score(rgb: np.ndarray, name: str) -> float:
    """Similarity in [0, 1] of an RGB colour to a colour name: a Gaussian of the CIELAB
    distance to the nearest prototype of the name (lightness counts half: shading changes it)."""
    a = _srgb_to_lab(np.asarray(rgb, dtype=float))
    b = _srgb_to_lab(np.asarray(L.COLORS[name], dtype=float))  # (P, 3) prototypes
    d = b - a
    d[:, 0] *= 0.5
    return float(np.exp(-((np.linalg.norm(d, axis=1).min() / 35.0) ** 2)))


_NAMES = tuple(n for n in L.COLORS if n not in ("grey", "violet"))  # one name per colour
_PROTO_LAB = [_srgb_to_lab(np.asarray(L.COLORS[n], dtype=float)) for n in _NAMES]


def color_shares(obj: SceneObject, max_points: int = 600) -> dict[str, float]:
    """The fraction of an object's points whose nearest colour name is each name (points
    subsampled evenly to ``max_points``), largest first. Two-tone objects (a sponge with a
    green scouring layer on a yellow body) get both names; shading moves few points."""
    c = np.asarray(obj.colors, dtype=float).reshape(-1, 3)
    if c.size == 0:
        return {}
    if c.max() > 1.0:
        c = c / 255.0
    if len(c) > max_points:
        c = c[np.linspace(0, len(c) - 1, max_points).astype(int)]
    lab = _srgb_to_lab(c)
    d = np.stack(
        [np.min(np.linalg.norm((lab[:, None, :] - P[None]) * np.array([0.5, 1.0, 1.0]), axis=2), axis=1) for P in _PROTO_LAB], axis=1
    )
    counts = np.bincount(np.argmin(d, axis=1), minlength=len(_NAMES)) / len(c)
    order = np.argsort(-counts)
    return {_NAMES[k]: float(counts[k]) for k in order if counts[k] > 0}


def _measure(obj: SceneObject, measure: str) -> float:
    ext = np.asarray(obj.bounds.extent, dtype=float)
    if measure == "height":
        return float(ext[2])
    if measure == "width":
        return float(max(ext[0], ext[1]))
    return float(np.prod(np.maximum(ext, 1e-4)))


def _position_value(obj: SceneObject, pos: str, center: np.ndarray) -> float:
    """Larger is more ``pos`` (robot frame)."""
    c = obj.centroid
    if pos == "left":
        return float(c[1])
    if pos == "right":
        return float(-c[1])
    if pos == "front":
        return float(-c[0])
    if pos == "back":
        return float(c[0])
    return float(-np.linalg.norm(c[:2] - center[:2]))  # middle


# ----------------------------------------------------------------------------- matching


@dataclass
class Match:
    """The object chosen for a phrase, the score of every scene object, what narrowed the
    choice (notes) and position words that picked nothing (returned for region use)."""

    object_id: str
    scores: dict[str, float]
    notes: list[str] = field(default_factory=list)
    unused_positions: list[tuple[str, bool]] = field(default_factory=list)


@dataclass
class ObjectMatcher:
    """Resolves ``NounPhrase``s against a scene (see the module docstring).

    ``encoder``, ``min_score``, ``margin``, ``pick_best`` and ``confidence_margin`` are the
    grounder's options (``fgs_grounders.config``: ``text_encoder``, ``min_score``,
    ``ambiguity_margin``, ``pick_best``, ``confidence_margin``), declared there once and given
    by keyword; the other fields are the matcher's own constants."""

    encoder: str = field(kw_only=True)
    min_score: float = field(kw_only=True)
    margin: float = field(kw_only=True)
    pick_best: bool = field(kw_only=True)
    confidence_margin: float | None = field(kw_only=True)
    aliases: Mapping[str, Sequence[str]] = field(default_factory=lambda: dict(L.DEFAULT_ALIASES))
    attribute_window: float = 0.25
    accept_level: float = 0.5
    exact_level: float = 0.8
    self_gap: float = 0.2
    close_threshold: float = 0.6
    color_min: float = 0.2
    open_set: bool = True

    # -- text
    def _embed(self, texts: Sequence[str]) -> np.ndarray:
        """Unit text embeddings (``fgs_core.text``; the encoder caches them per text). A few
        short phrases encode fastest on one thread: torch's thread pool is narrowed while
        encoding (on a busy 2-core machine this took a new phrase from ~1.5 s to ~50 ms)."""
        from fgs_core.text import embed_texts

        torch = sys.modules.get("torch") if self.encoder != "hash" else None
        if torch is None:
            return embed_texts(list(texts), encoder=self.encoder)
        n = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            return embed_texts(list(texts), encoder=self.encoder)
        finally:
            torch.set_num_threads(n)

    def warm_up(self) -> None:
        """Load the text model and embed the known-names vocabulary (once per process)."""
        self._embed(list(L.KNOWN_OBJECT_NAMES) + ["apple"])
        self._embed(["warm up the text model", "a second phrase"])  # first inference is slow

    def object_names(self, obj: SceneObject, scene: Scene | None = None) -> list[tuple[str, float]]:
        """(name, weight) for every name of ``obj``: its label (1), its other label scores
        (confidence relative to the best), and at weight 0.9 the aliases of those names and
        the synonyms the scene declares (``scene.metadata["synonyms"]``: label -> names)."""
        names: dict[str, float] = {_norm(obj.label): 1.0}
        scores = {_norm(k): float(v) for k, v in dict(obj.label_scores).items()}
        top = max(scores.values(), default=1.0) or 1.0
        for k, v in scores.items():
            names[k] = max(names.get(k, 0.0), max(0.0, v) / top)
        synonyms = _scene_synonyms(scene)
        for k, w in list(names.items()):
            for a in list(self.aliases.get(k, ())) + list(synonyms.get(k, ())):
                a = _norm(a)
                names[a] = max(names.get(a, 0.0), 0.9 * w)
        return list(names.items())

    def label_scores(self, np_: NounPhrase, scene: Scene, exclude: Sequence[str] = ()) -> dict[str, float]:
        """Score of every (non-excluded) scene object for the phrase's core, in [0, 1]."""
        objs = [o for o in scene.objects if o.id not in exclude]
        if np_.generic:
            return {o.id: 1.0 for o in objs}
        as_id = np_.core.replace(" ", "_")
        if any(o.id == as_id for o in scene.objects):  # "put cube_0 in bowl_0": an object id
            return {o.id: 1.0 if o.id == as_id else 0.0 for o in objs}
        per_obj = [self.object_names(o, scene) for o in objs]
        flat = sorted({n for names in per_obj for n, _ in names})
        queries = [np_.core] if np_.core == np_.head else [np_.core, np_.head]
        E = self._embed(queries + flat)
        q, lab = E[: len(queries)], E[len(queries) :]
        sim = q @ lab.T
        sim = sim.mean(axis=0) if len(queries) > 1 else sim[0]
        col = {n: k for k, n in enumerate(flat)}
        own_query = type(scene).query is not Scene.query
        qs = scene.query(np_.core if own_query else np_.head)
        out: dict[str, float] = {}
        for o, names in zip(objs, per_obj):
            s = max(w * float(sim[col[n]]) for n, w in names)
            out[o.id] = float(np.clip(max(s, float(qs.get(o.id, 0.0))), 0.0, 1.0))
        return out

    def label_confidence(self, np_: NounPhrase, objs: Sequence[SceneObject]) -> dict[str, float]:
        """Each object's detector confidence in the name ``np_`` matches: the label score of
        its label that matches the phrase best (text similarity times the label's confidence
        relative to its best, as in ``object_names``). An object without label scores is 1.0
        sure of its label, so objects told apart by name alone ("the fruit": an apple and a
        lemon) stay tied."""
        per_obj = []
        for o in objs:
            sc = {_norm(k): float(v) for k, v in dict(o.label_scores).items()} or {_norm(o.label): 1.0}
            sc.setdefault(_norm(o.label), max(sc.values()))
            per_obj.append(sc)
        labels = sorted({k for sc in per_obj for k in sc})
        queries = [np_.core] if np_.core == np_.head else [np_.core, np_.head]
        E = self._embed(queries + labels)
        sim = E[: len(queries)] @ E[len(queries) :].T
        sim = sim.mean(axis=0) if len(queries) > 1 else sim[0]
        col = {n: k for k, n in enumerate(labels)}
        out = {}
        for o, sc in zip(objs, per_obj):
            top = max(sc.values()) or 1.0
            matched = max(sc, key=lambda k: max(0.0, sc[k]) / top * float(sim[col[k]]))
            out[o.id] = sc[matched]
        return out

    def _confident_one(self, np_: NounPhrase, objs: Sequence[SceneObject]) -> tuple[str, float, float] | None:
        """(id, its confidence, the runner-up's) of the object whose ``label_confidence``
        leads every other by ``confidence_margin``; None when none does or the margin is off."""
        if self.confidence_margin is None or len(objs) < 2:
            return None
        conf = self.label_confidence(np_, objs)
        order = sorted(conf, key=lambda i: -conf[i])
        lead, runner_up = conf[order[0]], conf[order[1]]
        return (order[0], lead, runner_up) if lead - runner_up >= self.confidence_margin else None

    def trim(self, np_: NounPhrase, scene: Scene) -> tuple[NounPhrase, list[str]]:
        """Drop trailing words that are not part of the name ("the bowl pronto"): when the
        core without them names a scene object exactly and the whole core does not, and the
        last word is neither a known object name nor a word of a scene name. Returns the
        phrase and the dropped words."""
        words = np_.core.split()
        if len(words) < 2 or np_.conjoined:
            return np_, []
        scene_words = {w for o in scene.objects for n, _ in self.object_names(o, scene) for w in n.split()}
        if words[-1] in scene_words or words[-1] in L.KNOWN_OBJECT_NAMES or words[-1] in L.CATEGORY_WORDS:
            return np_, []
        full = max(self.label_scores(np_, scene).values(), default=0.0)
        for k in range(len(words) - 1, 0, -1):
            shorter = NounPhrase(**{**np_.__dict__, "core": " ".join(words[:k]), "head": words[k - 1], "conjoined": []})
            if max(self.label_scores(shorter, scene).values(), default=0.0) >= self.exact_level > full:
                return shorter, words[k:]
        return np_, []

    def _open_set_check(self, np_: NounPhrase, scene: Scene) -> None:
        """Reject a known concrete object name the scene does not have. A scene name that is
        itself a known name (a different category: "pen" is not "marker") never counts as
        close; other scene names do when their similarity reaches ``close_threshold``."""
        known = set(L.KNOWN_OBJECT_NAMES)
        head = np_.head
        if head not in known and head.endswith("s") and head[:-1] in known:
            head = head[:-1]
        if not self.open_set or head not in known or any(o.id == np_.core.replace(" ", "_") for o in scene.objects):
            return
        names = sorted({n for o in scene.objects for n, _ in self.object_names(o, scene)})
        if head in names or np_.core in names or any(head in n.split() or head + "s" == n for n in names):
            return
        open_names = [n for n in names if n not in known and n.split()[-1] not in known and n not in L.CATEGORY_WORDS]
        if open_names:
            E = self._embed([head] + open_names)
            if float((E[1:] @ E[0]).max()) >= self.close_threshold:
                return
        raise GroundingError(
            f"there is no {head!r} in the scene ({np_.text!r}); {missing_instance_hint(head)}; the scene has: {describe_scene(scene)}",
            candidates=[o.id for o in scene.objects],
        )

    # -- resolution
    def resolve(
        self, np_: NounPhrase, scene: Scene, exclude: Sequence[str] = (), role: str = "object", fit: Callable[[SceneObject], bool] | None = None
    ) -> Match:
        """Choose the scene object ``np_`` names among those not in ``exclude`` (``role`` is
        ``object`` or ``reference``, for messages); raises ``GroundingError`` when none match
        and ``AmbiguousMatch`` when several do. ``fit`` (a ``HoldTest``) settles a tie by name
        that nothing else settled. ``Match.scores`` scores every scene object, excluded ones too."""
        if np_.quantified:
            raise GroundingError(f"{np_.text!r} names several objects; one object at a time is supported")
        if np_.conjoined:
            names = ", ".join(repr(n.core or n.text) for n in [np_] + np_.conjoined)
            raise GroundingError(
                f"the instruction names several {'objects to move' if role == 'object' else 'references'} ({names}); "
                "one object at a time is supported: give one instruction per object"
            )
        all_scores = self.label_scores(np_, scene)
        scores = {k: v for k, v in all_scores.items() if k not in exclude}
        if not scores:
            raise GroundingError(f"no object left for {np_.text!r} once {', '.join(exclude)} is taken; the scene has: {describe_scene(scene)}")
        if not np_.generic:
            self._open_set_check(np_, scene)
        best = max(scores.values())
        top_all = max(all_scores, key=all_scores.get)  # a phrase naming the moved object says so, before "no match"
        if top_all in exclude and not np_.other and all_scores[top_all] - best > self.self_gap:
            raise GroundingError(
                f"{np_.text!r} names {scene.object(top_all).label} ({top_all}), the object being moved; "
                f"name a different {role}; the scene has: {describe_scene(scene)}",
                candidates=[top_all],
            )
        if best < self.min_score:
            top = sorted(scores.items(), key=lambda kv: -kv[1])[:3]
            raise GroundingError(
                f"no object in the scene matches {np_.text!r} (best: "
                + ", ".join(f"{scene.object(i).label} ({i}) {s:.2f}" for i, s in top)
                + f", below {self.min_score}); {missing_instance_hint(np_.core or np_.text)}; the scene has: {describe_scene(scene)}",
                candidates=[i for i, _ in top],
            )
        has_attr = bool(np_.colors or np_.sizes or np_.positions or np_.post_positions)
        window = self.attribute_window if has_attr else self.margin
        floor = max(self.min_score, best - window)
        if best < self.exact_level or has_attr:  # a category word ("the fruit"), or attributes to choose by
            floor = min(floor, max(self.min_score, self.accept_level))
        cands = [i for i in scores if scores[i] >= floor]
        cands.sort(key=lambda i: -scores[i])
        notes: list[str] = []
        objs = {o.id: o for o in scene.objects}

        for color in np_.colors:
            cs = {}
            for i in cands:  # the share of the object's points of that colour ("green|yellow": either)
                shares = color_shares(objs[i])
                c = max(_color_match(shares, alt) for alt in color.split("|"))
                cs[i] = c if c >= self.color_min else 0.0
            order = sorted(cands, key=lambda i: -cs[i])
            if cs[order[0]] <= 0.0:
                raise GroundingError(
                    f"no {color.replace('|', ' or ')} object matches {np_.text!r}: "
                    + ", ".join(f"{objs[i].label} ({i}) looks {describe_colors(objs[i])}" for i in order)
                    + f"; the scene has: {describe_scene(scene)}",
                    candidates=order,
                )
            keep = [i for i in order if cs[i] >= cs[order[0]] - 0.15]
            if len(keep) < len(cands):
                notes.append(f"{color!r} chose {', '.join(keep)} among {', '.join(cands)}")
            cands = keep
        for measure, sign in np_.sizes:
            if len(cands) < 2:
                break
            v = {i: sign * _measure(objs[i], measure) for i in cands}
            order = sorted(cands, key=lambda i: -v[i])
            a, b = abs(v[order[0]]), abs(v[order[1]])
            if abs(a - b) >= 0.1 * max(a, b, 1e-9):
                notes.append(f"{'larger' if sign > 0 else 'smaller'} {measure} chose {order[0]} among {', '.join(cands)}")
                cands = [order[0]]
        unused: list[tuple[str, bool]] = []
        center = np.mean([objs[i].centroid for i in cands], axis=0) if cands else np.zeros(3)
        for pos, region_noun in [(p, False) for p in np_.positions] + list(np_.post_positions):
            if len(cands) < 2:
                unused.append((pos, region_noun))
                continue
            v = {i: _position_value(objs[i], pos, center) for i in cands}
            order = sorted(cands, key=lambda i: -v[i])
            if v[order[0]] - v[order[1]] >= 0.02:
                notes.append(f"{pos!r} chose {order[0]} among {', '.join(cands)} (robot frame)")
                cands = [order[0]]
        if len(cands) > 1:
            indefinite = np_.text.split()[:1] in (["a"], ["an"], ["any"])
            confident = None if self.pick_best or indefinite else self._confident_one(np_, [objs[i] for i in cands])
            by_name = min(scores[i] for i in cands) >= self.exact_level
            settle_by_fit = fit is not None and by_name and confident is None and not (self.pick_best or indefinite)
            able = [i for i in cands if fit(objs[i])] if settle_by_fit else []
            if self.pick_best or indefinite:
                chosen = cands[0]
                why = "pick_best is set" if self.pick_best else f"{np_.text!r} is indefinite"
                notes.append(f"{np_.text!r} matches {', '.join(cands)} equally well; picked {chosen} because {why}")
                cands = [chosen]
            elif confident is not None:
                chosen, lead, runner_up = confident
                notes.append(
                    f"{np_.text!r} matches {', '.join(cands)} equally well by name; {chosen} is the confident one "
                    f"(label confidence {lead:.2f} against {runner_up:.2f})"
                )
                cands = [chosen]
            elif len(able) == 1:
                how = fit.describe() if hasattr(fit, "describe") else "fits"
                notes.append(f"{np_.text!r} matches {', '.join(cands)} equally well by name; only {able[0]} {how}")
                cands = able
            else:
                raise AmbiguousMatch(
                    f"{np_.text!r} is ambiguous: it matches "
                    + ", ".join(f"{objs[i].label} ({i}, score {scores[i]:.2f})" for i in cands)
                    + "; name one by colour, size or position ('the red ...', 'the larger ...', 'the one on the left'), "
                    "or set pick_best=true",
                    candidates=cands,
                    scores=all_scores,
                    name_match=by_name,
                )
        return Match(object_id=cands[0], scores={k: round(v, 4) for k, v in all_scores.items()}, notes=notes, unused_positions=unused)


def _norm(text: str) -> str:
    return " ".join(str(text).lower().replace("_", " ").split())


def _scene_synonyms(scene: Scene | None) -> dict[str, list[str]]:
    meta = (scene.metadata if scene is not None else None) or {}
    syn = meta.get("synonyms") if isinstance(meta, Mapping) else None
    if not isinstance(syn, Mapping):
        return {}
    return {_norm(k): [str(v) for v in (vals or ())] for k, vals in syn.items()}


def _color_match(shares: Mapping[str, float], name: str) -> float:
    """The share of points of colour ``name``, plus its neighbours' shares at their weights
    (``lexicon.COLOR_NEIGHBOURS``: white under shade reads as gray)."""
    extra = L.COLOR_NEIGHBOURS.get(name, {})
    return min(1.0, shares.get(name, 0.0) + sum(w * shares.get(n, 0.0) for n, w in extra.items()))


def describe_colors(obj: SceneObject, min_share: float = 0.2) -> str:
    """``yellow and green``: the colour names covering at least ``min_share`` of the object."""
    shares = color_shares(obj)
    names = [n for n, v in shares.items() if v >= min_share] or list(shares)[:1] or ["of no colour"]
    return " and ".join(names)


def color_name(rgb: np.ndarray) -> str:
    """The colour name closest to an RGB colour in [0, 1]."""
    names = [n for n in L.COLORS if n not in ("grey", "violet")]
    return max(names, key=lambda n: color_score(rgb, n))
