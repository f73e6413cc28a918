"""``log=rerun``: the episode's rerun recording, read back with the rerun SDK's own reader
(``rerun.chunk.RrdReader``), against episode.json and the trajectory files of the same run."""

from __future__ import annotations

import json
import os
import re
import sys
from collections import defaultdict

import numpy as np
import pytest
from omegaconf import OmegaConf

from fgs_core.errors import ConfigError

sys.path.insert(0, os.path.dirname(__file__))
from test_viewer import _plan, make_forecast  # noqa: E402

rr = pytest.importorskip("rerun")


def read_rrd(path: str) -> dict[str, dict[str, list]]:
    """entity path -> column name -> the values of every row, as the SDK's reader gives them."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    assert len(reader.recordings()) == 1
    out: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in reader.stream().to_chunks():
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name != "rerun.controls.RowId":
                out[chunk.entity_path.lstrip("/")][name] += batch.column(name).to_pylist()
    return out


@pytest.mark.sim
@pytest.mark.slow
def test_a_real_episode_leaves_a_recording_that_rerun_reads(real_run):
    run_dir = real_run["run_dir"]
    ep = json.loads(open(os.path.join(run_dir, "episode.json")).read())
    assert ep["files"]["rerun"] == "episode.rrd"
    data = read_rrd(os.path.join(run_dir, "episode.rrd"))
    obs = real_run["observation"]

    # the cameras: pose, pinhole (K, resolution), rgb, depth and the masks of the detections
    for f in obs.frames:
        cam = data[f"world/cameras/{f.camera.name}"]
        assert np.allclose(np.reshape(cam["Pinhole:image_from_camera"][0][0], (3, 3)).T, f.camera.K, atol=1e-4)
        assert cam["Pinhole:resolution"][0][0] == [f.camera.width, f.camera.height]
        assert np.allclose(cam["Transform3D:translation"][0][0], f.camera.T_world_cam[:3, 3], atol=1e-5)
        assert len(data[f"world/cameras/{f.camera.name}/rgb"]["Image:buffer"]) == 1
        assert data[f"world/cameras/{f.camera.name}/depth"]["DepthImage:meter"][0] == [1.0]
        assert len(data[f"world/cameras/{f.camera.name}/masks"]["SegmentationImage:buffer"]) == 1

    # the scene: every object of episode.json with all its points
    objects = {o["id"]: o for o in ep["scene"]["objects"]}
    logged = {e.rsplit("/", 1)[1] for e in data if e.startswith("world/scene/objects/") and e.count("/") == 3}
    assert logged == set(objects)
    for oid, o in objects.items():
        pts = np.asarray(data[f"world/scene/objects/{oid}"]["Points3D:positions"][0])
        assert len(pts) == o["num_points"]
        assert np.allclose(pts.mean(axis=0), o["centroid"], atol=1e-4)
    assert len(data["world/scene/background"]["Points3D:positions"][0]) > 1000

    # every candidate, with the score, rank and feasibility episode.json gives it
    cands = ep["candidates"]
    assert len(cands) == 12
    entities = sorted(e for e in data if re.fullmatch(r"world/candidates/c\d{3}", e))
    assert entities == [f"world/candidates/c{i:03d}" for i in range(len(cands))]
    for c in cands:
        vals = data[f"world/candidates/c{c['index']:03d}"]
        assert vals["index"] == [[c["index"]]] and vals["rank"] == [[c["rank"]]] and vals["feasible"] == [[c["feasible"]]]
        assert vals["score"][0][0] == pytest.approx(c["score"], rel=1e-9, abs=1e-12)
        assert len(vals["Points3D:positions"][0]) > 10
    assert len(data["world/candidates/centres"]["Points3D:positions"][0]) == len(cands)
    ranked = sorted(cands, key=lambda c: c["rank"])
    assert np.allclose(data["candidates/score"]["Scalars:scalars"], [[c["score"]] for c in ranked])
    assert data["candidates/score"]["rank"] == list(range(len(cands)))

    # the chosen one, at its forecast pose
    sel = data["world/selected"]
    assert sel["index"] == [[ep["selected"]]] and sel["selector"][0][0] == ep["selector"]
    moved = np.asarray(sel["Points3D:positions"][0])
    T = np.asarray(cands[ep["selected"]]["transform"])
    apple = objects[ep["task_spec"]["object"]]
    assert len(moved) == apple["num_points"]
    assert np.allclose(moved.mean(axis=0), T[:3, :3] @ apple["centroid"] + T[:3, 3], atol=1e-4)

    # the plan: status, the joint trajectory as trajectory.json has it, the tool path
    assert data["plan"]["status"] == [[ep["plan"]["status"]]]
    assert ep["plan"]["status"] == "ok", ep["failure_reason"]
    traj = json.loads(open(os.path.join(run_dir, "trajectory.json")).read())
    q = np.asarray(traj["positions"])
    for j, joint in enumerate(traj["joint_names"]):
        curve = data[f"plan/joints/{joint}"]
        assert len(curve["Scalars:scalars"]) == len(traj["times"])
        assert np.allclose(np.ravel(curve["Scalars:scalars"]), q[:, j])
    t_ns = np.asarray(data[f"plan/joints/{traj['joint_names'][0]}"]["plan_time"], dtype="timedelta64[ns]").astype(np.int64)
    assert np.allclose(t_ns * 1e-9, traj["times"], atol=1e-6)
    for pose in ("grasp", "place"):
        assert np.allclose(data[f"world/plan/{pose}"]["Transform3D:translation"][0][0], np.asarray(ep["plan"][f"{pose}_pose"])[:3, 3], atol=1e-5)
    path = np.asarray(data["world/plan/tcp_path"]["LineStrips3D:strips"][0][0])
    assert len(path) == len(traj["times"])
    assert np.linalg.norm(path[0] - np.asarray(ep["plan"]["grasp_pose"])[:3, 3]) > 0.02  # starts at home, not at the grasp
    assert np.min(np.linalg.norm(path - np.asarray(ep["plan"]["grasp_pose"])[:3, 3], axis=1)) < 0.01  # passes the grasp
    assert len(data["world/plan/tcp"]["Points3D:positions"]) == len(traj["times"])

    # what the simulator measured
    assert data["outcome"]["success"] == [[ep["success"]]]


def _context(tmp_path, log: dict, n: int = 6) -> tuple[dict, tuple]:
    scene, task, fc = make_forecast(n)
    cfg = OmegaConf.create({"log": log, "robot": {"urdf": "airo:ur5e", "tool_frame": "tool0"}, "task": {"name": "synthetic"}})
    return {"config": cfg, "seed": 3, "run_dir": str(tmp_path), "files": {}, "scene": scene, "task": task}, (scene, task, fc)


def _stages(ctx, scene, task, fc) -> None:
    from fgs_viewer import plugin

    fc = fc.with_selection(fc.feasible_ranking[0], "auto")
    for stage, result in (("representation", scene), ("grounding", task), ("sampling", list(fc.candidates)),
                          ("scoring", list(fc.scores)), ("selection", fc)):
        plugin.fgs_after_stage(stage=stage, result=result, context=ctx, elapsed_s=0.0)
    ctx["forecast"] = fc
    plugin.fgs_after_stage(stage="planning", result=_plan(), context=ctx, elapsed_s=0.0)
    plugin.fgs_episode_finished(result=None, run_dir=ctx["run_dir"])


def test_the_settings_thin_the_scene_and_the_candidates(tmp_path):
    ctx, (scene, task, fc) = _context(tmp_path, {"rrd": "logs/ep.rrd", "max_scene_points": 300, "candidate_points": 0, "images": False})
    _stages(ctx, scene, task, fc)
    assert ctx["files"] == {"rerun": "logs/ep.rrd"}
    data = read_rrd(str(tmp_path / "logs" / "ep.rrd"))
    total = sum(len(data[e]["Points3D:positions"][0]) for e in data if e.startswith("world/scene/") and "Points3D:positions" in data[e])
    full = sum(len(o.points) for o in scene.objects)
    assert full > 600 and 150 <= total <= 300 + len(scene.objects)  # every k-th point of each part
    # candidate_points=0: a centre per candidate, no moved copies of the object
    assert all("Points3D:positions" not in data[f"world/candidates/c{i:03d}"] for i in range(6))
    assert len(data["world/candidates/centres"]["Points3D:positions"][0]) == 6
    assert data["task"]["TextDocument:text"][0][0].startswith("**Instruction:** put the apple")
    # the synthetic plan's 11 samples as joint curves
    assert len(data["plan/joints/shoulder_pan_joint"]["Scalars:scalars"]) == 11


def test_the_recording_is_streamed_under_a_temporary_name_and_appears_whole_at_the_end(tmp_path):
    """A run killed mid-episode leaves no torn episode.rrd, only a temporary file the next run removes."""
    from fgs_viewer import plugin

    ctx, (scene, task, fc) = _context(tmp_path, {"rrd": "episode.rrd", "max_scene_points": 300, "candidate_points": 0, "images": False})
    plugin.fgs_after_stage(stage="representation", result=scene, context=ctx, elapsed_s=0.0)
    assert not (tmp_path / "episode.rrd").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".episode.rrd.") and ".tmp" in p.name]
    plugin.fgs_episode_finished(result=None, run_dir=ctx["run_dir"])
    assert (tmp_path / "episode.rrd").is_file() and "world/scene" in " ".join(read_rrd(str(tmp_path / "episode.rrd")))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episode.rrd"]


def test_log_none_writes_nothing_and_bad_settings_are_one_line_errors(tmp_path):
    from fgs_viewer import rerun_log

    ctx, (scene, task, fc) = _context(tmp_path, {})
    _stages(ctx, scene, task, fc)
    assert ctx["files"] == {} and os.listdir(tmp_path) == []
    with pytest.raises(ConfigError, match=r"log.rrd='/tmp/x.rrd': give a file name inside the run directory"):
        rerun_log.check(OmegaConf.create({"log": {"rrd": "/tmp/x.rrd"}}))
    with pytest.raises(ConfigError, match=r"log=rerun: unknown option\(s\) \['colour'\]"):
        rerun_log.check(OmegaConf.create({"log": {"rrd": "a.rrd", "colour": 1}}))


def test_without_the_sdk_log_rerun_names_the_extra(monkeypatch):
    from fgs_viewer import rerun_log

    monkeypatch.setitem(sys.modules, "rerun", None)  # what Python does when rerun-sdk is not installed
    with pytest.raises(ConfigError, match=r"log=rerun needs the rerun SDK: pip install 'forecast-gs\[rerun\]'"):
        rerun_log.check(OmegaConf.create({"log": {"rrd": "episode.rrd"}}))
    rerun_log.check(OmegaConf.create({"log": {}}))  # log=none needs nothing


def test_the_log_group_composes_with_its_two_options():
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import ConfigCompositionException
    from omegaconf.errors import ValidationError

    from fgs_core.registry import get_plugin_system, register_configs
    from fgs_viewer import rerun_log

    register_configs(get_plugin_system())
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
            assert rerun_log.settings(compose("config")) is None  # log=none, the default
            opts = rerun_log.settings(compose("config", overrides=["log=rerun", "log.max_scene_points=5000"]))
            assert opts.rrd == "episode.rrd" and opts.max_scene_points == 5000 and opts.images
            with pytest.raises((ValidationError, ConfigCompositionException)):
                compose("config", overrides=["log=rerun", "log.max_scene_points=many"])
            with pytest.raises(ConfigCompositionException, match="log/glog"):  # a misspelt option is refused
                compose("config", overrides=["log=glog"])
    finally:
        GlobalHydra.instance().clear()
