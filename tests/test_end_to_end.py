"""Whole episodes through the fgs command, in the simulator (the walking skeleton)."""

import contextlib
import json
import shlex
import subprocess
import sys

import pytest

from fgs_core.testing.presets import preset

pytestmark = [pytest.mark.sim, pytest.mark.slow]

EPISODE_KEYS = ["task", "seed", "instruction", "task_spec", "candidates", "selected", "selector", "plan", "success",
                "forecast_error_cm", "target_error_cm", "failure_reason", "timings_s", "plugins"]
STAGES = ["observe", "detection", "representation", "grounding", "sampling", "scoring", "selection", "planning", "execution", "total"]


def fgs(*args, timeout=900):
    return subprocess.run([sys.executable, "-m", "fgs_core.app.cli", *args], capture_output=True, text=True, timeout=timeout)


def test_fgs_run_with_no_overrides_writes_the_episode(tmp_path):
    out = fgs("run", f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr[-4000:]
    # not on a terminal: no progress lines, and no start-up noise on either stream
    for noise in ("[fgs] observe", "Gaussian fit", "pybullet build time", "Loading weights", "Loading SentenceTransformer"):
        assert noise not in out.stdout and noise not in out.stderr, noise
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
              "level_cameras.max_shift_m=0.006", "refine_cameras.enabled=true", "save_images=false", "save_scene=false", "seed=4")
    assert out.returncode in (0, 1), out.stderr[-4000:]
    ep = json.loads((tmp_path / "episode.json").read_text())
    recs = [r for r in ep["camera_corrections"] if r.get("method") is None]
    placed = [r for r in ep["camera_corrections"] if r.get("method") == "robot"]
    # then each camera's x, y and yaw against the arm it sees, recorded after the levelling; every
    # camera placed, so the views are not aligned with one another
    assert ep["camera_corrections"][3:] == placed and [r["camera"] for r in placed] == ["cam0", "cam1", "cam2"]
    assert all(r["applied"] and r["pairs"] > 500 and abs(r["yaw_deg"]) < 3.0 and r["seen_through"] < 0.1 for r in placed), placed
    assert [r["camera"] for r in recs] == ["cam0", "cam1", "cam2"]
    assert all(r["inliers"] > 500 and 0.0 < r["tilt_deg"] < 3.0 for r in recs), recs
    # through the reported poses of seed 4 (env=sim_hard) the table lies 11 to 16 mm off at the
    # workspace centre: two cameras need a shift beyond the 6 mm allowed here, and keep their pose
    refused = [r for r in recs if not r["applied"]]
    assert refused and all(abs(r["shift_m"]) > 0.006 and "max_shift_m=0.006" in r["reason"] for r in refused), recs
    assert any(r["applied"] for r in recs), recs


def test_refine_cameras_without_the_arm_aligns_the_views_and_keeps_the_rigs_average(tmp_path):
    out = fgs("run", f"hydra.run.dir={tmp_path}", "env=sim_hard", "representation=pointcloud", "level_cameras.enabled=true",
              "refine_cameras.enabled=true", "refine_cameras.robot=false", "save_images=false", "save_scene=false", "seed=4")
    assert out.returncode in (0, 1), out.stderr[-4000:]
    aligned = json.loads((tmp_path / "episode.json").read_text())["camera_corrections"][3:]
    assert [r["method"] for r in aligned] == ["align"] * 3 and [r["camera"] for r in aligned] == ["cam0", "cam1", "cam2"]
    assert all(r["applied"] and r["pairs"] > 50 and abs(r["yaw_deg"]) < 3.0 for r in aligned), aligned
    assert abs(sum(r["shift_xy_m"][0] for r in aligned)) < 1e-9  # the rig's average stays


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


