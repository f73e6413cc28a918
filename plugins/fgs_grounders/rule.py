"""``grounder=rule``: grammar-based grounding with open-vocabulary object matching.

``RuleGrounder.ground(instruction, scene)`` parses the instruction (``fgs_grounders.parse``),
resolves its noun phrases against the scene's objects (``fgs_grounders.matching``) and builds
the relations (``fgs_grounders.relations``). Everything it did not understand or
reinterpreted is said in ``TaskSpec.notes``; anything it cannot ground raises
``GroundingError`` with the candidates and the unparsed words.
"""

from __future__ import annotations

from typing import Any, Sequence

from fgs_core.config import component_options
from fgs_core.errors import ConfigError, GroundingError
from fgs_core.types import Relation, Scene, SceneObject, TaskSpec
from fgs_grounders import lexicon as L
from fgs_grounders.config import RuleGrounderConfig
from fgs_grounders.fit import PLACEMENT_RELATIONS, HoldTest
from fgs_grounders.matching import AmbiguousMatch, Match, ObjectMatcher, describe_scene
from fgs_grounders.parse import Clause, instruction_nouns, parse
from fgs_grounders.relations import REGION_SIDES, TABLE_WORDS, fit_relation_to_reference, relation_params, support_note

__all__ = ["RuleGrounder"]

_POSITION_TO_REGION = {"left": "left_edge", "right": "right_edge", "front": "front_edge", "back": "back_edge", "middle": "center"}


