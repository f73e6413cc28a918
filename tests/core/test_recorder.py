"""The episode's files are written by a stage-hook plugin (fgs_core.app.recorder), so a recorder of
one's own slots in beside it, and blocking it writes nothing but episode.json."""

import json

import pytest

pytestmark = [pytest.mark.sim]


def test_a_recorder_plugin_finds_the_stage_files_and_adds_its_own(tmp_path, composed_episode):
    import recorder_plugin_fixture as rec

    from fgs_core.registry import build_plugin_system

    system = build_plugin_system(extra_modules=["recorder_plugin_fixture"])
    result = composed_episode(tmp_path, ["representation=pointcloud"], system=system)
    assert result.plan is not None and result.plan.ok, result.error
    for name in ("before.png", "scene.ply", "forecast.png", "after.png"):
        assert (tmp_path / name).stat().st_size > 100, name
    assert any(str(v).endswith(".csv") for v in result.files.values())
    # the built-in recorder runs first: each stage's file is there when other plugins see it
    assert "before" in rec.SEEN["observe"] and "scene" in rec.SEEN["representation"]
    assert "forecast" in rec.SEEN["planning"] and "after" in rec.SEEN["execution"]
    ep = json.loads((tmp_path / "episode.json").read_text())
    assert ep["files"]["stages"] == "stages.json" and (tmp_path / "stages.json").exists()


def test_blocking_the_built_in_recorder_leaves_only_the_record(tmp_path, composed_episode):
    from fgs_core.registry import build_plugin_system

    system = build_plugin_system()
    system.pm.set_blocked("fgs_core.app.recorder")
    result = composed_episode(tmp_path, ["representation=pointcloud"], system=system)
    assert result.plan is not None and result.plan.ok, result.error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episode.json"]
    assert result.files == {}
