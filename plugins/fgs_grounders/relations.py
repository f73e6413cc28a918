"""From grounded clauses to ``Relation``s: the relation vocabulary, its parameters, and the
reinterpretations a reference forces (documented in ``docs/grounding.md``).

* What a reference offers (``support_kind``) comes from its shape: its ``SupportSurface``s,
  or none when its ``support_evidence`` is ``"geometry"``; its label decides only when the
  geometry could not say. ``support_note`` says which decided, for the task's notes.
* ``inside`` needs a reference whose support surface is a container; a flat one (a tray,
  a plate) turns it into ``on``, with a note.
* ``on`` a deep container (walls of ``DEEP_WALL`` or more: a bowl, a box) turns into ``inside``,
  with a note; ``on`` a shallow one (a tray with a low rim) stays ``on`` its bed.
* ``default`` (the prepositions "to", "at", "over to") becomes the reference's natural
  relation: ``inside`` a container, ``on`` a flat support, ``near`` anything else.
* A region ("near the left edge", "in the middle") is a second relation: ``near`` the same
  reference with ``params["side"]`` (``left``, ``right``, ``front``, ``back`` or ``center``,
  the anchor the constraints scorer puts on the reference) and ``params["frame"]``, weighted
  ``region_weight``; a corner is two of them (``front`` and ``left``). ``REGION_SIDES`` maps
  the region names of ``REGIONS`` to sides.
* Directional relations carry ``params["frame"]``: ``robot`` (x forward, y to the robot's
  left) or ``camera:NAME``.
"""

from __future__ import annotations

from typing import Mapping

from fgs_core.types import SceneObject

__all__ = [
    "REGIONS",
    "REGION_SIDES",
    "CONTAINER_LABELS",
    "FLAT_LABELS",
    "support_kind",
    "support_note",
    "natural_relation",
    "fit_relation_to_reference",
]

REGIONS: tuple[str, ...] = (
    "center",
    "left_edge",
    "right_edge",
    "front_edge",
    "back_edge",
    "front_left_corner",
    "front_right_corner",
    "back_left_corner",
    "back_right_corner",
)

REGION_SIDES: dict[str, tuple[str, ...]] = {
    "center": ("center",),
    "left_edge": ("left",),
    "right_edge": ("right",),
    "front_edge": ("front",),
    "back_edge": ("back",),
    "front_left_corner": ("front", "left"),
    "front_right_corner": ("front", "right"),
    "back_left_corner": ("back", "left"),
    "back_right_corner": ("back", "right"),
}

# Used only when the geometry could not say what a reference offers (no SupportSurface and
# ``support_evidence`` "unknown": too little of its shape seen, or a representation that does
# not estimate them): then its label decides.
CONTAINER_LABELS = frozenset("bowl box basket bin bucket cup mug pot jar crate drawer container carton bag pan can vase glass".split())
FLAT_LABELS = frozenset("tray plate table board saucer platter shelf mat coaster lid book cutting".split())
DEEP_WALL = 0.035  # m: "on" a container with walls at least this high means inside it (a tray's rim is lower)
TABLE_WORDS = frozenset("table tabletop table-top counter desk surface worktop bench".split())


def _label_kind(obj: SceneObject) -> tuple[str | None, str | None]:
    """The support kind ``obj``'s label names, and the word that names it."""
    words = obj.label.lower().replace("_", " ").split()
    for word in words:
        if word in CONTAINER_LABELS:
            return "container", word
    for word in words:
        if word in FLAT_LABELS:
            return "flat", word
    return None, None


def support_kind(obj: SceneObject) -> str | None:
    """``container``, ``flat`` or None (neither, or unknown) for a reference object.

    Geometry before words: the object's ``supports`` decide; an object without any whose
    ``support_evidence`` is ``"geometry"`` offers none (its shape was seen: a closed box
    called "box" that showed no interior is no container). Only when the geometry could not
    say (``"unknown"``) does the label decide (``CONTAINER_LABELS``, ``FLAT_LABELS``).
    """
    kinds = {s.kind for s in obj.supports}
    if "container" in kinds:
        return "container"
    if "flat" in kinds:
        return "flat"
    if obj.support_evidence == "geometry":
        return None
    return _label_kind(obj)[0]


def support_note(obj: SceneObject) -> str:
    """Which decided what reference ``obj`` offers, its shape or its label, in words for
    ``TaskSpec.notes``: "box (box_0): a flat top, from its shape"."""
    name = f"{obj.label} ({obj.id})"
    kinds = {s.kind for s in obj.supports}
    kind = "container" if "container" in kinds else "flat" if "flat" in kinds else None
    what = {"container": "a container", "flat": "a flat top"}
    if kind is not None:
        source = "from its shape" if obj.support_evidence == "geometry" else "from the support surfaces the scene gives it"
        return f"{name}: {what[kind]}, {source}"
    if obj.support_evidence == "geometry":
        return f"{name}: neither a container nor a flat top, from its shape"
    by_label, word = _label_kind(obj)
    if by_label is None:
        return f"{name}: too little of its shape seen, and its label names neither a container nor a flat support"
    return f"{name}: too little of its shape seen; {word!r} read as {what[by_label]} by its label"


def natural_relation(obj: SceneObject) -> str:
    """The relation "to the X" means for reference ``obj``."""
    kind = support_kind(obj)
    return {"container": "inside", "flat": "on"}.get(kind, "near")


def fit_relation_to_reference(kind: str, phrase: str, ref: SceneObject) -> tuple[str, str | None]:
    """The relation kind the reference can offer, and a note when it differs from ``kind``."""
    sk = support_kind(ref)
    if kind == "default":
        new = natural_relation(ref)
        return new, f"{phrase!r} {ref.label} read as {new!r} ({ref.label} is {_what(sk)})"
    if kind == "within":  # "in the middle of X", "near the left edge of X": inside or on X
        new = {"container": "inside", "flat": "on"}.get(sk, "inside")
        return new, None if sk else f"{ref.label} ({ref.id}) has no known support surface: {phrase!r} read as 'inside'"
    if kind == "inside" and sk == "flat":
        return "on", f"{ref.label} ({ref.id}) offers a flat surface, not an interior: {phrase!r} read as 'on'"
    if kind == "on" and sk == "container" and _wall_height(ref) >= DEEP_WALL:
        return "inside", f"{ref.label} ({ref.id}) is a deep container: {phrase!r} read as 'inside'"
    return kind, None


def _wall_height(obj: SceneObject) -> float:
    walls = [s.wall_height for s in obj.supports if s.kind == "container"]
    return max(walls) if walls else DEEP_WALL  # a container known by its label only: deep


def _what(sk: str | None) -> str:
    return {"container": "a container", "flat": "a flat support"}.get(sk, "neither a container nor a flat support")


def relation_params(kind: str, frame: Mapping[str, str] | None, default_frame: str = "robot") -> dict:
    """The minimal parameters of a relation kind (the scorer supplies the rest): a frame for
    a directional kind (one whose registered kind has a ``direction``)."""
    from fgs_core.relations import relation_kinds

    spec = relation_kinds().get(kind)
    if spec is not None and spec.direction is not None:
        return dict(frame) if frame else {"frame": default_frame}
    return {}
