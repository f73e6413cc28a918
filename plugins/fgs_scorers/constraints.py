"""``scorer=constraints``: the task-consistency energy E = sum_k w_k E_k over the task's
relations (their registered kinds' energies, ``fgs_scorers.energies``)."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ConfigError
from fgs_core.relations import relation_kind
from fgs_core.types import Candidate, Scene, TaskSpec
from fgs_scorers.base import BatchScorer
from fgs_scorers.common import TermTable, moved_geometry, primary_relation
from fgs_scorers.config import ConstraintsScorerConfig
from fgs_scorers.energies import EnergyContext, check_kinds, relation_energy, relation_preference, validate_relation

__all__ = ["ConstraintsScorer"]


class ConstraintsScorer(BatchScorer):
    """E = sum_k w_k * kind_weight[kind] * (E_k + P_k), one term ``E_<kind>`` per relation
    (unweighted, metres; a second relation of the same kind is ``E_<kind>_2``), ``P_<kind>``
    for a kind with a ``preference`` (``prefer``: the part of an accepted band a person means;
    it ranks, the rejection looks at ``E_<kind>`` only) and ``E`` the weighted sum.

    ``weights``: kind -> multiplier of the relation's own weight (default 1).
    ``params``: kind -> default parameters for that kind (below a relation's own params).
    ``reject_above``: candidates whose placement relation (``common.primary_relation``: the
    first of a kind with a support, such as inside/on, else the first with a reference) has E_k above this (m) are infeasible,
    as the paper discards candidates inconsistent with the target relation (None: never);
    ``reject_secondary_above``: the same for every other relation (None: they only rank).
    ``base_yaw``: the robot base's yaw in the world (rad), for ``frame="robot"``.
    """

    name = "constraints"

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_scorers.config.ConstraintsScorerConfig``, declared there once."""
        o = self.options = component_options(ConstraintsScorerConfig, options, "scorer=constraints")
        self.weights = {str(k): float(v) for k, v in dict(o.weights or {}).items()}
        self.params = {str(k): dict(v or {}) for k, v in dict(o.params or {}).items()}
        check_kinds(list(self.weights) + list(self.params))
        for kind, p in self.params.items():
            known = relation_kind(kind).params
            bad = [k for k in p if k not in known]
            if bad:
                raise ConfigError(f"scorer.params.{kind}: unknown parameter(s) {bad}; valid: {', '.join(known)}")

    def term_names(self, task: TaskSpec) -> list[str]:
        seen: dict[str, int] = {}
        names = []
        for r in task.relations:
            seen[r.kind] = seen.get(r.kind, 0) + 1
            names.append(f"E_{r.kind}" if seen[r.kind] == 1 else f"E_{r.kind}_{seen[r.kind]}")
        return names

    def validate(self, scene: Scene, task: TaskSpec) -> None:
        """Raise ConfigError when a relation of the task cannot be scored."""
        for r in task.relations:
            validate_relation(r, scene)

    def score_table(self, scene: Scene, task: TaskSpec, candidates: Sequence[Candidate]) -> TermTable:
        k = len(candidates)
        self.validate(scene, task)
        geom = moved_geometry(scene, task, candidates)
        ctx = EnergyContext(scene=scene, base_yaw=self.options.base_yaw)
        terms: dict[str, np.ndarray] = {}
        total = np.zeros(k)
        for name, r in zip(self.term_names(task), task.relations):
            e = relation_energy(r, geom, ctx, self.params.get(r.kind))
            terms[name] = e
            pref = relation_preference(r, geom, ctx, self.params.get(r.kind))
            if pref is not None:
                terms["P" + name[1:]] = pref
                e = e + pref
            total = total + float(r.weight) * self.weights.get(r.kind, 1.0) * e
        terms["E"] = total
        table = TermTable.of(total, terms)
        primary = primary_relation(task)
        for name, r in zip(self.term_names(task), task.relations):
            thr = self.options.reject_above if r is primary else self.options.reject_secondary_above
            e = terms[name]
            table.reject_above(e, thr, lambda i, e=e, name=name, thr=thr: f"relation violated: {name}={e[i]:.3f} > {thr:g}")
        return table
