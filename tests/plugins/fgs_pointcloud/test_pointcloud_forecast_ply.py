"""``forecast.ply``: an episode with ``save_scene`` writes the chosen forecast (the scene with
the moved object at the planned candidate) beside ``scene.ply``, in the same point-cloud layout;
the project's reader and open3d both open it."""

import json

import numpy as np
import pytest

pytestmark = [pytest.mark.sim]


@pytest.fixture(scope="module")
def run(tmp_path_factory, composed_episode):
    run_dir = tmp_path_factory.mktemp("forecast_run")
    result = composed_episode(run_dir, ["representation=pointcloud", "save_images=false"])
    return run_dir, result


def test_the_forecast_ply_is_the_scene_with_the_object_at_the_executed_candidate(run):
    from fgs_core.geometry.ply import read_vertices

    run_dir, result = run
    assert result.plan is not None and result.plan.ok, result.error
    assert result.files["forecast_scene"] == "forecast.ply" and result.files["scene"] == "scene.ply"
    ep = json.loads((run_dir / "episode.json").read_text())
    assert ep["files"]["forecast_scene"] == "forecast.ply"
    scene, fc = read_vertices(run_dir / "scene.ply"), read_vertices(run_dir / "forecast.ply")
    assert list(fc.properties) == list(scene.properties) and fc.comments == scene.comments
    assert np.array_equal(fc.properties["instance"], scene.properties["instance"])
    assert np.array_equal(fc.properties["red"], scene.properties["red"])
    cand = result.forecast.candidates[result.forecast.selected]
    assert result.plan.candidate_index == result.forecast.selected
    ids = [o["id"] for o in result.scene["objects"]]
    moved = fc.properties["instance"] == ids.index(cand.object_id)
    xyz = lambda v: np.stack([v.properties[k] for k in "xyz"], axis=1).astype(float)  # noqa: E731
    a, b = xyz(scene), xyz(fc)
    T = np.asarray(cand.T, float)
    assert moved.sum() > 100
    assert np.allclose(b[moved], a[moved] @ T[:3, :3].T + T[:3, 3], atol=1e-5)
    assert np.array_equal(b[~moved], a[~moved])  # nothing else moved
    assert np.abs(b[moved] - a[moved]).max() > 0.02  # and the object did


def test_open3d_opens_the_forecast_ply(run):
    o3d = pytest.importorskip("open3d")
    from fgs_core.geometry.ply import read_vertices

    run_dir, _ = run
    pc = o3d.io.read_point_cloud(str(run_dir / "forecast.ply"))
    ours = read_vertices(run_dir / "forecast.ply")
    assert len(pc.points) == len(ours) > 1000
    assert np.allclose(np.asarray(pc.points), np.stack([ours.properties[k] for k in "xyz"], axis=1), atol=1e-6)
    assert pc.has_colors() and np.allclose(np.asarray(pc.colors)[:, 0] * 255, ours.properties["red"], atol=0.5)


def test_no_forecast_ply_without_save_scene(tmp_path, composed_episode):
    result = composed_episode(tmp_path, ["representation=pointcloud", "save_images=false", "save_scene=false"])
    assert result.plan is not None and result.plan.ok, result.error
    assert not (tmp_path / "forecast.ply").exists() and "forecast_scene" not in result.files
