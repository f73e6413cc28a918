import json

import pytest

from fgs_core.app.bench import append_result, read_results, runs_of_successes, summarize


def test_runs_of_successes():
    assert runs_of_successes([True, True, False, True, False, False, True, True, True]) == [2, 1, 3]
    assert runs_of_successes([False, False]) == []


def test_summary_matches_the_paper_definitions():
    recs = [
        {"seed": s, "success": ok, "forecast_error_cm": e, "target_error_cm": 1.0, "timings_s": {"total": 2.0 + s}, "failure_reason": None if ok else "outside_target"}
        for s, (ok, e) in enumerate([(True, 1.0), (True, 3.0), (False, None), (True, 2.0)])
    ]
    s = summarize(recs[::-1], "apple_to_bowl", "auto")  # order of records does not matter
    assert (s["trials"], s["successes"], s["max_consecutive"]) == (4, 3, 2)
    assert s["mean_consecutive"] == pytest.approx(1.5)
    assert s["position_error_cm_mean"] == pytest.approx(2.0)
    assert s["position_error_cm_std"] == pytest.approx((2 / 3) ** 0.5)
    assert s["timings_s_median"]["total"] == pytest.approx(3.5)
    assert s["failure_reasons"] == {"outside_target": 1}


def test_position_error_leaves_out_objects_never_picked():
    placed = {"seed": 0, "success": False, "forecast_error_cm": 4.0, "failure_reason": "outside_target"}
    missed = {"seed": 1, "success": False, "forecast_error_cm": 30.0, "failure_reason": "grasp_failed"}  # still where it stood
    s = summarize([placed, missed], "apple_to_bowl", "auto")
    assert s["position_error_cm_mean"] == pytest.approx(4.0)


def test_a_torn_last_line_is_ignored_and_repaired(tmp_path):
    path = str(tmp_path / "results.jsonl")
    append_result(path, {"seed": 0})
    with open(path, "a") as f:
        f.write('{"seed": 1, "succ')  # killed mid-write
    assert [r["seed"] for r in read_results(path)] == [0]
    append_result(path, {"seed": 1})
    assert [r["seed"] for r in read_results(path)] == [0, 1]
    assert all(json.loads(l) for l in open(path) if l.strip().endswith("}"))
