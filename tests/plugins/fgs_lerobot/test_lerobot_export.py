"""fgs export lerobot: executed trials as a LeRobot v3.0 dataset, checked against the format's
documented layout with pyarrow and pandas, and opened with LeRobot's own loader where it is installed."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from fgs_core.app.bench import append_result
from fgs_core.app.recorder import save_png
from fgs_core.app.trajectory import read_trajectory, write_trajectory
from fgs_core.errors import ConfigError
from fgs_core.types import EpisodeResult, JointTrajectory, Outcome, Plan, PlanSegment
from fgs_lerobot.export import CAMERA, as_executed, episode_frames, export_lerobot

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")
pd = pytest.importorskip("pandas")

NAMES = ("j1", "j2", "j3")


def _seg(name, q0, q1, gripper="open", duration=1.0, n=26, until_contact=False):
    t = np.linspace(0.0, duration, n)
    s = t / duration
    if until_contact:  # out and back along one path
        s = 1 - np.abs(1 - 2 * s)
    p = np.outer(1 - s, q0) + np.outer(s, q1)
    return PlanSegment(name, JointTrajectory(NAMES, t, p), gripper, until_contact)


def _plan(probe=False):
    a, b, c = [0.0, -1.0, 0.5], [0.3, -0.8, 0.9], [0.6, -0.2, 1.2]
    segs = [_seg("approach", a, b, duration=1.3), _seg("grasp", b, b, "closed", duration=0.25, n=6)]
    if probe:
        segs.append(_seg("probe", b, [0.3, -0.7, 1.0], "closed", duration=0.8, n=21, until_contact=True))
    segs += [_seg("transport", b, c, "closed", duration=2.05, n=41), _seg("release", c, c, "open", duration=0.2, n=5)]
    return Plan(status="ok", segments=tuple(segs))


def _image(colour):
    img = np.zeros((24, 32, 3), dtype=np.uint8)
    img[...] = colour
    img[4:9, 5:11] = 255 - np.asarray(colour, dtype=np.uint8)
    return img


def _trial(bench, seed, *, plan=None, success=True, executed=True, images=True, events=None, instruction="put the apple in the bowl"):
    """One trial as fgs bench leaves it: its folder with the recorder's files and its results.jsonl line."""
    trial_dir = bench / "trials" / f"seed_{seed:03d}"
    trial_dir.mkdir(parents=True)
    files = {}
    timings = {"observe": 0.1, "planning": 0.2, "total": 1.0}
    if images:
        files["before"] = save_png(_image((20 + seed, 40, 60)), str(trial_dir), "before.png")
    outcome, reason = None, "planning"
    if plan is not None and plan.ok:
        files.update({k: os.path.basename(v) for k, v in write_trajectory(plan, str(trial_dir / "trajectory")).items()})
    if executed:
        timings["execution"] = 0.5
        if images:
            files["after"] = save_png(_image((200, 100 + seed, 50)), str(trial_dir), "after.png")
        outcome = Outcome(success=success, failure_reason=None if success else "outside_target", forecast_error_cm=1.5,
                          details={"events": events or []})
        reason = None if success else "outside_target"
    result = EpisodeResult(task="apple_to_bowl", seed=seed, instruction=instruction, variant="default",
                           plan=plan or Plan(status="no_ik"), outcome=outcome, failure_reason=reason, timings_s=timings, files=files)
    record = result.to_json()
    with open(trial_dir / "episode.json", "w") as f:
        json.dump(record, f)
    record.update(config_digest="d1", trial_dir=os.path.relpath(trial_dir, bench))
    append_result(str(bench / "results.jsonl"), record)
    return trial_dir


def _data(out):
    return pq.read_table(out / "data" / "chunk-000" / "file-000.parquet")


