"""fgs_core.geometry.occupancy: the occupancy map of the table, the room report, the failure's reasons,
and the pipeline's adaptive candidates (max_candidates), with real samplers and scorers."""

import math

import numpy as np
import pytest

from fgs_core.app.failures import describe_failure, reason_counts
from fgs_core.geometry.occupancy import minkowski_sum, occupancy_map, room_report
from fgs_core.geometry.placement import object_geometry
from fgs_core.geometry.polygons import polygon_area
from fgs_core.testing import scenes
from fgs_core.types import Score


def _square(c, h):
    return np.array([[c[0] - h, c[1] - h], [c[0] + h, c[1] - h], [c[0] + h, c[1] + h], [c[0] - h, c[1] + h]])


def test_minkowski_sum_of_two_squares_is_the_square_of_both_sizes():
    s = minkowski_sum(_square([0.5, 0.0], 0.03), _square([0.0, 0.0], 0.02))
    assert math.isclose(polygon_area(s), 0.10**2, rel_tol=1e-6)
    assert np.allclose(s.min(axis=0), [0.45, -0.05]) and np.allclose(s.max(axis=0), [0.55, 0.05])


def test_the_map_marks_objects_and_the_workspace_edge_and_leaves_free_room():
    scene = scenes.make_tabletop_scene()  # apple r 4 cm at (0.5, 0.15); bowl r 8 cm at (0.5, -0.12); cube at (0.38, 0)
    apple = object_geometry(scene.object("apple_0"), 0.0)
    occ = occupancy_map(scene, apple, scene.workspace.lower, scene.workspace.upper, [0.0, math.pi / 2], cell=0.01, clearance=0.01)
    ids = occ.obstacle_ids
    assert set(ids) == {"bowl_0", "cube_0"}  # the moved object is no obstacle

    def owner_at(x, y):
        i = int(np.argmin(np.hypot(*(occ.centers - [x, y]).T)))
        return occ.owner[:, i], occ.inside[:, i]

    own, inside = owner_at(0.5, -0.12)
    assert np.all(own == ids.index("bowl_0")) and np.all(inside)
    own, _ = owner_at(0.38 - 0.025 - 0.04 - 0.005, 0.0)  # 0.5 cm from the cube's side: within the clearance
    assert np.all(own == ids.index("cube_0"))
    own, inside = owner_at(0.7, 0.2)  # open table
    assert np.all(own == -1) and np.all(inside)
    _, inside = owner_at(0.83, 0.0)  # 2 cm from the workspace's edge: the apple would stick out
    assert not inside.any()
    free_share = occ.free.mean()
    assert 0.5 < free_share < 0.95


def test_the_room_report_splits_the_region_into_free_outside_and_taken():
    scene = scenes.make_packed_scene(pocket_deg=75.0)
    apple = object_geometry(scene.object("apple_0"), 0.0)
    occ = occupancy_map(scene, apple, [0.3, -0.2], [0.7, 0.2], [0.0], cell=0.01, clearance=0.01, first=["bowl_0"])
    r = np.hypot(*(occ.centers - [0.5, 0.0]).T)
    band = ((r >= 0.12) & (r <= 0.16))[None]
    rep = room_report(occ, band)
    assert math.isclose(rep["region_m2"], band.sum() * 1e-4)
    assert math.isclose(rep["free_m2"] + rep["occupied_m2"] + rep["outside_workspace_m2"], rep["region_m2"])
    assert 0 < rep["free_m2"] < 0.1 * rep["region_m2"]  # one small pocket
    assert rep["outside_workspace_m2"] == 0
    assert set(rep["occupied_by"]) - {"bowl_0"} and all(k.startswith("cube_") or k == "bowl_0" for k in rep["occupied_by"])


def test_reason_counts_sort_the_scorers_reasons():
    scores = [
        Score(1.0, {}, False, "outside the workspace by 2.0 cm; collision with cube_3 (~1.0 cm deep)"),
        Score(1.0, {}, False, "relation violated: E_next_to=0.071 > 0.05"),
        Score(1.0, {}, False, "collision with cube_3 (~0.4 cm deep)"),
        Score(1.0, {}, False, "Phi_physics=0.2 > 0.05"),
        Score(0.0, {}, True, ""),
    ]
    c = reason_counts(scores)
    assert c["candidates"] == 5 and c["infeasible"] == 4
    assert c["outside_workspace"] == 1 and c["collision"] == {"cube_3": 2} and c["relation"] == {"E_next_to": 1}
    assert c["other"] == {"Phi_physics=0.2 > 0.05": 1}
    msg = describe_failure(c)
    assert msg.startswith("no feasible candidate among 5: 1 outside the workspace") and "2 into cube_3" in msg
    assert "outside the relation's band (E_next_to too high)" in msg


@pytest.fixture(scope="module")
def scorer():
    pytest.importorskip("fcl")
    from fgs_scorers.composite import CompositeScorer

    return CompositeScorer()


def _components(sampler, scorer):
    from fgs_core.app.pipeline import Components

    return Components(env=None, detector=None, labeller=None, features=None, representation=None, grounder=None,
                      sampler=sampler, scorer=scorer, selector=None, planner=None)


def _first_round(c, scene, task, k, seed):
    rng = np.random.default_rng(seed)
    cands = c.sampler.sample(scene, task, k, rng)
    return cands, c.scorer.score(scene, task, cands), rng


