"""The first-party relations' success tests on true final states built by hand (metres,
world frame, the robot at the origin looking along +x, so left is +y)."""

import numpy as np
import pytest

from fgs_core.relations import FinalState, relation_kinds, resolve_params
from fgs_core.types import Relation


def box(size):
    sx, sy, sz = (s / 2 for s in size)
    return np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])


REF = box([0.10, 0.10, 0.06])
OBJ = box([0.04, 0.04, 0.04])


def pose(x, y, z, tilt_deg=0.0):
    T = np.eye(4)
    a = np.radians(tilt_deg)
    T[:3, :3] = [[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]
    T[:3, 3] = [x, y, z]
    return T


def state(x, y, z=0.02, tilt_deg=0.0, **tol):
    return FinalState(pose(x, y, z, tilt_deg), OBJ, pose(0.5, 0.0, 0.03), REF, None, {"footprint_tolerance": 0.0, **tol})


def holds(kind, st, **params):
    spec = relation_kinds()[kind]
    return spec.holds(st, resolve_params(Relation(kind, "a", "b", params)))


def test_next_to_is_a_clearance_band_between_the_footprints():
    # the reference's edge at y = 0.05, the object's half width 0.02: clearance = y - 0.07
    assert holds("next_to", state(0.5, 0.09))  # 2 cm
    assert not holds("next_to", state(0.5, 0.13))  # 6 cm > 4 cm
    assert holds("near", state(0.5, 0.13))  # near allows 8 cm
    assert not holds("near", state(0.5, 0.13), min_gap=0.07)
    assert not holds("next_to", state(0.5, 0.09, z=0.08))  # not resting on the table


def test_directional_kinds_are_judged_in_the_robot_frame():
    left = state(0.5, 0.12)  # +y: the robot's left, 5 cm clear
    assert holds("left_of", left) and not holds("right_of", left)
    assert not holds("in_front_of", left) and not holds("behind", left)
    assert holds("behind", state(0.62, 0.0)) and holds("in_front_of", state(0.38, 0.0))
    assert not holds("left_of", state(0.62, 0.12))  # too far to the side of the left direction
    rotated = FinalState(pose(0.5, 0.12, 0.02), OBJ, pose(0.5, 0.0, 0.03), REF, None, {}, base_yaw=np.pi)
    assert holds("right_of", rotated)  # a base turned round: its right is +y


def test_directional_kinds_are_judged_in_a_camera_frame_too():
    from fgs_core.errors import ConfigError

    # a camera on the robot's left (+y) looking back across the table (-y), OpenCV axes:
    # z forward = -y, y down = -z, so x (its right) = -x of the world and its left is +x
    T = np.eye(4)
    T[:3, :3] = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]]).T
    T[:3, 3] = [0.5, 1.0, 0.4]

    def seen(x, y):
        return FinalState(pose(x, y, 0.02), OBJ, pose(0.5, 0.0, 0.03), REF, None, {"footprint_tolerance": 0.0}, cameras={"side": T})

    assert holds("left_of", seen(0.62, 0.0), frame="camera:side")  # the robot's "behind" is this camera's left
    assert not holds("left_of", seen(0.62, 0.0)) and holds("behind", seen(0.62, 0.0))
    assert holds("in_front_of", seen(0.5, 0.12), frame="camera:side")  # towards the camera
    assert not holds("left_of", seen(0.5, 0.12), frame="camera:side")
    with pytest.raises(ConfigError, match="cameras: side"):
        holds("left_of", seen(0.62, 0.0), frame="camera:top")


def test_a_band_with_a_side_is_judged_from_that_side_s_anchor():
    # the reference's left edge at y = 0.05; with side_fraction 1 the anchor is (0.5, 0.05)
    assert holds("near", state(0.5, 0.09), side="left", side_fraction=1.0, max_gap=0.05)
    assert not holds("near", state(0.5, -0.09), side="left", side_fraction=1.0, max_gap=0.05)
    assert holds("near", state(0.5, -0.09), side="right", side_fraction=1.0, max_gap=0.05)


def test_away_from_and_upright():
    assert holds("away_from", state(0.5, 0.25)) and not holds("away_from", state(0.5, 0.12))
    assert holds("upright", state(0.5, 0.2, tilt_deg=5)) and not holds("upright", state(0.5, 0.2, tilt_deg=30))


def test_overlapping_footprints_have_no_clearance():
    from fgs_relations.success import footprint_gap

    assert footprint_gap(state(0.5, 0.0)) == 0.0
    assert footprint_gap(state(0.5, 0.12)) == pytest.approx(0.05)


@pytest.mark.slow
@pytest.mark.sim
def test_a_task_whose_goal_is_next_to_runs_and_is_judged_by_next_to(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    data = Path(__file__).resolve().parents[2] / "data"
    out = subprocess.run(
        [sys.executable, "-m", "fgs_core.app.cli", "run", f"hydra.searchpath=[file://{data}]", "task=apple_next_to_bowl",
         "representation=pointcloud", "save_scene=false", f"hydra.run.dir={tmp_path}"],
        capture_output=True, text=True, timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    ep = json.loads((tmp_path / "episode.json").read_text())
    d = ep["outcome_details"]
    assert d["relation"] == "next_to" and [r["kind"] for r in ep["task_spec"]["relations"]] == ["next_to"]
    apple, bowl = (np.asarray(d["final_poses"][n]["position"]) for n in ("apple", "bowl"))
    beside = 0.08 + 0.04 - 0.01 <= np.linalg.norm(apple[:2] - bowl[:2]) <= 0.08 + 0.04 + 0.05 and apple[2] < 0.06
    assert d["in_region"] == beside  # the kind's test agrees with the true geometry
    assert ep["success"], ep["failure_reason"]
