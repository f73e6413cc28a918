import csv

import numpy as np
import pytest

from fgs_core.app.trajectory import flatten_plan, read_trajectory, retrace_index, write_trajectory
from fgs_core.types import JointTrajectory, Plan, PlanSegment

NAMES = ("j1", "j2")


def _seg(name, q0, q1, gripper="open"):
    t = np.linspace(0, 1, 5)
    p = np.outer(1 - t, q0) + np.outer(t, q1)
    return PlanSegment(name, JointTrajectory(NAMES, t, p), gripper)


def test_segments_join_on_one_clock(tmp_path):
    plan = Plan(status="ok", segments=(_seg("a", [0, 0], [1, 1]), _seg("b", [1, 1], [1, 2], "closed")))
    flat = flatten_plan(plan)
    assert np.all(np.diff(flat["times"]) > 0)  # the shared endpoint is not duplicated
    assert flat["times"][-1] == pytest.approx(2.0)
    assert flat["gripper"][-1] == "closed"
    paths = write_trajectory(plan, str(tmp_path / "traj"))
    back = read_trajectory(paths["trajectory_json"])
    assert back["joint_names"] == list(NAMES)
    assert np.allclose(back["positions"], flat["positions"])
    assert np.allclose(back["velocities"][2], [1, 1])  # finite differences of a 1 rad/s ramp
    rows = list(csv.reader(open(paths["trajectory_csv"])))
    assert rows[0][:5] == ["time", "segment", "gripper", "j1", "j2"] and len(rows) == len(flat["times"]) + 1


def test_a_plan_without_segments_cannot_be_exported():
    with pytest.raises(ValueError, match="no segments"):
        flatten_plan(Plan(status="no_ik"))


def test_retrace_index_turns_back_along_an_out_and_back_path():
    out = np.column_stack([np.linspace(0, 1, 11), np.linspace(0, -2, 11)])
    q = np.vstack([out, out[::-1][1:]])  # 21 samples, deepest at 10
    assert retrace_index(q, 3) == 17 and np.allclose(q[17], q[3])
    assert retrace_index(q, 0) == 20  # contact at once: straight back to the end, which is the start
    assert retrace_index(q, 12) == 12  # already on the way back
    with pytest.raises(ValueError, match="sample 30"):
        retrace_index(q, 30)


def test_guarded_segments_are_named_in_the_export(tmp_path):
    probe = PlanSegment("probe", _seg("p", [1, 1], [1, 1]).trajectory, "closed", until_contact=True)
    plan = Plan(status="ok", segments=(_seg("a", [0, 0], [1, 1]), probe))
    assert plan.to_json()["segments"][1]["until_contact"] is True
    back = read_trajectory(write_trajectory(plan, str(tmp_path / "traj"))["trajectory_json"])
    assert back["until_contact_segments"] == ["probe"]


@pytest.mark.parametrize("content, field", [
    ([1], "not a trajectory"),
    ({"joint_names": 3, "times": [0.0], "positions": [[0.0]], "velocities": [[0.0]]}, "'joint_names'"),
    ({"joint_names": ["a"], "times": [0.0, "x"], "positions": [[0.0]], "velocities": [[0.0]]}, "'times'"),
    ({"joint_names": ["a"], "times": [0.0, 1.0], "positions": [[0.0]], "velocities": [[0.0], [0.0]]}, "'positions' is not 2 rows of 1 numbers"),
    ({"joint_names": ["a", "b"], "times": [0.0], "positions": [[0.0]], "velocities": [[0.0]]}, "'positions' is not 1 rows of 2 numbers"),
    ({"joint_names": ["a"], "times": [0.0], "positions": [[0.0]], "velocities": [[0.0]], "gripper": 5}, "'gripper'"),
])
def test_a_file_that_is_no_trajectory_is_a_value_error_naming_the_field(tmp_path, content, field):
    import json

    path = tmp_path / "trajectory.json"
    path.write_text(json.dumps(content))
    with pytest.raises(ValueError, match=field.replace("[", r"\[")):
        read_trajectory(str(path))
