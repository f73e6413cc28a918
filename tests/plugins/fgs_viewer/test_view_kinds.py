"""``fgs view PATH`` on each kind it accepts, with files the project itself wrote: a run directory
of a real episode, its point-cloud ``scene.ply``, a capture folder and a nerfstudio dataset of
the simulator's observation, a 3DGS PLY of the Gaussian writer; and a one-line error for
anything else. ``--once`` loads everything and prints what would be shown; the served page is
fetched over HTTP."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import urllib.request

import numpy as np
import pytest

from fgs_core.geometry.points import backproject
from fgs_viewer.data import KINDS, ViewerError, from_path

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
SAMPLE = os.path.join(REPO, "docs", "examples", "sample_capture")


def fgs(*args, cwd=None):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.join(REPO, "plugins"), REPO, os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-c", "from fgs_core.app.cli import main; main()", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def _valid(obs) -> int:
    return sum(int(np.count_nonzero(f.valid_depth())) for f in obs.frames)


# ------------------------------------------------------------------ real files of the project

@pytest.mark.sim
@pytest.mark.slow
def test_a_real_run_directory_and_its_scene_ply(real_run):
    run_dir = real_run["run_dir"]
    ep = json.loads(open(os.path.join(run_dir, "episode.json")).read())
    view = from_path(run_dir)
    assert view.kind == "run" and len(view.candidates) == len(ep["candidates"]) and view.selected == ep["selected"]
    assert set(view.objects) == {o["id"] for o in ep["scene"]["objects"]}
    assert view.arm_path is not None  # the planned motion, through the robot's URDF
    assert from_path(os.path.join(run_dir, "episode.json")).source == view.source  # the record names its folder
    p = fgs("view", run_dir, "--once")
    assert p.returncode == 0, p.stderr
    assert f"run directory; instruction {ep['instruction']!r}" in p.stdout
    assert f"{len(ep['candidates'])} candidates, selected {ep['selected']}, plan ok" in p.stdout
    assert f"rerun recording: {os.path.join(run_dir, 'episode.rrd')}" in p.stdout

    ply = os.path.join(run_dir, "scene.ply")
    pv = from_path(ply)
    n = sum(len(o) for o in view.objects.values()) + len(view.background)
    assert pv.kind == "ply" and len(pv.objects) == len(ep["scene"]["objects"]) and pv.background is not None
    assert sum(len(o) for o in pv.objects.values()) + len(pv.background) == n
    p = fgs("view", ply, "--once")
    assert p.returncode == 0 and f"PLY file\n  point cloud, {n} points, {len(ep['scene']['objects'])} instances" in p.stdout


@pytest.mark.sim
@pytest.mark.slow
def test_a_capture_folder_of_the_simulators_observation(real_run):
    obs = real_run["observation"]
    view = from_path(real_run["capture"])
    assert view.kind == "capture" and view.instruction == real_run["result"].instruction
    assert [c.name for c in view.cameras] == [f.camera.name for f in obs.frames]
    for cam, f in zip(view.cameras, obs.frames):
        assert np.allclose(cam.K, f.camera.K) and np.allclose(cam.T_world_cam, f.camera.T_world_cam)
        assert cam.rgb.shape == f.rgb.shape and np.array_equal(cam.rgb, f.rgb)
    # every valid depth pixel (lossless npy depth), the detections' pixels as their objects
    shown = len(view.background) + sum(len(p) for p in view.objects.values())
    assert shown == _valid(obs)
    labels = {d.label for f in obs.frames for d in f.detections}
    assert labels and labels <= set(view.objects)
    assert all(k in labels or k.rsplit("_", 1)[0] in labels for k in view.objects)  # label, label_2, ...
    f0 = obs.frames[0]
    det = f0.detections[0]
    pts, _ = backproject(f0.depth, f0.camera, np.asarray(det.mask, bool))
    assert len(view.objects[det.label]) >= len(pts)  # all its pixels of cam0, and those of the other cameras
    p = fgs("view", real_run["capture"], "--once")
    assert p.returncode == 0, p.stderr
    cams = ", ".join(f"{f.camera.name} {f.camera.width}x{f.camera.height}" for f in obs.frames)
    assert f"capture folder; instruction {view.instruction!r}\n  {len(obs.frames)} cameras ({cams}), {shown} points" in p.stdout


@pytest.mark.sim
@pytest.mark.slow
def test_a_nerfstudio_dataset_of_the_simulators_observation(real_run):
    obs = real_run["observation"]
    folder = real_run["nerfstudio"]
    assert sorted(os.listdir(folder)) == ["depth", "images", "transforms.json"]
    for path in (folder, os.path.join(folder, "transforms.json")):
        view = from_path(path)
        assert view.kind == "nerfstudio" and len(view.cameras) == len(obs.frames)
        for cam, f in zip(view.cameras, obs.frames):  # the OpenGL camera poses of the file, back in OpenCV
            assert np.allclose(cam.T_world_cam, f.camera.T_world_cam, atol=1e-6)
        shown = len(view.background) + sum(len(p) for p in view.objects.values())
        assert abs(shown - _valid(obs)) <= 0.001 * _valid(obs)  # depth in 1 mm steps
        assert view.objects == {}  # nerfstudio carries no masks
    p = fgs("view", folder, "--once")
    assert p.returncode == 0 and "nerfstudio dataset" in p.stdout and f"{len(obs.frames)} cameras" in p.stdout


def test_a_3dgs_ply_of_the_gaussian_writer(tmp_path):
    pytest.importorskip("torch")
    from fgs_gaussian.model import GaussianModel
    from fgs_gaussian.ply import save

    obs_view = from_path(SAMPLE)  # real points and colours: the sample capture's
    pts, col = obs_view.background.points[::40], obs_view.background.colors[::40]
    n = len(pts)
    q = np.tile([0.9238795, 0.0, 0.0, 0.3826834], (n, 1))  # 45 degrees about z
    model = GaussianModel(means=pts.astype(np.float32), quats=q.astype(np.float32),
                          log_scales=np.log(np.tile([0.004, 0.002, 0.001], (n, 1))).astype(np.float32),
                          opacity_logits=np.full(n, 2.0, np.float32), f_dc=((col - 0.5) / 0.28209479177387814).astype(np.float32))
    path = str(tmp_path / "splat.ply")
    save(path, model)
    view = from_path(path)
    assert view.kind == "ply" and view.objects == {} and len(view.background) == n
    g = view.background
    assert np.allclose(g.points, pts, atol=1e-6) and np.allclose(g.colors, np.clip(col, 0, 1), atol=1e-5)
    assert np.allclose(g.opacities, 1 / (1 + np.exp(-2.0)), atol=1e-6)
    c = np.sqrt(0.5)
    R = np.array([[c, -c, 0], [c, c, 0], [0, 0, 1]])
    assert np.allclose(g.covariances[0], R @ np.diag([0.004, 0.002, 0.001]) ** 2 @ R.T, atol=1e-9)
    p = fgs("view", path, "--once")
    assert p.returncode == 0 and f"PLY file\n  3DGS layout, {n} Gaussians" in p.stdout


# ------------------------------------------------------------------ errors


def test_anything_else_is_a_one_line_error_that_lists_the_kinds(tmp_path):
    (tmp_path / "notes.txt").write_text("hello")
    (tmp_path / "empty").mkdir()
    (tmp_path / "unfinished" / ".hydra").mkdir(parents=True)
    (tmp_path / "torn").mkdir()
    (tmp_path / "torn" / "episode.json").write_text('{"task": ')
    (tmp_path / "bad_capture").mkdir()
    (tmp_path / "bad_capture" / "capture.json").write_text('{"format": "fgs-capture", "version": 1, "cameras": []}')
    for name, expected in (("notes.txt", "is none of the kinds fgs view knows"), ("empty", "is none of the kinds fgs view knows"),
                           ("missing", "does not exist")):
        with pytest.raises(ViewerError, match=expected) as err:
            from_path(str(tmp_path / name))
        assert all(k in str(err.value) for k in KINDS)
        p = fgs("view", str(tmp_path / name), "--once")
        assert p.returncode == 2 and "Traceback" not in p.stderr
        assert len(p.stderr.strip().splitlines()) == 1 and expected in p.stderr and "a nerfstudio dataset" in p.stderr
    p = fgs("view", str(tmp_path / "unfinished"), "--once")
    assert p.returncode == 2 and "run directory without episode.json" in p.stderr and "Traceback" not in p.stderr
    p = fgs("view", str(tmp_path / "torn"), "--once")
    assert p.returncode == 2 and "cannot be read as JSON" in p.stderr and "Traceback" not in p.stderr
    # a capture folder that is one but malformed: the loader's own message
    p = fgs("view", str(tmp_path / "bad_capture"), "--once")
    assert p.returncode == 2 and "capture.json" in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_the_sample_capture_in_the_docs():
    p = fgs("view", SAMPLE, "--once")
    assert p.returncode == 0, p.stderr
    assert "capture folder; instruction 'put the apple into the bowl'" in p.stdout
    assert "3 cameras (cam0 320x240, cam1 320x240, cam2 320x240)" in p.stdout and "detections: apple, bowl, cup, lemon" in p.stdout


# ------------------------------------------------------------------ served


def test_a_capture_is_served_with_its_cameras():
    pytest.importorskip("viser")
    from fgs_viewer.app import ForecastViewer

    view = from_path(SAMPLE)
    viewer = ForecastViewer(port=0)
    try:
        viewer.show(view)
        names = {h.name for h in viewer._nodes}
        assert {"/cameras/cam0", "/cameras/cam1", "/cameras/cam2", "/scene/background"} <= names
        assert {f"/scene/objects/{k}" for k in view.objects} <= names
        with urllib.request.urlopen(viewer.url, timeout=30) as r:
            assert r.status == 200 and b"<html" in r.read(2000).lower()
    finally:
        viewer.close()


@pytest.mark.parametrize("episode, says", [
    ({"scene": [1], "candidates": 5}, "'scene' is"),
    ([1, 2], "not an episode record"),
    ({"candidates": [{"index": "x", "transform": []}]}, "not an episode record fgs run wrote (ValueError"),
    ({"candidates": [{"rank": 1}]}, "not an episode record fgs run wrote (KeyError"),
])
def test_an_episode_json_that_is_no_record_is_one_viewer_error(tmp_path, episode, says):
    (tmp_path / "episode.json").write_text(json.dumps(episode))
    with pytest.raises(ViewerError) as err:
        from_path(str(tmp_path))
    assert says in str(err.value) and "\n" not in str(err.value), str(err.value)
