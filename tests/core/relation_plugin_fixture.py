"""A plugin module for the relation registry's tests: one kind, and one that clashes."""

import numpy as np

from fgs_core.hookspecs import hookimpl
from fgs_core.relations import Param, RelationKind


def _far_energy(cand, ref, params, ctx):
    return np.maximum(params["distance"] - np.linalg.norm(cand.centroid[:, :2], axis=1), 0.0)


@hookimpl
def fgs_relations():
    return [RelationKind("far_from_base", "at least `distance` from the robot base", _far_energy, needs_reference=False,
                         params={"distance": Param(0.5, "m", "smallest distance from the base")})]