def test_a_person_names_a_saved_runs_objects_in_fgs_view_and_the_rerun_uses_the_names(tmp_path):
    # masks withheld, nothing to name the instances: grounding fails and says what to do
    run = tmp_path / "unnamed"
    out = fgs("run", f"hydra.run.dir={run}", "env=sim_nomask", "~labeller", "representation=pointcloud", "save_images=false")
    assert out.returncode != 0 and "fgs view" in out.stderr and "--name" in out.stderr
    # the truth, for the person: where the simulator put the apple and the bowl in seed 0
    import importlib.resources

    import numpy as np
    import yaml

    from fgs_sim.env import SimEnv

    root = importlib.resources.files("fgs_conf")
    env = SimEnv(task=yaml.safe_load(root.joinpath("task", "apple_to_bowl.yaml").read_text()),
                 robot=preset("robot", "ur5e"))
    env.reset(0)
    truth = {n: env.object_pose(n)[:3, 3] for n in env.object_names}
    labels = {n: o.label for n, o in env._objects.items()}
    env.close()

    ep = json.loads((run / "episode.json").read_text())
    objects = ep["scene"]["objects"]
    assert all(o["label"].startswith("object_") for o in objects)
    with _naming_page(run, lambda lab: getattr(lab, "_decide", None) is not None and lab._session is not None) as (lab, printed, result):
        named = {}
        for k, o in enumerate(objects):  # name the apple and the bowl, as a person at the page would
            nearest = min(truth, key=lambda n: np.linalg.norm(np.asarray(o["centroid"])[:2] - truth[n][:2]))
            if labels[nearest] in ("apple", "bowl") and np.linalg.norm(np.asarray(o["centroid"])[:2] - truth[nearest][:2]) < 0.03:
                lab._select(k)
                lab._decide(labels[nearest])
                named[o["id"]] = labels[nearest]
        assert sorted(named.values()) == ["apple", "bowl"]
    names = json.loads((run / "names.json").read_text())
    assert result["path"] == str(run / "names.json")
    assert {e["id"]: e["name"] for e in names["names"]} == named
    text = "".join(printed)
    command = shlex.split(text.split("rerun with these names:")[1].strip().splitlines()[0])
    assert command[:2] == ["fgs", "run"] and f"detection.names={run / 'names.json'}" in command
    # the printed command, with this test's extra switches, succeeds with the names given
    rerun = fgs(*command[1:], "save_images=false", "save_scene=false")
    assert rerun.returncode == 0, rerun.stderr[-4000:]
    ep2 = json.loads((tmp_path / "unnamed-named" / "episode.json").read_text())
    assert ep2["success"], ep2["failure_reason"]
    applied = ep2["detection"]["names"]
    assert sorted(a["name"] for a in applied["applied"]) == ["apple", "bowl"] and applied["unmatched"] == []
    assert all(a["distance_m"] < 0.02 for a in applied["applied"])
    # what the names file named is no longer listed as unnamed; the rest still is
    was = {a["was"] for a in applied["applied"]}
    assert was and not was & set(ep2["detection"]["unnamed"]) and len(ep2["detection"]["unnamed"]) == ep2["detection"]["instances"] - 2


@contextlib.contextmanager
def _naming_page(run, ready):
    """The naming page of ``run`` served in a thread, as ``fgs view RUN --name`` serves it:
    yields (the labeller, the lines it printed, {"path": the names file} once done) when
    ``ready(labeller)`` holds; on leaving, Done naming is pressed and the viewers close."""
    import threading
    import time

    from fgs_viewer.app import name_run_dir
    from fgs_viewer.naming import ViewerLabeller
    from fgs_viewer.select import close_live_viewers

    lab = ViewerLabeller(port=0, timeout_s=120, show_scene=False)
    printed, result = [], {}

    class Out:
        def write(self, text):
            printed.append(text)

        def flush(self):
            pass

    th = threading.Thread(target=lambda: result.setdefault("path", name_run_dir(str(run), labeller=lab, out=Out())), daemon=True)
    th.start()
    try:
        deadline = time.monotonic() + 60
        while not ready(lab):
            assert time.monotonic() < deadline, "the naming page did not come up"
            time.sleep(0.05)
        yield lab, printed, result
        lab._session.done.set()  # what Done naming does
        th.join(30)
    finally:
        close_live_viewers()


def _sim_truth():
    """Where the simulator put each object in seed 0 of apple_to_bowl, and its label."""
    import importlib.resources

    import yaml

    from fgs_sim.env import SimEnv

    root = importlib.resources.files("fgs_conf")
    env = SimEnv(task=yaml.safe_load(root.joinpath("task", "apple_to_bowl.yaml").read_text()),
                 robot=preset("robot", "ur5e"))
    env.reset(0)
    truth = {env._objects[n].label: env.object_pose(n)[:3, 3] for n in env.object_names}
    env.close()
    return truth


