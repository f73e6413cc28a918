"""Helpers shared by the scorers: the moved object's batched geometry, the support a
candidate is meant to rest on, and building ``Score`` lists."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from fgs_core.errors import ConfigError
from fgs_core.geometry.placement import CandidateGeometry, candidate_geometry, object_geometry, reference_surface, stack_transforms
from fgs_core.geometry.table_extent import table_surface
from fgs_core.relations import primary_relation, relation_kind  # primary_relation re-exported
from fgs_core.types import Candidate, Scene, Score, SupportSurface, TaskSpec

__all__ = ["primary_relation", "moved_geometry", "target_support", "make_scores", "TermTable"]

_LAST: list = [None, None]  # (key, CandidateGeometry) of the last call: sub-scorers share it


def moved_geometry(scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> CandidateGeometry:
    """The moved object's geometry under every candidate's transform (the last result is
    reused when the same scene, object and transforms come again, as they do for the
    sub-scorers of a composite)."""
    for c in candidates:
        if c.object_id != task.object_id:
            raise ConfigError(f"candidate moves {c.object_id!r} but the task moves {task.object_id!r}")
    obj = scene.object(task.object_id)
    T = stack_transforms(candidates)
    key = (scene.table_height, T.shape, hash(T.tobytes()))
    last = _LAST[0]
    if last is not None and last[0] is scene and last[1] is obj and last[2] == key and np.array_equal(_LAST[1].T, T):
        return _LAST[1]
    g = candidate_geometry(object_geometry(obj, scene.table_height), T)
    _LAST[0], _LAST[1] = (scene, obj, key), g  # strong references: ids cannot be reused
    return g


def target_support(scene: Scene, task: TaskSpec) -> tuple[SupportSurface, str | None]:
    """The surface the moved object is meant to rest on, and the id of the object offering it
    (None for the table): the reference's container or flat surface for a kind with a support (``inside``/``on``), the
    table otherwise: its outline measured from the scene (``fgs_core.geometry.table_extent``), the
    workspace's x,y rectangle where it cannot be measured."""
    rel = primary_relation(task)
    support = None if rel is None else relation_kind(rel.kind).support
    if support is not None:
        return reference_surface(scene.object(rel.reference), support), rel.reference
    return table_surface(scene), None


@dataclass
class TermTable:
    """Per-candidate terms as arrays: ``terms[name]`` is (K,); ``total`` (K,); ``feasible`` (K,)
    and ``reasons`` a list of K strings."""

    total: np.ndarray
    terms: dict[str, np.ndarray]
    feasible: np.ndarray
    reasons: list[str]

    @classmethod
    def empty(cls, k: int) -> "TermTable":
        return cls(np.zeros(k), {}, np.ones(k, dtype=bool), [""] * k)

    @classmethod
    def of(cls, total: np.ndarray, terms: Mapping[str, np.ndarray]) -> "TermTable":
        """Every candidate feasible, no reasons yet: ``total`` (K,) and ``terms`` of (K,) arrays."""
        k = len(total)
        return cls(total, dict(terms), np.ones(k, dtype=bool), [""] * k)

    def reject_above(self, values: np.ndarray, threshold: float | None, reason_of) -> None:
        """``reject`` the candidates whose ``values`` exceed ``threshold``; ``None`` rejects none."""
        if threshold is not None:
            self.reject(values > threshold, reason_of)

    def reject(self, mask: np.ndarray, reason_of) -> None:
        """Mark candidates in ``mask`` infeasible, adding ``reason_of(i)`` to their reason."""
        for i in np.flatnonzero(mask):
            self.feasible[i] = False
            r = reason_of(int(i))
            self.reasons[i] = f"{self.reasons[i]}; {r}" if self.reasons[i] else r

    def scores(self) -> list[Score]:
        names = list(self.terms)
        # whole columns to Python floats at once (the same values as float() of each element)
        cols = [np.asarray(self.terms[n], dtype=float).reshape(-1).tolist() for n in names]
        totals = np.asarray(self.total, dtype=float).reshape(-1).tolist()
        feasible = np.asarray(self.feasible, dtype=bool).reshape(-1).tolist()
        return [
            Score(total=totals[i], terms=dict(zip(names, row)), feasible=feasible[i], reason=self.reasons[i])
            for i, row in enumerate(zip(*cols) if cols else ((),) * len(totals))
        ]


def make_scores(total: np.ndarray, terms: Mapping[str, np.ndarray], reject_mask=None, reason_of=None) -> list[Score]:
    """``Score``s from arrays, rejecting where ``reject_mask`` with ``reason_of(i)``."""
    t = TermTable.of(np.asarray(total, dtype=float), {k: np.asarray(v, dtype=float) for k, v in terms.items()})
    if reject_mask is not None:
        t.reject(np.asarray(reject_mask, dtype=bool), reason_of)
    return t.scores()
