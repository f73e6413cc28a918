"""One definition per relation: where a band or directional relation's energy is zero on a
candidate, its success test holds on the same final state, and nowhere else (the footprint
clearance of ``fgs_core.geometry.placement`` is the one measure both read)."""

import numpy as np
import pytest

from fgs_core.geometry.placement import candidate_geometry, object_geometry
from fgs_core.relations import EnergyContext, FinalState, relation_kinds, resolve_params
from fgs_core.testing import scenes
from fgs_core.types import Relation, Scene, SceneObject

# corners only: a box's footprint is then exactly its four corners in both measures
REF_PTS = np.array([[x, y, z] for x in (0.45, 0.55) for y in (-0.06, 0.06) for z in (0.0, 0.06)])
OBJ_PTS = np.array([[x, y, z] for x in (-0.02, 0.02) for y in (-0.015, 0.015) for z in (0.0, 0.04)]) + [0.3, 0.3, 0.0]


def _scene():
    objs = [SceneObject(i, i.split("_")[0], p, np.zeros_like(p), np.arange(len(p))) for i, p in (("cube_0", OBJ_PTS), ("box_0", REF_PTS))]
    return Scene(objs, None, scenes.WORKSPACE, table_height=0.0)


def _moves(n=400, seed=0):
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    yaw = rng.uniform(-np.pi, np.pi, n)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
    target = np.c_[rng.uniform(0.2, 0.8, n), rng.uniform(-0.3, 0.3, n)]
    centre = OBJ_PTS[:, :2].mean(axis=0)
    T[:, :2, 3] = target - np.einsum("kij,j->ki", T[:, :2, :2], centre)
    return T


@pytest.mark.parametrize("kind,params", [
    ("next_to", {}), ("near", {"min_gap": 0.02, "max_gap": 0.06}), ("away_from", {}),
    ("left_of", {}), ("right_of", {"max_gap": 0.05}), ("in_front_of", {}), ("behind", {"lateral_slack": 0.0}),
])
def test_zero_energy_exactly_where_the_success_test_holds(kind, params):
    scene = _scene()
    spec = relation_kinds()[kind]
    p = resolve_params(Relation(kind, "cube_0", "box_0", params))
    T = _moves()
    cand = candidate_geometry(object_geometry(scene.object("cube_0")), T)
    energy = spec.energy(cand, scene.object("box_0"), p, EnergyContext(scene))
    judged = np.array([spec.holds(FinalState(T[k], OBJ_PTS, np.eye(4), REF_PTS, None, {"footprint_tolerance": 0.0}), p) for k in range(len(T))])
    near_edge = (energy > 0) & (energy < 1e-6)  # numerically on the boundary: either answer is right
    assert judged.any() and (~judged).any(), "the sample should land on both sides"
    assert np.array_equal((energy == 0)[~near_edge], judged[~near_edge])
