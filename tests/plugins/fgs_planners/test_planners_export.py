"""Trajectory export of a real plan: JSON and CSV round trip, fixed-rate resampling."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from fgs_core.types import Plan
from fgs_planners.export import flatten_plan, read_trajectory, resample, write_trajectory


@pytest.fixture(scope="module")
def ok_plan(placo_planner):
    from fgs_core.testing import scenes

    scene = scenes.make_tabletop_scene()
    task = scenes.apple_in_bowl_task(scene)
    plan = placo_planner.plan(scene, task, scenes.over_reference(scene, task), None)
    assert plan.ok
    return plan


def test_json_and_csv_round_trip(ok_plan, tmp_path, ur5e):
    paths = write_trajectory(ok_plan, str(tmp_path / "traj.json"), str(tmp_path / "traj.csv"))
    back = read_trajectory(paths["trajectory_json"])
    flat = flatten_plan(ok_plan)
    assert back["joint_names"] == list(ur5e.arm_joints)
    assert np.allclose(back["times"], flat["times"]) and np.all(np.diff(back["times"]) > 0)
    assert np.allclose(back["positions"], flat["positions"])
    assert np.allclose(back["velocities"], flat["velocities"])
    assert back["times"][-1] == pytest.approx(sum(s.trajectory.duration for s in ok_plan.segments))
    # the gripper closes for the grasp and opens for the release, in that order
    g = back["gripper"]
    first_closed = g.index("closed")
    assert back["segments"][first_closed] == "grasp"
    assert "open" in g[first_closed:] and back["segments"][g.index("open", first_closed)] == "release"
    rows = list(csv.reader(open(paths["trajectory_csv"])))
    assert rows[0][:3] == ["time", "segment", "gripper"] and rows[0][3:9] == list(ur5e.arm_joints)
    assert len(rows) - 1 == len(back["times"])
    assert np.allclose(np.array(rows[1:], dtype=object)[:, 3:9].astype(float), back["positions"], atol=1e-5)


def test_resample_fixed_rate_keeps_the_path(ok_plan, ur5e):
    fast = resample(ok_plan, 125.0)
    for a, b in zip(ok_plan.segments, fast.segments):
        t = b.trajectory.times
        assert np.allclose(np.diff(t)[:-1], 1 / 125.0)
        assert np.allclose(b.trajectory.positions[-1], a.trajectory.positions[-1])
        # positions at the original sample times are reproduced by interpolating the resampled ones
        for j in range(len(ur5e.arm_joints)):
            q = np.interp(a.trajectory.times, t, b.trajectory.positions[:, j])
            assert np.max(np.abs(q - a.trajectory.positions[:, j])) < 2e-3
        assert np.max(np.abs(b.trajectory.velocities)) <= ur5e.max_joint_velocity * 1.05
        assert (b.name, b.gripper, b.until_contact) == (a.name, a.gripper, a.until_contact)
    assert any(s.until_contact for s in fast.segments)  # the guarded probe stays guarded


def test_refuses_a_failed_plan(tmp_path):
    with pytest.raises(ValueError, match="no_ik"):
        write_trajectory(Plan(status="no_ik"), str(tmp_path / "t.json"))
