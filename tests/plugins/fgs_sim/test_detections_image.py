"""``detections.png``: a real cheap episode with the masks withheld draws each view's instances
in distinct colours where the simulator's true masks are; the table outline and the dropped
points are drawn where they project."""

from __future__ import annotations

import copy
import json
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.sim

_ALPHA = 0.6


def _dimmed(rgb):
    return 0.55 * np.asarray(rgb, float) + 0.45 * 127.5


def test_a_masks_withheld_episode_writes_detections_png_with_a_colour_per_instance(tmp_path, task_dicts, robot_dict):
    from PIL import Image

    from fgs_core.app.detection_image import PALETTE
    from fgs_sim.env import SimEnv

    run = tmp_path / "run"
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "run", f"hydra.run.dir={run}", "env=sim_nomask", "representation=pointcloud",
                          "save_scene=false", "num_candidates=8"], capture_output=True, text=True, timeout=600)
    ep = json.loads((run / "episode.json").read_text())
    assert ep["files"].get("detections") == "detections.png", (ep["files"], out.stderr[-2000:])
    sheet = np.asarray(Image.open(run / "detections.png").convert("RGB")).astype(float)
    # the same scene with the simulator's true masks, to know where each object is
    env = SimEnv(task=copy.deepcopy(task_dicts["apple_to_bowl"]), robot=robot_dict, provide_masks=True)
    try:
        obs = env.reset(0)
    finally:
        env.close()
    H, W = obs.frames[0].rgb.shape[:2]
    head = 16
    from scipy import ndimage

    for fi, frame in enumerate(obs.frames):
        x0, y0 = (fi % 3) * W, (fi // 3) * (H + head) + head
        tile = sheet[y0:y0 + H, x0:x0 + W]
        dim = _dimmed(frame.rgb)
        colours = []
        for d in frame.detections:
            core = ndimage.binary_erosion(np.asarray(d.mask, bool), iterations=2)
            if core.sum() < 30:
                continue
            # a masked pixel is (1 - a) * the dimmed image + a * its instance's colour: which colour
            # explains each pixel (a label box or its line may cover a few)
            pred = (1 - _ALPHA) * dim[core][:, None, :] + _ALPHA * PALETTE[None].astype(float)
            err = np.abs(tile[core][:, None, :] - pred).max(axis=2)
            best = err.argmin(axis=1)
            k = int(np.bincount(best).argmax())
            share = float(np.mean((best == k) & (err[:, k] < 12)))
            assert share > 0.7, (frame.camera.name, d.label, share)
            colours.append(k)
        assert len(colours) >= 3 and len(set(colours)) == len(colours), (frame.camera.name, colours)  # distinct colours
        table = np.ones((H, W), bool)
        for d in frame.detections:
            table &= ~ndimage.binary_dilation(np.asarray(d.mask, bool), iterations=25)
        table[: H // 3] = False  # off the robot and the far wall
        # where no instance is, the image is only dimmed: no instance colour there
        assert np.median(np.abs(tile[table] - dim[table]).max(axis=1)) < 4


def test_the_table_outline_and_the_dropped_points_are_drawn_where_they_project(tmp_path):
    from PIL import Image

    from fgs_core.app.detection_image import DROPPED_RGB, TABLE_RGB, render_detections
    from fgs_core.testing.frames import make_observation

    obs, _ = make_observation()
    poly = [[0.3, -0.25], [0.75, -0.25], [0.75, 0.25], [0.3, 0.25]]
    dropped = np.array([[0.85, y, 0.1] for y in np.linspace(-0.1, 0.1, 9)])
    geometry = {"table": {"point": [0.5, 0.0, 0.0], "normal": [0.0, 0.0, 1.0], "polygon": poly}, "dropped_points": dropped}
    path = str(tmp_path / "detections.png")
    render_detections(obs, path, geometry=geometry, columns=4)
    sheet = np.asarray(Image.open(path).convert("RGB")).astype(int)
    cam = obs.frames[0].camera
    H, W = 240, 320
    tile = sheet[16:16 + H, 0:W]
    corners = np.array([[x, y, 0.0] for x, y in poly])
    uv, _ = cam.project((corners[0] + corners[1]) / 2)  # the middle of the near edge
    u, v = (int(round(q)) for q in uv[0])
    near = tile[max(v - 2, 0):v + 3, max(u - 2, 0):u + 3].reshape(-1, 3)
    assert (np.abs(near - TABLE_RGB).max(axis=1) < 10).any(), near
    uv, _ = cam.project(dropped)
    hits = 0
    for u, v in uv:
        u, v = int(round(u)), int(round(v))
        if 0 <= u < W and 0 <= v < H:
            hits += int((np.abs(tile[v - 1:v + 2, u - 1:u + 2].reshape(-1, 3) - DROPPED_RGB).max(axis=1) < 10).any())
    assert hits >= 5
    # without them: masks only, nothing yellow
    render_detections(obs, path, geometry={}, columns=4)
    plain = np.asarray(Image.open(path).convert("RGB")).astype(int)
    assert not (np.abs(plain - TABLE_RGB).max(axis=2) < 10).any()
