"""A grounded instruction with several goals: ``TaskPlan``, an ordered tuple of single-object
goals, each a ``TaskSpec`` as one pick and place has always been.

A grounder that can read several goals implements ``PlansGoals.ground_plan(instruction,
scene) -> TaskPlan``; a plan of one goal is run exactly as a ``TaskSpec`` always was
(``fgs_core.app.pipeline``), a plan of several by ``fgs_core.app.sequence``. ``check_plan`` refuses, in
one line each, what no order of moves can satisfy: two goals for one object that disagree
("in the bowl and on the tray"), and goals that wait on one another in a cycle ("the cup on the
box, then the box on the cup").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence, runtime_checkable

from fgs_core.errors import GroundingError
from fgs_core.types import Scene, TaskSpec, to_jsonable

__all__ = ["TaskPlan", "PlansGoals", "check_plan", "dependencies", "placement_target"]


@dataclass(frozen=True)
class TaskPlan:
    """Ordered single-object goals of one instruction.

    ``goals[k]`` is a ``TaskSpec`` (one moved object, its references and relations);
    ``stated`` the order the instruction gave them in (indices of ``goals``: the sentence's
    order, which the sequence stage may change, ``fgs_core.app.sequence.order_goals``);
    ``connectors[k]`` the word that joined goal k to the one before ("", "and", "then");
    ``notes`` what the grounder said about the plan as a whole (the members a plural covered).
    """

    instruction: str
    goals: tuple[TaskSpec, ...]
    connectors: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def single(self) -> bool:
        return len(self.goals) == 1

    @property
    def moved_ids(self) -> tuple[str, ...]:
        return tuple(g.object_id for g in self.goals)

    def to_json(self) -> dict:
        return {
            "instruction": self.instruction,
            "goals": [g.to_json() for g in self.goals],
            "connectors": list(self.connectors),
            "notes": list(self.notes),
        }


@runtime_checkable
class PlansGoals(Protocol):
    """A grounder that reads instructions with several goals into a ``TaskPlan``; for an
    instruction with one goal its plan holds exactly the ``TaskSpec`` that ``ground`` gives."""

    def ground_plan(self, instruction: str, scene: Scene) -> TaskPlan: ...


def placement_target(goal: TaskSpec) -> tuple[str, str | None]:
    """(relation kind, reference id) of a goal's placement relation: the first ``inside``/``on``
    with a reference, else the first relation with a reference, else its first."""
    rels = list(goal.relations)
    for r in rels:
        if r.kind in ("inside", "on") and r.reference is not None:
            return r.kind, r.reference
    for r in rels:
        if r.reference is not None:
            return r.kind, r.reference
    return (rels[0].kind, None) if rels else ("", None)


def dependencies(goals: Sequence[TaskSpec]) -> list[tuple[int, int]]:
    """(i, j) for every goal j whose placement reference is the object goal i moves: the
    reference reaches its place first (a stack is built bottom up, a bowl is carried before the
    apple goes in it)."""
    moved = {g.object_id: i for i, g in enumerate(goals)}
    out: list[tuple[int, int]] = []
    for j, g in enumerate(goals):
        for r in g.relations:
            i = moved.get(r.reference) if r.reference is not None else None
            if i is not None and i != j and (i, j) not in out:
                out.append((i, j))
    return out


def _cycle(n: int, edges: Sequence[tuple[int, int]]) -> list[int] | None:
    """One cycle of the directed graph (as a list of nodes), or None."""
    succ: dict[int, list[int]] = {k: [] for k in range(n)}
    for a, b in edges:
        succ[a].append(b)
    state = [0] * n  # 0 new, 1 on the path, 2 done
    path: list[int] = []

    def visit(u: int) -> list[int] | None:
        state[u] = 1
        path.append(u)
        for v in succ[u]:
            if state[v] == 1:
                return path[path.index(v):] + [v]
            if state[v] == 0:
                found = visit(v)
                if found:
                    return found
        state[u] = 2
        path.pop()
        return None

    for k in range(n):
        if state[k] == 0:
            found = visit(k)
            if found:
                return found
    return None


def _goal_text(g: TaskSpec) -> str:
    kind, ref = placement_target(g)
    return f"{g.object_id} {kind.replace('_', ' ')} {ref}" if ref else f"{g.object_id} {kind}"


def check_plan(plan: TaskPlan) -> TaskPlan:
    """The plan with repeated goals dropped (a note says so), or ``GroundingError`` in one line
    for contradictory goals of one object or a cycle of goals waiting on one another."""
    kept: list[TaskSpec] = []
    connectors: list[str] = []
    notes = list(plan.notes)
    conns = list(plan.connectors) + [""] * (len(plan.goals) - len(plan.connectors))
    for g, conn in zip(plan.goals, conns):
        same = [k for k in kept if k.object_id == g.object_id]
        if same:
            a, b = placement_target(same[0]), placement_target(g)
            if a == b:
                notes.append(f"{g.object_id} {a[0]} {a[1]} is asked twice; done once")
                continue
            raise GroundingError(
                f"the instruction {plan.instruction!r} asks for contradictory goals for {g.object_id}: "
                f"{_goal_text(same[0])} and {_goal_text(g)}; one object ends in one place, give one goal for it"
            )
        kept.append(g)
        connectors.append(conn)
    cyc = _cycle(len(kept), dependencies(kept))
    if cyc is not None:
        chain = " -> ".join(kept[k].object_id for k in cyc)
        raise GroundingError(
            f"the goals of {plan.instruction!r} wait on one another in a cycle ({chain}: each must be in place "
            "before the next is put on or in it); no order can meet them, drop one"
        )
    return TaskPlan(plan.instruction, tuple(kept), tuple(connectors), tuple(notes))


def plan_record(plan: TaskPlan) -> dict:
    return to_jsonable(plan.to_json())
