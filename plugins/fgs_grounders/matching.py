"""Open-vocabulary matching of noun phrases to scene objects.

An object's score for a phrase is the best of

* the scene's own ``query`` (semantic features when the representation has them; the base
  ``Scene.query`` matches label words), and
* the cosine similarity of text embeddings (the packaged MiniLM model through
  ``fgs_features.text.embed_texts``) between the phrase and each name of the object: its
  label (weight 1), its other label scores (weight 0.5 + 0.5 * relative confidence) and the
  aliases of those labels (weight 0.9). For a compound phrase the core ("box cutter") and its
  head noun ("cutter") are averaged, so the head decides.

Attributes then narrow the best-scoring objects: colours (CIELAB distance of the object's
median colour to the colour name), sizes (bounding-box volume, height or width) and positions
(robot frame: left = +y, right = -y, front = towards the robot = -x, back = +x). A phrase that
still matches several objects equally well is ambiguous: a ``GroundingError`` lists them,
unless ``pick_best`` is set or the phrase is indefinite ("a mug").

Open-set rejection: a phrase whose head is a known concrete object name (``KNOWN_OBJECT_NAMES``:
"banana", "phone") that no scene object carries, and that is not close to any scene name
(similarity below ``close_threshold``), is an object the scene does not have.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from fgs_core.interfaces import GroundingError
from fgs_core.types import Scene, SceneObject

from fgs_grounders import lexicon as L
from fgs_grounders.parse import NounPhrase

__all__ = ["Match", "ObjectMatcher", "describe_scene", "object_color", "color_score"]


def describe_scene(scene: Scene, ids: Sequence[str] | None = None) -> str:
    """``apple (apple_0), bowl (bowl_0)``: the scene's objects for error messages."""
    objs = [o for o in scene.objects if ids is None or o.id in ids]
    return ", ".join(f"{o.label} ({o.id})" for o in objs) or "(no objects)"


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
    """Similarity in [0, 1] of an RGB colour to a colour name (lightness counts half, since
    shading changes it)."""
    a = _srgb_to_lab(np.asarray(rgb, dtype=float))
    b = _srgb_to_lab(np.asarray(L.COLORS[name], dtype=float))
    d = a - b
    d[0] *= 0.5
    return float(np.exp(-((np.linalg.norm(d) / 45.0) ** 2)))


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
    """Resolves ``NounPhrase``s against a scene (see the module docstring)."""

    encoder: str = "minilm"
    aliases: Mapping[str, Sequence[str]] = field(default_factory=lambda: dict(L.DEFAULT_ALIASES))
    min_score: float = 0.35
    margin: float = 0.05
    attribute_window: float = 0.15
    close_threshold: float = 0.6
    color_min: float = 0.2
    pick_best: bool = False
    open_set: bool = True

    # -- text
    def _embed(self, texts: Sequence[str]) -> np.ndarray:
        from fgs_features.text import embed_texts

        return embed_texts(list(texts), encoder=self.encoder)

    def warm_up(self) -> None:
        """Load the text model and embed the known-names vocabulary (once per process)."""
        self._embed(list(L.KNOWN_OBJECT_NAMES) + ["apple"])
        self._embed(["warm up the text model", "a second phrase"])  # first inference is slow

    def object_names(self, obj: SceneObject) -> list[tuple[str, float]]:
        """(name, weight) for every name of ``obj``: label, other label scores, aliases."""
        names: dict[str, float] = {obj.label.lower().replace("_", " "): 1.0}
        scores = {str(k).lower().replace("_", " "): float(v) for k, v in dict(obj.label_scores).items()}
        top = max(scores.values(), default=1.0) or 1.0
        for k, v in scores.items():
            w = 0.5 + 0.5 * max(0.0, v) / top
            names[k] = max(names.get(k, 0.0), w)
        for k, w in list(names.items()):
            for a in self.aliases.get(k, ()):  # aliases of each name
                a = str(a).lower()
                names[a] = max(names.get(a, 0.0), 0.9 * w)
        return list(names.items())

    def label_scores(self, np_: NounPhrase, scene: Scene, exclude: Sequence[str] = ()) -> dict[str, float]:
        """Score of every (non-excluded) scene object for the phrase's core, in [0, 1]."""
        objs = [o for o in scene.objects if o.id not in exclude]
        if np_.generic:
            return {o.id: 1.0 for o in objs}
        per_obj = [self.object_names(o) for o in objs]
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

    def _open_set_check(self, np_: NounPhrase, scene: Scene) -> None:
        head = np_.head
        known = set(L.KNOWN_OBJECT_NAMES)
        if head not in known and head.endswith("s") and head[:-1] in known:
            head = head[:-1]
        if not self.open_set or head not in known:
            return
        names = sorted({n for o in scene.objects for n, _ in self.object_names(o)})
        if head in names or np_.core in names or any(head in n.split() for n in names):
            return
        E = self._embed([head] + names)
        close = float((E[1:] @ E[0]).max()) if names else 0.0
        if close >= self.close_threshold:
            return
        raise GroundingError(
            f"there is no {head!r} in the scene ({np_.text!r}); the scene has: {describe_scene(scene)}",
            candidates=[o.id for o in scene.objects],
        )

    # -- resolution
    def resolve(self, np_: NounPhrase, scene: Scene, exclude: Sequence[str] = (), role: str = "object") -> Match:
        """Choose the scene object ``np_`` names among those not in ``exclude`` (``role`` is
        ``object`` or ``reference``, for messages); raises ``GroundingError`` when none or
        several match. ``Match.scores`` scores every scene object, excluded ones too."""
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
        if best < self.min_score:
            top = sorted(scores.items(), key=lambda kv: -kv[1])[:3]
            raise GroundingError(
                f"no object in the scene matches {np_.text!r} (best: "
                + ", ".join(f"{scene.object(i).label} ({i}) {s:.2f}" for i, s in top)
                + f", below {self.min_score}); the scene has: {describe_scene(scene)}",
                candidates=[i for i, _ in top],
            )
        has_attr = bool(np_.colors or np_.sizes or np_.positions or np_.post_positions)
        window = self.attribute_window if has_attr else self.margin
        cands = [i for i in scores if scores[i] >= max(self.min_score, best - window)]
        cands.sort(key=lambda i: -scores[i])
        notes: list[str] = []
        objs = {o.id: o for o in scene.objects}

        for color in np_.colors:
            cs = {i: color_score(object_color(objs[i]), color) for i in cands}
            order = sorted(cands, key=lambda i: -cs[i])
            if cs[order[0]] < self.color_min:
                raise GroundingError(
                    f"no {color} object matches {np_.text!r}: "
                    + ", ".join(f"{objs[i].label} ({i}) looks {_closest_color_name(object_color(objs[i]))}" for i in order)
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
            if self.pick_best or indefinite:
                chosen = cands[0]
                why = "pick_best is set" if self.pick_best else f"{np_.text!r} is indefinite"
                notes.append(f"{np_.text!r} matches {', '.join(cands)} equally well; picked {chosen} because {why}")
                cands = [chosen]
            else:
                raise GroundingError(
                    f"{np_.text!r} is ambiguous: it matches "
                    + ", ".join(f"{objs[i].label} ({i}, score {scores[i]:.2f})" for i in cands)
                    + "; name one by colour, size or position ('the red ...', 'the larger ...', 'the one on the left'), "
                    "or set pick_best=true",
                    candidates=cands,
                )
        return Match(object_id=cands[0], scores={k: round(v, 4) for k, v in all_scores.items()}, notes=notes, unused_positions=unused)


def _closest_color_name(rgb: np.ndarray) -> str:
    names = [n for n in L.COLORS if n not in ("grey", "violet")]
    return max(names, key=lambda n: color_score(rgb, n))
