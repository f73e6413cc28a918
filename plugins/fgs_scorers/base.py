"""The batched scorer base: subclasses compute a ``TermTable`` (arrays over candidates);
``score`` turns it into ``Score`` objects. The composite scorer reads the tables directly."""

from __future__ import annotations

from typing import Sequence

from fgs_core.types import Candidate, Scene, Score, TaskSpec
from fgs_scorers.common import TermTable

__all__ = ["BatchScorer"]


class BatchScorer:
    """A scorer whose work is vectorised over candidates. ``name`` is the term family it
    reports (``E`` or ``Phi_<name>``); ``total`` is in metres (or metre-equivalents)."""

    name: str = "batch"

    def score_table(self, scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> TermTable:
        raise NotImplementedError

    def score(self, scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> list[Score]:
        """One ``Score`` per candidate, in order (lower is better)."""
        if len(candidates) == 0:
            return []
        return self.score_table(scene, task, list(candidates)).scores()