def test_more_candidates_are_drawn_only_while_none_is_feasible(scorer):
    from fgs_core.app.pipeline import _more_until_feasible, _StageTimer
    from fgs_samplers.samplers import UniformSampler

    c = _components(UniformSampler(), scorer)
    timer = _StageTimer(None, {})
    task = scenes.next_to_task()
    # an open table: the first K have feasible ones, nothing more is drawn
    free_scene = scenes.make_tabletop_scene(distractor=False)
    cands, scores, rng = _first_round(c, free_scene, task, 8, 0)
    assert any(s.feasible for s in scores)
    out, out_scores, rec = _more_until_feasible({"max_candidates": 64}, c, free_scene, task, cands, scores, rng, timer)
    assert len(out) == 8 and rec["rounds"] == [{"drawn": 8, "feasible": rec["rounds"][0]["feasible"]}]
    # unset: one round as before, no record
    assert _more_until_feasible({}, c, free_scene, task, cands, scores, rng, timer)[2] is None
    # a packed table with a pocket: rounds double until some are feasible
    packed = scenes.make_packed_scene(pocket_deg=75.0)
    seed = next(s for s in range(50) if not any(x.feasible for x in _first_round(c, packed, task, 4, s)[1]))
    cands, scores, rng = _first_round(c, packed, task, 4, seed)
    out, out_scores, rec = _more_until_feasible({"max_candidates": 512}, c, packed, task, cands, scores, rng, timer)
    drawn = [r["drawn"] for r in rec["rounds"]]
    assert drawn == [4 * 2**max(i - 1, 0) for i in range(len(drawn))]  # 4, 4, 8, 16 ...: the total doubles
    assert len(drawn) >= 2 and rec["rounds"][-1]["feasible"] > 0 and all(r["feasible"] == 0 for r in rec["rounds"][:-1])
    assert len(out) == len(out_scores) == sum(drawn) <= 512
    # no room at all: up to max_candidates and no further
    closed = scenes.make_packed_scene(pocket_deg=None)
    cands, scores, rng = _first_round(c, closed, task, 16, 0)
    out, _, rec = _more_until_feasible({"max_candidates": 100}, c, closed, task, cands, scores, rng, timer)
    assert len(out) == 100 and [r["drawn"] for r in rec["rounds"]] == [16, 16, 32, 36]


def test_the_failure_names_the_reasons_and_the_room(scorer):
    from fgs_core.app.pipeline import _why_no_candidate
    from fgs_core.types import Forecast
    from fgs_samplers.samplers import UniformSampler

    scene, task = scenes.make_packed_scene(pocket_deg=None), scenes.next_to_task()
    c = _components(UniformSampler(), scorer)
    cands, scores, _ = _first_round(c, scene, task, 32, 0)
    assert not any(s.feasible for s in scores)
    error, record = _why_no_candidate(c, scene, task, Forecast.rank(cands, scores), None)
    assert error.startswith("no feasible candidate among 32: ")
    assert " into cube_" in error and "the region of 'next_to' covers" in error and "0 cm2 free" in error
    assert "no room" in error
    assert record["reasons"]["infeasible"] == 32 and sum(record["reasons"]["collision"].values()) >= 16
    assert record["room"]["free_m2"] == 0 and record["room"]["occupied_by"]


def test_max_candidates_below_num_candidates_is_refused():
    from omegaconf import OmegaConf

    from fgs_core.app.commands import validated
    from fgs_core.errors import FgsError

    with pytest.raises(FgsError, match="max_candidates=32 is below num_candidates=64"):
        validated(OmegaConf.create({"num_candidates": 64, "max_candidates": 32}))
    validated(OmegaConf.create({"num_candidates": 64, "max_candidates": None}))


def test_the_failure_suggests_only_what_the_run_did_not_use():
    counts = reason_counts([Score(1.0, {}, False, "collision with bowl_0 (~1.0 cm deep)")])
    room = {"region_m2": 0.001, "cell_m": 0.01, "yaws": 8, "clearance_m": 0.01, "free_m2": 0.001,
            "outside_workspace_m2": 0.0, "occupied_m2": 0.0, "occupied_by": {}}
    plain = describe_failure(counts, room, "inside", sampler="uniform")
    assert "try sampler=free_space or max_candidates=<more>" in plain
    assert "try max_candidates=<more>" in describe_failure(counts, room, "inside", sampler="free_space")
    both = describe_failure(counts, room, "inside", sampler="free_space", max_candidates=256)
    assert "try" not in both and "all failed as counted above" in both and "1 into bowl_0" in both


def test_the_failure_gives_the_footprints_when_room_exists_and_every_candidate_failed():
    # an apple whose 3D object took in a marker beside it is 11 cm wide: said in the line
    counts = reason_counts([Score(1.0, {}, False, "collision with bowl_0 (~1.0 cm deep)")])
    room = {"region_m2": 0.001, "cell_m": 0.01, "yaws": 8, "clearance_m": 0.01, "free_m2": 0.001,
            "outside_workspace_m2": 0.0, "occupied_m2": 0.0, "occupied_by": {}}
    sizes = {"support": ("bowl_0", 11.0, 10.5), "object": ("apple_0", 11.1, 8.0), "error": "ignored"}
    msg = describe_failure(counts, room, "inside", sampler="free_space", max_candidates=256, footprints=sizes)
    assert "(apple_0's footprint 11.1 x 8.0 cm, bowl_0's support 11.0 x 10.5 cm, a footprint wider than its object" in msg