def test_a_person_adds_the_object_the_detector_missed_and_the_rerun_has_it_in_every_view(tmp_path):

    import numpy as np
    from scipy.spatial.transform import Rotation

    # a detector that misses the small objects (the apple among them), nothing keeps what it missed
    run = tmp_path / "missed"
    opts = ["env=sim_nomask", "~labeller", "representation=pointcloud", "detector.min_object_voxels=700",
            "representation.keep_unlabelled=false"]
    out = fgs("run", f"hydra.run.dir={run}", *opts, "save_images=false")
    assert out.returncode != 0 and "no instance was found for 'apple'" in out.stderr and "fgs view RUN_DIR --name" in out.stderr
    assert (run / "observed.ply").is_file()
    truth = _sim_truth()

    objects = json.loads((run / "episode.json").read_text())["scene"]["objects"]
    R = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])  # a camera looking straight down (OpenCV frame in the world)
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    with _naming_page(run, lambda lab: getattr(lab, "_add_boxed", None) is not None) as (lab, printed, result):
        s = lab._session
        how = {}
        for name in ("apple", "bowl"):
            near = [k for k, o in enumerate(objects) if np.linalg.norm(np.asarray(o["centroid"])[:2] - truth[name][:2]) < 0.03]
            if near:  # found: name it
                lab._select(near[0])
                how[name] = "named"
            else:  # missed: a box over its middle, seen from above, grown to its surface
                lab._on_box(truth[name] + [0, 0, 0.5], (w, x, y, z), 0.6, 1.0, (0.48, 0.48), (0.52, 0.52))
                assert lab._add_boxed() is not None
                how[name] = "added"
            lab._decide(name)
        assert how["apple"] == "added"
        added = [k for k in range(len(s.ids)) if s.ids[k].startswith("added_")]
        apple = s.points[added[0]]
        assert np.linalg.norm(apple.mean(axis=0)[:2] - truth["apple"][:2]) < 0.02 and apple[:, 2].max() > 0.05
    names = json.loads((run / "names.json").read_text())
    assert [a["name"] for a in names["added"]][:1] == ["apple"] and len(names["added"][0]["points"]) > 50
    text = "".join(printed)
    assert "added_0 (added" in text
    command = shlex.split(text.split("rerun with these names:")[1].strip().splitlines()[0])
    rerun = fgs(*command[1:], "save_images=false", "save_scene=false")
    ep2 = json.loads((tmp_path / "missed-named" / "episode.json").read_text())
    assert ep2["failure_reason"] not in ("detection", "grounding"), ep2.get("error")
    rec = ep2["detection"]["names"]["added"][0]
    assert rec["name"] == "apple" and rec["instance_id"] is not None and min(rec["pixels"]) > 100  # a mask in every view
    assert "apple" in ep2["detection"]["frames"][0]["labels"] and "apple" not in ep2["detection"]["unnamed"]
    assert [o["label"] for o in ep2["scene"]["objects"]].count("apple") == 1
    assert ep2["task_spec"]["object"] == next(o["id"] for o in ep2["scene"]["objects"] if o["label"] == "apple")
    if "planning" not in (ep2.get("error") or "") and "placo" not in (ep2.get("error") or ""):
        assert rerun.returncode == 0 and ep2["success"], ep2["failure_reason"]


def test_one_hd_camera_without_masks_runs_the_whole_episode(tmp_path):
    # a real rig's case: one 1280x720 RGB-D camera with the depth noise of env=sim, no masks
    out = fgs("run", f"hydra.run.dir={tmp_path}", "env=sim_nomask", "env.image_width=1280", "env.image_height=720", "env.num_cameras=1",
              "representation=pointcloud", "save_images=false", "save_scene=false")
    assert out.returncode == 0, out.stderr[-4000:]
    ep = json.loads((tmp_path / "episode.json").read_text())
    assert ep["success"], ep["failure_reason"]
    assert sorted(ep["detection"]["frames"][0]["labels"]) == ["apple", "bowl", "cup", "lemon"]
