"""``forecast.ply`` of a Gaussian scene: the recorder writes the chosen candidate's scene as a
standard 3DGS PLY, which the project's reader loads with the object moved and open3d opens."""

import numpy as np
import pytest

from fgs_core.types import Candidate, Forecast, Score


def test_the_recorder_writes_the_selected_forecast_as_a_3dgs_ply(small_built, tmp_path):
    from fgs_core.app import recorder
    from fgs_gaussian import ply

    obj = small_built.objects[0]
    T = np.eye(4)
    c, s = np.cos(0.7), np.sin(0.7)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = np.asarray(obj.centroid) - T[:3, :3] @ np.asarray(obj.centroid) + [0.06, -0.04, 0.0]
    cands = [Candidate(obj.id, np.eye(4)), Candidate(obj.id, T)]
    forecast = Forecast.rank(cands, [Score(1.0), Score(0.5)]).with_selection(1, "auto")
    context = {"run_dir": str(tmp_path), "files": {}, "config": {"save_scene": True, "save_images": False},
               "scene": small_built, "forecast": forecast}
    recorder.fgs_after_stage(stage="planning", result=None, context=context, elapsed_s=0.0)
    assert context["files"] == {"forecast_scene": "forecast.ply"}
    back = ply.load(str(tmp_path / "forecast.ply"))
    want = small_built.transform(obj.id, T).model
    assert len(back.model) == len(want) > len(small_built.model)  # with the Gaussians that fill the old place
    assert np.allclose(back.model.means, want.means, atol=1e-6) and np.allclose(back.model.quats, want.quats, atol=1e-6)
    idx = np.asarray(obj.indices)
    assert np.abs(back.model.means[idx] - small_built.model.means[idx]).max() > 0.03
    n = len(small_built.model)
    assert np.allclose(back.model.opacity_logits[:n], small_built.model.opacity_logits, atol=1e-6)
    o3d = pytest.importorskip("open3d")
    pc = o3d.io.read_point_cloud(str(tmp_path / "forecast.ply"))
    assert np.allclose(np.asarray(pc.points), want.means, atol=1e-6)
