"""``grounder=llm`` with several goals: the reply schema of a plan and its check.

A plan reply is ``{"goals": [<a single-goal reply>, ...], "error": null}``, each goal exactly the
object ``task_schema()`` describes (``fgs_grounders.llm``); a reply of one goal in the old form
(no ``goals`` key) stays valid and is a plan of one goal. ``LLMGrounder.ground_plan`` asks for a
plan only when the instruction reads as several goals to the rule grounder's splitter
(``fgs_grounders.plan.split_goals``); otherwise it is ``ground``, the same request as before.
"""

from __future__ import annotations

import json
from typing import Any

from fgs_core.errors import GroundingError
from fgs_core.taskplan import TaskPlan, check_plan
from fgs_core.types import Scene, TaskSpec
from fgs_grounders.llm import InvalidReply, extract_json, system_prompt, task_schema, validate_reply
from fgs_grounders.matching import describe_scene

__all__ = ["plan_schema", "validate_plan_reply", "plan_prompt", "ground_plan_llm"]


def plan_schema() -> dict[str, Any]:
    """The JSON schema of a plan reply: ``goals``, each a single-goal reply, and ``error``."""
    return {
        "type": "object",
        "additionalProperties": False,
        "required": ["goals", "error"],
        "properties": {
            "goals": {"type": "array", "items": task_schema(), "description": "one goal per object to move, in the instruction's order"},
            "error": {"type": ["string", "null"], "description": "why the instruction cannot be grounded, else null"},
        },
    }


def plan_prompt() -> str:
    return system_prompt() + (
        "\nThis instruction may move SEVERAL objects. Reply instead with {\"goals\": [<one object as above, per object to move>], "
        "\"error\": null}, in the order the instruction gives; for a plural (\"all the fruit\") one goal per object it covers; "
        "a goal on top of an object another goal moves uses that object's id as its reference."
    )


def validate_plan_reply(data: Any, scene: Scene, instruction: str, default_frame: str = "robot") -> list[TaskSpec]:
    """The goals of a parsed reply, each checked by ``validate_reply``; a single-goal reply (no
    ``goals`` key) is one goal. Raises ``InvalidReply`` naming the goal, ``GroundingError`` when
    the model says it cannot ground the instruction."""
    if not isinstance(data, dict):
        raise InvalidReply(f"the reply must be a JSON object, got {type(data).__name__}")
    if "goals" not in data:
        replies = [data]
    else:
        unknown = set(data) - {"goals", "error"}
        if unknown:
            raise InvalidReply(f"unknown keys {sorted(unknown)}; allowed: ['error', 'goals']")
        if data.get("error") not in (None, ""):
            raise GroundingError(f"the language model could not ground {instruction!r}: {data['error']}; the scene has: {describe_scene(scene)}")
        replies = data["goals"]
        if not isinstance(replies, list) or not replies:
            raise InvalidReply("'goals' must be a non-empty list of goals")
    goals: list[TaskSpec] = []
    for k, r in enumerate(replies):
        try:
            obj, relations, match_scores, notes = validate_reply(r, scene, instruction, default_frame)
        except InvalidReply as e:
            raise InvalidReply(f"goals[{k}]: {e}") from None
        refs = tuple(dict.fromkeys(x.reference for x in relations if x.reference is not None))
        goals.append(TaskSpec(instruction=instruction, object_id=obj, reference_ids=refs, relations=tuple(relations),
                              match_scores=match_scores, notes=tuple(notes)))
    return goals


def ground_plan_llm(grounder: Any, instruction: str, scene: Scene) -> TaskPlan:
    """``LLMGrounder.ground_plan`` (module doc)."""
    from fgs_grounders.plan import _is_plural, split_goals

    try:
        segments = split_goals(str(instruction or ""))
        single = len(segments) == 1 and not segments[0].dependent and not _is_plural(segments[0], scene)
    except Exception:
        single = True
    if single:
        return TaskPlan(instruction, (grounder.ground(instruction, scene),), ("",))
    user = json.dumps({"instruction": instruction, "objects": grounder.scene_payload(scene)})
    messages = [{"role": "system", "content": plan_prompt()}, {"role": "user", "content": user}]
    for attempt in range(grounder.retries + 1):
        reply = grounder._complete(messages)
        try:
            goals = validate_plan_reply(extract_json(reply), scene, instruction, grounder.default_frame)
        except InvalidReply as e:
            if attempt >= grounder.retries:
                raise GroundingError(f"the language model's plan for {instruction!r} is invalid after {attempt + 1} tries: {e}", reply=reply) from None
            messages = messages + [{"role": "assistant", "content": reply},
                                   {"role": "user", "content": f"That reply is invalid: {e}. Reply again with only the JSON object described."}]
            continue
        return check_plan(TaskPlan(instruction, tuple(goals), ("",) + ("and",) * (len(goals) - 1)))
    raise AssertionError("unreachable")  # pragma: no cover
