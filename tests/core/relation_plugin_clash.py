"""A plugin module that registers a first-party kind's name again."""

import numpy as np

from fgs_core.hookspecs import hookimpl
from fgs_core.relations import RelationKind


@hookimpl
def fgs_relations():
    return [RelationKind("inside", "a second inside", lambda cand, ref, p, ctx: np.zeros(len(cand)))]
