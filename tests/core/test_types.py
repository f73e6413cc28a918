import json

import numpy as np
import pytest

from fgs_core.types import Bounds, Candidate, EpisodeResult, Forecast, Plan, Relation, Score, to_jsonable


def test_relation_kind_must_be_a_kind_name():
    with pytest.raises(ValueError, match="not a kind name"):
        Relation(kind="Left Of", subject="a")
    Relation(kind="levitating", subject="a")  # any name: the registry decides where it is used


def test_plan_status_is_checked():
    with pytest.raises(ValueError, match="valid"):
        Plan(status="maybe")


def test_forecast_ranks_feasible_first_then_by_total():
    cands = [Candidate("a", np.eye(4)) for _ in range(4)]
    scores = [Score(2.0), Score(0.1, feasible=False, reason="collision"), Score(1.0), Score(3.0)]
    fc = Forecast.rank(cands, scores)
    assert fc.ranking == (2, 0, 3, 1)
    assert fc.feasible_ranking == (2, 0, 3)
    with pytest.raises(ValueError):
        Forecast.rank(cands, scores[:2])


def test_bounds_contains():
    b = Bounds(np.zeros(3), np.ones(3))
    assert b.contains(np.array([[0.5, 0.5, 0.5], [2, 0, 0]])).tolist() == [True, False]


def test_episode_json_has_the_design_keys():
    rec = EpisodeResult(task="t", seed=3, instruction="x").to_json()
    for key in ["task", "seed", "instruction", "task_spec", "candidates", "selected", "selector", "plan", "success",
                "forecast_error_cm", "target_error_cm", "failure_reason", "timings_s", "plugins"]:
        assert key in rec
    json.dumps(rec)
    assert rec["plan"]["status"] == "not_planned"


def test_to_jsonable_handles_numpy_and_non_finite():
    out = to_jsonable({"a": np.arange(3), "b": np.float32(np.inf), "c": (np.int64(2),)})
    assert out == {"a": [0, 1, 2], "b": None, "c": [2]}


def test_with_supports_replaces_one_objects_surfaces_and_nothing_else():
    import numpy as np

    from fgs_core.testing.scenes import WORKSPACE, _obj, box_points
    from fgs_core.types import Scene, SupportSurface

    a = _obj("coaster_0", "coaster", box_points([0.5, 0, 0.005], [0.1, 0.1, 0.01]), [1, 0, 0], 0)
    b = _obj("can_0", "can", box_points([0.3, 0, 0.03], [0.05, 0.05, 0.06]), [0, 0, 1], 600)
    scene = Scene([a, b], None, WORKSPACE, 0.0)
    top = SupportSurface(polygon=np.array([[0.45, -0.05], [0.55, -0.05], [0.55, 0.05], [0.45, 0.05]]), height=0.01)
    new = scene.with_supports("coaster_0", [top], "geometry")
    assert new.object("coaster_0").supports == (top,) and new.object("coaster_0").support_evidence == "geometry"
    assert new.object("coaster_0").points is a.points and new.object("can_0") is b
    assert scene.object("coaster_0").supports == () and type(new) is Scene
    with pytest.raises(KeyError, match="no object 'bowl_0'"):
        scene.with_supports("bowl_0", [top], "geometry")
