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
    "check_kinds",
]


def relation_energy(
    relation: Relation,
    cand: CandidateGeometry,
    ctx: EnergyContext,
    overrides: Mapping[str, Any] | None = None,
) -> np.ndarray:
    """E_k (K,) of one relation for the candidates ``cand`` (unweighted); NaN and infinity
    (a kind's energy that failed on a degenerate candidate) become 1000 m."""
    spec = relation_kind(relation.kind)
    params = resolve_params(relation, overrides)
    ref = ctx.scene.object(relation.reference) if relation.reference else None
    if spec.needs_reference and ref is None:
        raise ConfigError(f"relation {relation.kind!r} on {relation.subject!r} needs a reference object")
    if len(cand) == 0:
        return np.zeros(0)
    e = np.asarray(spec.energy(cand, ref, params, ctx), dtype=float)
    if e.shape != (len(cand),):
        raise ValueError(f"relation kind {relation.kind!r}: its energy returned shape {e.shape}, expected ({len(cand)},)")
    return np.nan_to_num(e, nan=1e3, posinf=1e3)