class RuleGrounder:
    """Grounds "put the red mug in the bowl, near the left edge" and its paraphrases.

    Constructor arguments are the fields of ``RuleGrounderConfig``.
    """

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_grounders.config.RuleGrounderConfig``, declared there once."""
        opt = self.options = component_options(RuleGrounderConfig, options, "grounder=rule")
        if opt.default_frame not in ("robot",) and not opt.default_frame.startswith("camera:"):
            raise ConfigError(f"grounder.default_frame={opt.default_frame!r}; valid: 'robot' or 'camera:<name>'")
        self.matcher = ObjectMatcher(
            encoder=opt.text_encoder,
            aliases=dict(L.DEFAULT_ALIASES if opt.aliases is None else opt.aliases),
            min_score=opt.min_score,
            margin=opt.ambiguity_margin,
            pick_best=opt.pick_best,
            confidence_margin=opt.confidence_margin,
        )
        self.weights = {str(k): float(v) for k, v in dict(opt.weights or {}).items()}
        if opt.preload:
            self.matcher.warm_up()

    def _frame(self, parsed_frame: dict | None) -> dict:
        if parsed_frame:
            return dict(parsed_frame)
        return {"frame": self.options.default_frame}

    def ground_plan(self, instruction: str, scene: Scene):
        """The ``TaskPlan`` of an instruction with one goal or several (``fgs_grounders.plan``);
        one goal gives exactly ``ground(instruction, scene)``."""
        from fgs_grounders.plan import ground_plan

        return ground_plan(self, instruction, scene)

    def nouns(self, instruction: str) -> list[str]:
        """The object names ``instruction`` uses, for a detector's vocabulary (``fgs_core.interfaces.NounSource``)."""
        return instruction_nouns(instruction, max_chars=self.options.max_chars)

    @staticmethod
    def _refuse_unread_places(instruction: str, parsed, clauses: Sequence[Clause], dropped: Sequence[str], scene: Scene) -> None:
        """``GroundingError`` when words that name a place (``lexicon.PLACE_WORDS``: side,
        left, front, corner...) were not understood, or were read as part of an object's name
        that no scene object has: the sentence asked for a place the relations would not hold,
        so nothing is acted on (it used to go on with another relation, a note saying so)."""
        names = {w for o in scene.objects for w in o.label.lower().replace("_", " ").split()}
        unread: list[str] = []
        for w in list(parsed.unparsed) + [w for d in dropped for w in d.split()]:
            if L.is_place_word(w) and w not in names:
                unread.append(w)
        for np_ in [parsed.moved] + [c.np for c in clauses if c.np is not None]:
            unread += np_.unplaced
            unread += [w for w in np_.core.split() if L.is_place_word(w) and w not in names]
        if unread:
            words = ", ".join(repr(w) for w in dict.fromkeys(unread))
            raise GroundingError(
                f"{words} in {instruction!r} names a place that was not understood; refused rather than placing the object "
                "by another relation: say it as a region of the reference ('in the bowl, near its left edge', "
                "'at the front-left corner of the tray') or as a relation ('to the left of the bowl')",
                unparsed=" ".join(dict.fromkeys(unread)),
            )

    def ground(self, instruction: str, scene: Scene, *, moved_id: str | None = None, reference_id: str | None = None) -> TaskSpec:
        """The ``TaskSpec`` of ``instruction`` over ``scene``'s object ids (see the module doc).

        ``moved_id`` and ``reference_id`` (used by ``ground_plan`` for one goal of several) fix
        the moved object and the first clause's reference instead of matching their phrases:
        a member a plural covers, the object an earlier goal moved ("then the green one on top")."""
        parsed = parse(instruction, max_chars=self.options.max_chars)
        notes: list[str] = list(parsed.notes)
        if parsed.unparsed:
            msg = "not understood: " + ", ".join(repr(u) for u in parsed.unparsed)
            if self.options.strict:
                raise GroundingError(f"{msg} in {instruction!r} (strict=true)", unparsed=" ".join(parsed.unparsed))
            notes.append(msg)
        if not scene.objects:
            raise GroundingError(f"the scene has no objects to ground {instruction!r} in")

        # Drop "on the table" (the table supports everything; it is not an object here).
        clauses: list[Clause] = []
        for c in parsed.clauses:
            if c.np is not None and c.np.head in TABLE_WORDS and not any(
                c.np.head in o.label.lower().split() for o in scene.objects
            ):
                notes.append(f"{c.phrase} {c.np.text!r}: the table supports every placement; no constraint added")
                continue
            clauses.append(c)
        if not clauses:
            raise GroundingError(
                f"the instruction {instruction!r} gives no goal relative to an object of the scene; "
                f"the scene has: {describe_scene(scene)}"
            )
        for c in clauses:
            if c.np is not None and c.np.pronoun:
                raise GroundingError(f"{c.phrase} {c.np.text!r}: which object is {c.np.text!r}? Name it (the scene has: {describe_scene(scene)})")
            if c.kind == "region" and c.np is None:
                raise GroundingError(f"{c.phrase!r} in {instruction!r}: a region of which object? e.g. 'in the bowl, near the left edge'")

        dropped: list[str] = []
        parsed.moved, d = self.matcher.trim(parsed.moved, scene)
        dropped += d
        for c in clauses:
            if c.np is not None:
                c.np, d = self.matcher.trim(c.np, scene)
                dropped += d
        if dropped:
            msg = "not understood: " + ", ".join(repr(u) for u in dropped)
            if self.options.strict:
                raise GroundingError(f"{msg} in {instruction!r} (strict=true)", unparsed=" ".join(dropped))
            notes.append(msg)

        self._refuse_unread_places(instruction, parsed, clauses, dropped, scene)

        match_scores: dict[str, dict[str, float]] = {}
        ref_matches: dict[int, Match] = {}
        moved_np = parsed.moved

        def hold_test(c: Clause, moved_obj: SceneObject | None) -> HoldTest | None:
            if not self.options.resolve_by_fit or moved_obj is None or c.kind not in PLACEMENT_RELATIONS:
                return None
            return HoldTest(moved_obj, c.kind)

        def resolve_refs(exclude: Sequence[str], moved_obj: SceneObject | None = None) -> None:
            last: Match | None = None
            for k, c in enumerate(clauses):
                if c.np is None:
                    continue
                if c.np.part_of_previous:  # "parallel to its long side": the previous reference
                    if last is None:
                        raise GroundingError(f"{c.phrase} {c.np.text!r}: whose {c.np.part_of_previous}? Name the object")
                    ref_matches[k] = last
                    continue
                if reference_id is not None and last is None:
                    ref_matches[k] = last = Match(object_id=reference_id, scores={})
                    continue
                m = self.matcher.resolve(c.np, scene, exclude=exclude, role="reference", fit=hold_test(c, moved_obj))
                ref_matches[k] = last = m

        def moved_by_fit(amb: AmbiguousMatch) -> Match | None:
            """The one candidate for the moved object that every placement reference can take."""
            placements = [(k, c) for k, c in enumerate(clauses) if c.np is not None and not c.np.part_of_previous and c.kind in PLACEMENT_RELATIONS]
            if not (self.options.resolve_by_fit and amb.name_match and placements):
                return None
            viable: list[tuple[str, list[str]]] = []
            for cand in amb.candidates:
                obj = scene.object(cand)
                try:
                    resolve_refs((cand,), obj)
                except GroundingError:
                    continue
                refs = [ref_matches[k].object_id for k, _ in placements]
                if all(HoldTest(obj, c.kind)(scene.object(r)) for (_, c), r in zip(placements, refs)):
                    viable.append((cand, refs))
            if len(viable) != 1:
                return None
            cand, refs = viable[0]
            note = (
                f"{moved_np.text!r} matches {', '.join(amb.candidates)} equally well by name; only {cand} "
                f"fits {', '.join(dict.fromkeys(refs))} (the others are not taken by any reference named)"
            )
            return Match(object_id=cand, scores={k: round(v, 4) for k, v in amb.scores.items()}, notes=[note])

        if moved_id is not None:
            moved = Match(object_id=moved_id, scores={})
            resolve_refs((moved_id,), scene.object(moved_id))
        elif moved_np.generic:  # "the one on the left": references first, then the rest
            resolve_refs(())
            ref_ids = [m.object_id for m in ref_matches.values()]
            moved = self.matcher.resolve(moved_np, scene, exclude=ref_ids, role="object")
        else:
            try:
                moved = self.matcher.resolve(moved_np, scene, role="object")
            except AmbiguousMatch as amb:
                found = moved_by_fit(amb)
                if found is None:
                    raise
                moved = found
            resolve_refs((moved.object_id,), scene.object(moved.object_id))
        match_scores[moved_np.text] = moved.scores
        notes.extend(moved.notes)

        relations: list[Relation] = []
        references: list[str] = []
        frame = self._frame(parsed.frame)
        for k, c in enumerate(clauses):
            if c.kind == "upright":
                relations.append(Relation(kind="upright", subject=moved.object_id, weight=self.weights.get("upright", 1.0)))
                continue
            m = ref_matches[k]
            key = c.np.text if c.np.text not in match_scores else f"{c.np.text} ({c.phrase})"
            match_scores[key] = m.scores
            notes.extend(m.notes)
            ref = scene.object(m.object_id)
            if ref.id == moved.object_id:
                raise GroundingError(f"{moved_np.text!r} and {c.np.text!r} are the same object ({ref.id}); name a different reference")
            if c.kind in PLACEMENT_RELATIONS and support_note(ref) not in notes:  # shape or label: say which decided
                notes.append(support_note(ref))
            kind, note = fit_relation_to_reference(c.kind, c.phrase, ref)
            if note:
                notes.append(note)
            regions = list(c.regions) + list(c.np.regions)  # "the bowl's left side": a region of it
            if kind in ("inside", "on") and m.unused_positions:
                for pos, _ in m.unused_positions:
                    regions.append(_POSITION_TO_REGION[pos])
                    notes.append(f"{c.np.text!r}: only one {ref.label}, so {pos!r} is read as a region of it ({_POSITION_TO_REGION[pos]})")
            params = relation_params(kind, frame)
            part = c.np.part_of_previous.split()
            if kind == "aligned_with" and part and (part[0] in ("short", "narrow") or part[-1] == "width"):
                params["offset_deg"] = 90.0  # along the short side: across the principal axis
            if part and relations and relations[-1].kind == kind and relations[-1].reference == ref.id:
                relations.pop()  # "aligned with the box along its short side": one relation, refined
            relations.append(
                Relation(kind=kind, subject=moved.object_id, reference=ref.id, params=params, weight=self.weights.get(kind, 1.0))
            )
            for region in dict.fromkeys(regions):
                for side in REGION_SIDES[region]:
                    relations.append(
                        Relation(kind="near", subject=moved.object_id, reference=ref.id, params={"side": side, **frame}, weight=self.options.region_weight)
                    )
            if ref.id not in references:
                references.append(ref.id)
        return TaskSpec(
            instruction=instruction,
            object_id=moved.object_id,
            reference_ids=tuple(references),
            relations=tuple(relations),
            match_scores=match_scores,
            notes=tuple(notes),
        )
