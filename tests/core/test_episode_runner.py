"""One episode runner (``fgs_core.app.pipeline.Episode``): the stage sequence is written once,
and ``fgs ground``, the planners' benchmark and the bench scripts run the same stages as
``fgs run`` up to the one they need."""

import json
import os
import subprocess
import sys

import pytest

from fgs_core.app.pipeline import STAGES, Episode, components_until

pytestmark = [pytest.mark.sim]


def _cfg(*overrides):
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from fgs_core.registry import get_plugin_system, register_configs

    register_configs(get_plugin_system())
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
        cfg = compose("config", overrides=["representation=pointcloud", *overrides])
    GlobalHydra.instance().clear()
    return cfg


def _fgs(*args, cwd):
    return subprocess.run([sys.executable, "-m", "fgs_core.app.cli", *args], capture_output=True, text=True, timeout=1200, cwd=cwd)


def test_a_partial_run_builds_only_its_stages_components_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = _cfg("env=sim_nomask")
    assert components_until(cfg, "grounding") == {"env", "labeller", "detector", "grounder", "features", "representation"}
    assert "planner" in components_until(_cfg("refine_cameras.enabled=true"), "observe")  # it places the arm's surface
    episode = Episode(cfg)
    result = episode.run(until="grounding")
    assert result.failure_reason is None, result.error
    assert episode.components.planner is None and episode.components.sampler is None
    # the maskless frames went through the detection stage, as in `fgs run`
    assert result.detection is not None and result.detection["detector"] == "geometric"
    assert all(f.detections for f in episode.observation.frames)
    assert episode.task is not None and episode.task.object_id in {o.id for o in episode.scene.objects}
    assert {s for s, t in result.timings_s.items() if t > 0} <= set(STAGES[: STAGES.index("grounding") + 1]) | {"total"}
    assert os.listdir(tmp_path) == []  # no run directory: no files, no episode.json
    with pytest.raises(ValueError, match="not a stage"):
        episode.run(until="forecasting")


@pytest.mark.slow
def test_fgs_ground_on_a_maskless_observation_gives_the_task_spec_of_fgs_run(tmp_path):
    common = ["env=sim_nomask", "representation=pointcloud", "task=sponge_to_tray", "seed=1"]
    run = _fgs("run", f"hydra.run.dir={tmp_path / 'run'}", "save_images=false", "save_scene=false", *common, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-3000:]
    episode = json.loads((tmp_path / "run" / "episode.json").read_text())
    assert episode["detection"]["frames"], "the capture had masks: nothing to compare"
    ground = _fgs("ground", episode["instruction"], *common, cwd=tmp_path)
    assert ground.returncode == 0, ground.stderr[-3000:]
    spec = json.loads(ground.stdout)
    objects = spec.pop("scene_objects")
    assert spec == episode["task_spec"]
    assert sorted(o["id"] for o in objects) == sorted(o["id"] for o in episode["scene"]["objects"])
    assert sorted(os.listdir(tmp_path)) == ["run"]  # fgs ground wrote nothing