def test_frames_sample_the_trajectory_on_a_uniform_clock(tmp_path):
    plan = _plan()
    traj = read_trajectory(write_trajectory(plan, str(tmp_path / "t"))["trajectory_json"])
    fr = episode_frames(traj, 10)
    end = traj["times"][-1]  # 3.8 s
    assert len(fr["timestamp"]) == int(np.ceil(end * 10 - 1e-9)) + 1
    assert np.allclose(np.diff(fr["timestamp"]), 0.1)
    at = np.minimum(fr["timestamp"], end)
    for j in range(len(NAMES)):
        assert np.allclose(fr["state"][:, j], np.interp(at, traj["times"], traj["positions"][:, j]))
    assert np.allclose(fr["state"][-1, :3], traj["positions"][-1]) and np.allclose(fr["state"][0, :3], traj["positions"][0])
    grip = fr["state"][:, 3]
    assert grip[0] == 0 and grip[-1] == 0 and grip.max() == 1  # open, closed while carrying, open at release
    assert np.all(grip[(at > 1.4) & (at < 3.5)] == 1)
    assert np.allclose(fr["action"][:-1], fr["state"][1:]) and np.allclose(fr["action"][-1], fr["state"][-1])


def test_export_writes_the_documented_lerobot_v3_layout(tmp_path):
    bench = tmp_path / "bench"
    _trial(bench, 0, plan=_plan(), success=True)
    _trial(bench, 1, plan=None, executed=False)  # planning failed: no episode
    _trial(bench, 2, plan=_plan(), success=False, instruction="place the apple in the bowl")
    out = tmp_path / "ds"
    done = export_lerobot([str(bench)], str(out), fps=20)
    assert done["episodes"] == 2 and done["skipped"] == {"planning": 1} and done["images"] and done["tasks"] == 2

    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 20 and info["video_path"] is None
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["total_episodes"] == 2 and info["total_tasks"] == 2 and info["splits"] == {"train": "0:2"}
    feats = info["features"]
    assert feats["observation.state"] == {"dtype": "float32", "shape": [4], "names": [*NAMES, "gripper"]}
    assert feats["action"]["shape"] == [4] and feats[CAMERA] == {"dtype": "image", "shape": [24, 32, 3], "names": ["height", "width", "channel"]}
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index", "next.done", "next.success", "next.reward"):
        assert feats[key]["shape"] == [1]

    data = _data(out)
    assert set(data.column_names) == set(feats)
    assert data.schema.field("observation.state").type == pa.list_(pa.float32(), 4)
    assert data.num_rows == info["total_frames"]
    eps = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [e["episode_index"] for e in eps] == [0, 1] and [e["seed"] for e in eps] == [0, 2]
    assert [e["success"] for e in eps] == [True, False] and eps[1]["failure_reason"] == "outside_target"
    assert sum(e["length"] for e in eps) == data.num_rows
    assert eps[0]["dataset_from_index"] == 0 and eps[0]["dataset_to_index"] == eps[1]["dataset_from_index"] == eps[0]["length"]
    tasks = pd.read_parquet(out / "meta" / "tasks.parquet")
    assert list(tasks.index) == ["put the apple in the bowl", "place the apple in the bowl"] and list(tasks["task_index"]) == [0, 1]
    assert eps[1]["tasks"] == ["place the apple in the bowl"]

    rows = data.to_pydict()
    assert rows["index"] == list(range(data.num_rows))
    for e, seed in zip(eps, (0, 2)):
        sl = slice(e["dataset_from_index"], e["dataset_to_index"])
        traj = read_trajectory(str(bench / "trials" / f"seed_{seed:03d}" / "trajectory.json"))
        ts = np.array(rows["timestamp"][sl])
        assert rows["frame_index"][sl] == list(range(e["length"])) and set(rows["episode_index"][sl]) == {e["episode_index"]}
        assert np.allclose(ts, np.arange(e["length"]) / 20, atol=1e-6)
        state = np.array(rows["observation.state"][sl])
        for j in range(len(NAMES)):
            assert np.allclose(state[:, j], np.interp(np.minimum(ts, traj["times"][-1]), traj["times"], traj["positions"][:, j]), atol=1e-6)
        assert np.allclose(state[-1, :3], traj["positions"][-1], atol=1e-6)
        assert set(rows["task_index"][sl]) == {tasks.loc[e["tasks"][0], "task_index"]}
        done, succ, rew = rows["next.done"][sl], rows["next.success"][sl], rows["next.reward"][sl]
        assert done == [False] * (e["length"] - 1) + [True]
        assert succ == [False] * (e["length"] - 1) + [e["success"]] and rew[-1] == float(e["success"]) and sum(rew) == float(e["success"])
        imgs = rows[CAMERA][sl]
        trial = bench / "trials" / f"seed_{seed:03d}"
        assert all(i["bytes"] == (trial / "before.png").read_bytes() for i in imgs[:-1])
        assert imgs[-1]["bytes"] == (trial / "after.png").read_bytes()

    stats = json.loads((out / "meta" / "stats.json").read_text())
    st = stats["observation.state"]
    assert set(st) >= {"min", "max", "mean", "std", "count", "q01", "q50", "q99"}
    state_all = np.array(rows["observation.state"])
    assert np.allclose(st["mean"], state_all.mean(0), atol=1e-6) and st["count"] == [data.num_rows]
    pixels = []  # every frame's pixels, in [0, 1], from the trials' own images
    for e, seed in zip(eps, (0, 2)):
        trial = bench / "trials" / f"seed_{seed:03d}"
        before = _image((20 + seed, 40, 60)).reshape(-1, 3) / 255.0
        after = _image((200, 100 + seed, 50)).reshape(-1, 3) / 255.0
        assert (trial / "before.png").exists()
        pixels += [before] * (e["length"] - 1) + [after]
    pixels = np.concatenate(pixels)
    cam = {k: np.array(v) for k, v in stats[CAMERA].items()}
    assert cam["mean"].shape == (3, 1, 1) and cam["count"].tolist() == [data.num_rows]
    assert np.allclose(cam["mean"].ravel(), pixels.mean(0)) and np.allclose(cam["std"].ravel(), pixels.std(0))
    assert np.allclose(cam["min"].ravel(), pixels.min(0)) and np.allclose(cam["max"].ravel(), pixels.max(0))
    assert np.allclose(cam["q50"].ravel(), np.quantile(pixels, 0.5, axis=0, method="inverted_cdf"))


