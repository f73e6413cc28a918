"""The energy E_k of one relation, from its registered kind (``fgs_core.relations``).

A kind's energy takes the moved object's geometry under K candidate transforms
(``fgs_core.geometry.placement.CandidateGeometry``), the reference object (``SceneObject`` or None), the
relation's parameters (defaults merged in) and an ``EnergyContext``, and returns a (K,) array
of violations: 0 when the relation holds, growing with how badly it is broken, in metres.
The first-party kinds' energies are ``fgs_relations.energies``; a plugin's kinds bring their
own. ``docs/relations.md`` gives every formula and parameter.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from fgs_core.errors import ConfigError
from fgs_core.geometry.placement import CandidateGeometry
from fgs_core.relations import (  # re-exported for the scorer's users
    EnergyContext,
    check_kinds,
    frame_axes,
    relation_direction,
    relation_kind,
    resolve_params,
    validate_relation,
)
from fgs_core.types import Relation

__all__ = [
    "EnergyContext",
    "resolve_params",
    "validate_relation",
    "frame_axes",
    "relation_direction",
    "relation_energy",
    "relation_preference",
    "check_kinds",
]


def _evaluate(what: str, fn, relation: Relation, cand: CandidateGeometry, ctx: EnergyContext,
              overrides: Mapping[str, Any] | None) -> np.ndarray:
    """One of a relation kind's per-candidate functions (``what``: "energy", "preference") on
    ``cand``, checked to be (K,), with NaN and infinity (a kind's function that failed on a
    degenerate candidate) as 1000 m."""
    params = resolve_params(relation, overrides)
    ref = ctx.scene.object(relation.reference) if relation.reference else None
    if relation_kind(relation.kind).needs_reference and ref is None:
        raise ConfigError(f"relation {relation.kind!r} on {relation.subject!r} needs a reference object")
    if len(cand) == 0:
        return np.zeros(0)
    e = np.asarray(fn(cand, ref, params, ctx), dtype=float)
    if e.shape != (len(cand),):
        raise ValueError(f"relation kind {relation.kind!r}: its {what} returned shape {e.shape}, expected ({len(cand)},)")
    return np.nan_to_num(e, nan=1e3, posinf=1e3)


def relation_energy(
    relation: Relation,
    cand: CandidateGeometry,
    ctx: EnergyContext,
    overrides: Mapping[str, Any] | None = None,
) -> np.ndarray:
    """E_k (K,) of one relation for the candidates ``cand`` (unweighted); NaN and infinity
    (a kind's energy that failed on a degenerate candidate) become 1000 m."""
    return _evaluate("energy", relation_kind(relation.kind).energy, relation, cand, ctx, overrides)


def relation_preference(
    relation: Relation,
    cand: CandidateGeometry,
    ctx: EnergyContext,
    overrides: Mapping[str, Any] | None = None,
) -> np.ndarray | None:
    """P_k (K,) of one relation, its kind's ``preference`` (unweighted, m); None for a kind
    without one. NaN and infinity become 1000 m, as for the energy."""
    spec = relation_kind(relation.kind)
    if spec.preference is None:
        return None
    return _evaluate("preference", spec.preference, relation, cand, ctx, overrides)
