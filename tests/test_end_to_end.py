"""Whole episodes through the fgs command, in the simulator (the walking skeleton)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.sim, pytest.mark.slow]

EPISODE_KEYS = ["task", "seed", "instruction", "task_spec", "candidates", "selected", "selector", "plan", "success",
                "forecast_error_cm", "target_error_cm", "failure_reason", "timings_s", "plugins"]
STAGES = ["observe", "detection", "representation", "grounding", "sampling", "scoring", "selection", "planning", "execution", "total"]


def fgs(*args, timeout=900):
    return subprocess.run([sys.executable, "-m", "fgs_core.cli", *args], capture_output=True, text=True, timeout=timeout)


def test_fgs_run_with_no_overrides_writes_the_episode(tmp_path):
    out = fgs("run", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr[-4000:]
    ep = json.loads((tmp_path / "episode.json").read_text())
    for key in EPISODE_KEYS:
        assert key in ep, key
    for stage in STAGES:
        assert stage in ep["timings_s"], stage
    assert ep["task"] == "apple_to_bowl" and ep["seed"] == 0
    assert ep["camera_corrections"] is None  # level_cameras is off by default
    assert ep["candidates"] and all({"transform", "score", "terms", "feasible"} <= set(c) for c in ep["candidates"])
    assert ep["plan"]["status"] in ("ok", "no_ik", "no_grasp", "collision", "unreachable", "timeout", "goal_in_collision", "start_in_collision")
    assert (tmp_path / "forecast.png").stat().st_size > 1000
    assert (tmp_path / ".hydra" / "plugins.json").exists()
    assert (tmp_path / ".hydra" / "config.yaml").exists()


def test_level_cameras_corrects_each_miscalibrated_camera_within_its_limits_and_records_it(tmp_path):
    out = fgs("run", f"hydra.run.dir={tmp_path}", "env=sim_hard", "representation=pointcloud", "level_cameras.enabled=true",
              "level_cameras.max_shift_m=0.006", "save_images=false", "save_scene=false", "seed=4")
    assert out.returncode in (0, 1), out.stderr[-4000:]
    ep = json.loads((tmp_path / "episode.json").read_text())
    recs = ep["camera_corrections"]
    assert [r["camera"] for r in recs] == ["cam0", "cam1", "cam2"]
    assert all(r["inliers"] > 500 and 0.0 < r["tilt_deg"] < 3.0 for r in recs), recs
    # through the reported poses of seed 4 (env=sim_hard) the table lies 11 to 16 mm off at the
    # workspace centre: two cameras need a shift beyond the 6 mm allowed here, and keep their pose
    refused = [r for r in recs if not r["applied"]]
    assert refused and all(abs(r["shift_m"]) > 0.006 and "max_shift_m=0.006" in r["reason"] for r in refused), recs
    assert any(r["applied"] for r in recs), recs


def test_grounding_an_absent_object_is_a_clear_error(tmp_path):
    out = fgs("run", f"hydra.run.dir={tmp_path}", "instruction=put the banana in the bowl", "save_images=false", "representation=pointcloud")
    assert out.returncode != 0
    assert "banana" in out.stderr and "Traceback" not in out.stderr
    assert json.loads((tmp_path / "episode.json").read_text())["failure_reason"] == "grounding"


@pytest.mark.parametrize("launcher", ["basic", "joblib"])
def test_a_2x2_multirun_writes_four_episodes(tmp_path, launcher):
    args = ["run", "-m", f"hydra.sweep.dir={tmp_path}", "seed=0,1", "sampler=uniform,grid", "save_images=false", "save_scene=false", "representation=pointcloud"]
    if launcher == "joblib":
        args += ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]
    out = fgs(*args, timeout=1200)
    assert out.returncode == 0, out.stderr[-4000:]
    episodes = sorted(tmp_path.glob("*/episode.json"))
    assert len(episodes) == 4
    combos = set()
    for p in episodes:
        overrides = (p.parent / ".hydra" / "overrides.yaml").read_text()
        sampler = "grid" if "sampler=grid" in overrides else "uniform"
        combos.add((json.loads(p.read_text())["seed"], sampler))
    assert combos == {(0, "uniform"), (0, "grid"), (1, "uniform"), (1, "grid")}


def test_the_same_trial_twice_gives_the_same_result(tmp_path):
    eps = []
    for k in range(2):
        out = fgs("run", "seed=1", f"hydra.run.dir={tmp_path / str(k)}", "save_images=false", "save_scene=false", "representation=pointcloud")
        assert out.returncode == 0, out.stderr[-3000:]
        eps.append(json.loads((tmp_path / str(k) / "episode.json").read_text()))
    a, b = eps
    assert a["outcome_details"]["initial_poses"] == b["outcome_details"]["initial_poses"]
    assert a["success"] == b["success"] and a["selected"] == b["selected"]
    assert a["candidates"][a["selected"]]["transform"] == b["candidates"][b["selected"]]["transform"]
    # The resting pose agrees to well under a millimetre (contact solving is not bit-exact).
    assert a["final_position"] == pytest.approx(b["final_position"], abs=5e-4)


def test_masks_withheld_the_system_segments_names_and_succeeds(tmp_path):
    out = fgs("run", f"hydra.run.dir={tmp_path}", "env=sim_nomask", "representation=pointcloud", "save_images=false", "save_scene=false")
    assert out.returncode == 0, out.stderr[-4000:]
    ep = json.loads((tmp_path / "episode.json").read_text())
    assert ep["success"], ep["failure_reason"]
    det = ep["detection"]
    assert det["detector"] == "geometric" and [f["frame"] for f in det["frames"]] == [0, 1, 2]
    assert det["instances"] == 4 and det["unnamed"] == []
    assert "detection" in ep["timings_s"]
    assert {"apple", "bowl"} <= set(det["vocabulary"])


def test_masks_withheld_without_a_labeller_or_a_detector_say_what_to_do(tmp_path):
    out = fgs("run", f"hydra.run.dir={tmp_path / 'a'}", "env=sim_nomask", "~labeller", "representation=pointcloud", "save_images=false")
    assert out.returncode != 0 and "Traceback" not in out.stderr
    assert "object_0" in out.stderr and "labeller" in out.stderr
    out = fgs("run", f"hydra.run.dir={tmp_path / 'b'}", "env=sim_nomask", "~detector", "representation=pointcloud", "save_images=false")
    assert out.returncode != 0 and "Traceback" not in out.stderr
    assert "detector=<name> (installed: geometric" in out.stderr
    assert json.loads((tmp_path / "b" / "episode.json").read_text())["failure_reason"] == "detection"


def test_one_hd_camera_without_masks_runs_the_whole_episode(tmp_path):
    # a real rig's case: one 1280x720 RGB-D camera with the depth noise of env=sim, no masks
    out = fgs("run", f"hydra.run.dir={tmp_path}", "env=sim_nomask", "env.image_width=1280", "env.image_height=720", "env.num_cameras=1",
              "representation=pointcloud", "save_images=false", "save_scene=false")
    assert out.returncode == 0, out.stderr[-4000:]
    ep = json.loads((tmp_path / "episode.json").read_text())
    assert ep["success"], ep["failure_reason"]
    assert sorted(ep["detection"]["frames"][0]["labels"]) == ["apple", "bowl", "cup", "lemon"]