def test_a_probe_the_env_skipped_is_cut_and_one_it_played_is_kept(tmp_path):
    plan = _plan(probe=True)
    _trial(tmp_path / "a", 0, plan=plan, events=[{"t": 1.6, "segment": "probe", "event": "probe_skipped"}])
    _trial(tmp_path / "b", 0, plan=plan, events=[{"t": 1.9, "segment": "probe", "event": "probe_contact", "depth_m": 0.01}])
    full = read_trajectory(str(tmp_path / "a" / "trials" / "seed_000" / "trajectory.json"))
    cut, what = as_executed(full, {"outcome_details": {"events": [{"segment": "probe", "event": "probe_skipped"}]}})
    assert what == "skipped" and "probe" not in cut["segments"]
    assert cut["times"][-1] == pytest.approx(full["times"][-1] - 0.8) and np.all(np.diff(cut["times"]) > 0)
    assert np.max(np.abs(np.diff(cut["positions"], axis=0))) < 0.1  # no jump where the probe was

    export_lerobot([str(tmp_path / "a")], str(tmp_path / "da"), fps=10)
    export_lerobot([str(tmp_path / "b")], str(tmp_path / "db"), fps=10)
    ea = pq.read_table(tmp_path / "da" / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()[0]
    eb = pq.read_table(tmp_path / "db" / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()[0]
    assert (ea["guarded_probe"], eb["guarded_probe"]) == ("skipped", "contact")
    assert ea["length"] == len(episode_frames(cut, 10)["timestamp"]) and eb["length"] == len(episode_frames(full, 10)["timestamp"])
    state = np.array(_data(tmp_path / "da").to_pydict()["observation.state"])
    ts = np.arange(len(state)) / 10
    assert np.allclose(state[:, 0], np.interp(np.minimum(ts, cut["times"][-1]), cut["times"], cut["positions"][:, 0]), atol=1e-6)


def test_trials_without_images_export_the_joints_only(tmp_path):
    _trial(tmp_path / "b", 0, plan=_plan(), images=False)
    done = export_lerobot([str(tmp_path / "b")], str(tmp_path / "ds"))
    assert not done["images"] and "save_images=true" in done["notes"][0]
    info = json.loads((tmp_path / "ds" / "meta" / "info.json").read_text())
    assert CAMERA not in info["features"] and CAMERA not in _data(tmp_path / "ds").column_names


def test_no_executed_trial_is_a_one_line_error(tmp_path):
    _trial(tmp_path / "b", 0, plan=None, executed=False)
    _trial(tmp_path / "b", 1, plan=None, executed=False)
    with pytest.raises(ConfigError, match=r"none of the 2 trial\(s\) under .* executed a plan \(planning: 2\)"):
        export_lerobot([str(tmp_path / "b")], str(tmp_path / "ds"))
    assert not (tmp_path / "ds").exists() and not (tmp_path / "ds.partial").exists()
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "export", "lerobot", str(tmp_path / "b"), "--out", str(tmp_path / "ds")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and out.stderr.startswith("fgs: error: none of the 2 trial(s)")


def test_a_missing_trajectory_is_a_one_line_error_naming_the_file(tmp_path):
    trial = _trial(tmp_path / "b", 0, plan=_plan())
    os.remove(trial / "trajectory.json")
    with pytest.raises(ConfigError, match=r"apple_to_bowl seed 0 .* executed a plan but its trajectory file is missing: .*trajectory\.json"):
        export_lerobot([str(tmp_path / "b")], str(tmp_path / "ds"))


def test_bad_folders_are_one_line_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such directory"):
        export_lerobot([str(tmp_path / "nope")], str(tmp_path / "ds"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="no results.jsonl or episode.json under"):
        export_lerobot([str(tmp_path / "empty")], str(tmp_path / "ds"))
    _trial(tmp_path / "b", 0, plan=_plan())
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(ConfigError, match="holds files already; give a new or empty folder"):
        export_lerobot([str(tmp_path / "b")], str(tmp_path / "full"))
    with pytest.raises(ConfigError, match="at least 1"):
        export_lerobot([str(tmp_path / "b")], str(tmp_path / "ds"), fps=0)


def test_a_trial_reached_twice_is_one_episode(tmp_path):
    _trial(tmp_path / "b", 0, plan=_plan())
    done = export_lerobot([str(tmp_path / "b"), str(tmp_path / "b" / "trials")], str(tmp_path / "ds"))
    assert done["episodes"] == 1 and done["trials"] == 1


def _lerobot_dataset_class():
    """LeRobot's loader: the ``lerobot`` package, or ``lerobot-dataset`` (the same loader standalone)."""
    for module in ("lerobot.datasets.lerobot_dataset", "ledataset.datasets.lerobot_dataset"):
        try:
            return __import__(module, fromlist=["LeRobotDataset"]).LeRobotDataset
        except ImportError:
            continue
    return None


NO_LOADER = "LeRobot's loader (lerobot or lerobot-dataset) is not installed: the other tests check the files against the documented layout"


def check_with_lerobot(out: str) -> None:
    """Open ``out`` with LeRobot's own loader and compare it with the trials it came from."""
    LeRobotDataset = _lerobot_dataset_class()
    ds = LeRobotDataset("fgs/export", root=out)
    eps = pq.read_table(os.path.join(out, "meta", "episodes", "chunk-000", "file-000.parquet")).to_pylist()
    assert ds.num_episodes == len(eps) and len(ds) == sum(e["length"] for e in eps)
    for e in eps:
        traj = read_trajectory(os.path.join(out, e["source"], "trajectory.json"))
        first, last = ds[e["dataset_from_index"]], ds[e["dataset_to_index"] - 1]
        assert first["task"] == e["tasks"][0]
        assert np.allclose(first["observation.state"].numpy()[:-1], traj["positions"][0], atol=1e-6)
        assert np.allclose(last["observation.state"].numpy()[:-1], traj["positions"][-1], atol=1e-6)
        assert bool(last["next.done"]) and bool(last["next.success"]) == e["success"] and not bool(first["next.done"])
        if CAMERA in ds.meta.features:
            h, w, _ = ds.meta.features[CAMERA]["shape"]
            assert tuple(first[CAMERA].shape) == (3, h, w)
    # LeRobot's own frame-offset queries (what a policy's data loader asks) on our clock
    ds = LeRobotDataset("fgs/export", root=out, delta_timestamps={"action": [0.0, 1 / ds.fps, 2 / ds.fps]})
    item = ds[0]
    assert tuple(item["action"].shape) == (3, ds.meta.features["action"]["shape"][0])


def test_lerobot_loader_opens_the_export(tmp_path):
    if _lerobot_dataset_class() is None:
        pytest.skip(NO_LOADER)
    _trial(tmp_path / "b", 0, plan=_plan(), success=True)
    _trial(tmp_path / "b", 1, plan=_plan(probe=True), success=False, events=[{"segment": "probe", "event": "probe_skipped"}])
    export_lerobot([str(tmp_path / "b")], str(tmp_path / "ds"), fps=25)
    check_with_lerobot(str(tmp_path / "ds"))


@pytest.mark.sim
@pytest.mark.slow
def test_export_of_a_real_benchmark(tmp_path):
    bench = tmp_path / "bench"
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "bench", "trials=2", f"hydra.run.dir={bench}", "save_scene=false",
                          "num_candidates=32", "representation=pointcloud"], capture_output=True, text=True, timeout=1200)
    assert out.returncode == 0, out.stderr[-3000:]
    records = [json.loads(line) for line in (bench / "results.jsonl").read_text().splitlines() if line.strip()]
    ran = [r for r in records if r["plan"]["status"] == "ok" and "execution" in r["timings_s"]]
    assert ran, [r["failure_reason"] for r in records]
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "export", "lerobot", str(bench), "--out", str(tmp_path / "ds")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"wrote {len(ran)} episode(s)" in out.stdout and "with camera images" in out.stdout
    assert f"left out {len(records) - len(ran)} of {len(records)} trial(s)" in out.stdout
    data = _data(tmp_path / "ds").to_pydict()
    eps = pq.read_table(tmp_path / "ds" / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    info = json.loads((tmp_path / "ds" / "meta" / "info.json").read_text())
    assert info["total_frames"] == len(data["index"]) == sum(e["length"] for e in eps)
    for record, ep in zip(ran, eps):
        traj, probe = as_executed(read_trajectory(str(bench / record["trial_dir"] / "trajectory.json")), record)
        fr = episode_frames(traj, 30)
        sl = slice(ep["dataset_from_index"], ep["dataset_to_index"])
        assert ep["length"] == len(fr["timestamp"]) and ep["seed"] == record["seed"]
        assert np.allclose(np.array(data["observation.state"][sl]), fr["state"], atol=1e-5)
        assert np.allclose(np.array(data["observation.state"][sl])[-1, :6], traj["positions"][-1], atol=1e-5)
        assert ep["tasks"] == [record["instruction"]] and ep["guarded_probe"] == probe
        assert ep["success"] == record["success"] and data["next.success"][sl][-1] == record["success"]
    assert info["robot_type"] == "ur5e" and info["features"]["observation.state"]["names"][:6] == traj["joint_names"]
    if _lerobot_dataset_class() is not None:
        check_with_lerobot(str(tmp_path / "ds"))
