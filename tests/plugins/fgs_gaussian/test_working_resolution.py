"""The fit adapts to its input: a working resolution from the pixel count, and a Gaussian
budget split between the objects, the table and the background by the pixels each covers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fgs_core.types import Detection
from fgs_gaussian import synthetic
from fgs_gaussian.fit import budget_split, downscale_depth, downscale_features, downscale_frame, working_scale


def _obs(width, height, n):
    return synthetic.render_observation(synthetic.make_scene(seed=1), synthetic.default_cameras(width, height, n))


@pytest.mark.parametrize("size,n,fit_pixels,expect", [
    ((320, 240), 4, 320000, 1),  # env=sim's rig stays whole
    ((1280, 720), 1, 320000, 2),  # one HD camera: 640x360
    ((1280, 720), 4, 320000, 4),
    ((1280, 720), 1, 0, 1),  # 0: full resolution
    ((640, 480), 1, 307200, 1),  # exactly the budget
])
def test_the_working_scale_is_the_smallest_that_fits_the_pixel_budget(size, n, fit_pixels, expect):
    cams = synthetic.default_cameras(*size, n)
    obs = type("O", (), {"frames": [type("F", (), {"camera": c})() for c in cams]})()
    s = working_scale(obs, fit_pixels)
    assert s == expect
    if fit_pixels:
        assert n * (size[0] // s) * (size[1] // s) <= fit_pixels
        assert s == 1 or n * (size[0] // (s - 1)) * (size[1] // (s - 1)) > fit_pixels


def test_a_downscaled_frame_sees_the_same_surfaces_from_the_same_place():
    obs = _obs(256, 192, 1)
    f = obs.frames[0]
    mask = np.zeros(f.depth.shape, bool)
    mask[40:120, 60:200] = True
    f = dataclasses.replace(f, detections=(Detection(mask=mask, label="thing"),))
    for s in (2, 3, 4):
        g = downscale_frame(f, s)
        assert (g.camera.width, g.camera.height) == (256 // s, 192 // s) == g.depth.shape[::-1] == g.rgb.shape[1::-1]
        assert np.array_equal(g.camera.T_world_cam, f.camera.T_world_cam)
        # pixel (u', v') looks along the ray of the centre of its block, u = s u' + (s - 1) / 2
        uv = np.array([[0, 0], [5, 7], [g.camera.width - 1, g.camera.height - 1]], float)
        r_small = (np.linalg.inv(g.camera.K) @ np.c_[uv, np.ones(3)].T).T
        r_full = (np.linalg.inv(f.camera.K) @ np.c_[s * uv + (s - 1) / 2.0, np.ones(3)].T).T
        assert np.allclose(r_small, r_full, atol=1e-9)
        # each depth is one of its block's samples (never one in between two surfaces)
        H, W = g.depth.shape
        blocks = np.asarray(f.depth)[: H * s, : W * s].reshape(H, s, W, s).transpose(0, 2, 1, 3).reshape(H, W, -1)
        ok = g.depth > 0
        assert np.all(np.any(np.isclose(blocks[ok], g.depth[ok][:, None]), axis=1))
        m = g.detections[0].mask
        assert abs(m.sum() * s * s - mask.sum()) <= 0.02 * mask.sum() and m.shape == g.depth.shape
        # the colour is the block mean
        assert abs(float(g.rgb.mean()) - float(np.asarray(f.rgb)[: 192 // s * s, : 256 // s * s].mean())) < 0.6


def test_downscaled_depth_never_invents_a_depth_between_two_surfaces():
    d = np.zeros((4, 6), np.float32)
    d[:, :3] = 0.5  # near
    d[:, 3:] = 0.9  # far
    d[0, 0] = np.nan
    d[2:, 4:] = 0.0  # missing
    out = downscale_depth(d, 2)
    assert out.shape == (2, 3)
    assert all(np.isclose(v, [0.0, 0.5, 0.9]).any() for v in out.ravel())
    assert out[0, 0] == 0.5 and out[1, 2] == 0.0  # 3 of 4 valid: kept; none valid: missing
    mixed = np.array([[0.5, 0.9], [0.9, 0.5]], np.float32)
    assert np.isclose(downscale_depth(mixed, 2)[0, 0], [0.5, 0.9]).any()
    half = np.array([[0.5, 0.0], [0.0, 0.6]], np.float32)
    assert downscale_depth(half, 2)[0, 0] == 0.5  # half valid: kept (the lower median)
    quarter = np.array([[0.5, 0.0], [0.0, 0.0]], np.float32)
    assert downscale_depth(quarter, 2)[0, 0] == 0.0  # too little depth: missing


def test_features_are_picked_not_mixed():
    from fgs_core.types import FeatureMap

    f = np.zeros((8, 8, 2), np.float32)
    f[:, :4, 0] = 1.0
    f[:, 4:, 1] = 1.0
    g = downscale_features(FeatureMap(features=f, vocabulary=("a", "b"), text_embeddings=np.eye(2, dtype=np.float32)), 4)
    assert g.features.shape == (2, 2, 2) and set(np.unique(g.features)) == {0.0, 1.0}


def test_the_budget_keeps_everything_that_fits_and_starves_no_class():
    # everything fits: everything is kept (env=sim's 320x240 rig)
    assert budget_split(30000, {"objects": 4852, "workspace": 7836, "outside": 49199},
                        {"objects": 4785, "workspace": 7551, "outside": 28027}) == {"objects": 4785, "workspace": 7551, "outside": 17664}
    # a 1280x720 view at full resolution: the objects alone have more candidates than the budget
    pixels = {"objects": 14430, "workspace": 18528, "outside": 163244}
    counts = {"objects": 13146, "workspace": 17236, "outside": 70776}
    q = budget_split(30000, pixels, counts)
    assert sum(q.values()) <= 30000 and all(q[k] <= counts[k] for k in q)
    assert min(q.values()) >= 4000  # the table and the background keep thousands, not zero
    share = {k: 30000 * pixels[k] * (1 / 3 if k == "outside" else 1) / (14430 + 18528 + 163244 / 3) for k in pixels}
    assert all(q[k] >= int(share[k]) for k in q)
    # what a class leaves unused goes to the others
    q = budget_split(1000, {"objects": 500, "workspace": 500, "outside": 0}, {"objects": 100, "workspace": 5000, "outside": 0})
    assert q == {"objects": 100, "workspace": 900, "outside": 0}


def test_one_hd_view_fits_at_its_working_resolution_as_well_as_at_full_size(small_cfg):
    from fgs_gaussian.representation import GaussianRepresentation

    obs = _obs(1280, 720, 1)
    cam = obs.frames[0].camera
    valid = np.isfinite(obs.frames[0].depth) & (obs.frames[0].depth > 0)
    # without the environment map: it keeps each view's residual at the fit's resolution, so a
    # full-resolution fit would win on PSNR by memorising the background, not by its Gaussians
    cfg = dict(small_cfg, init_stride=2, max_gaussians=8000, iterations=10, prune_floaters=False)
    got = {}
    for fit_pixels in (120000, 0):
        rep = GaussianRepresentation(**cfg, fit_pixels=fit_pixels)
        scene = rep.build(obs)
        r = scene.render(cam)
        assert r.rgb.shape[:2] == (720, 1280)  # renders at the camera's full size
        got[fit_pixels] = (rep.last_model.info, float((r.depth > 0)[valid].mean()), synthetic.psnr(scene, obs))
    info, covered, psnr = got[120000]
    assert info["fit_scale"] == 3 and info["fit_size"] == [426, 240]
    assert got[0][0]["fit_scale"] == 1 and got[0][0]["fit_size"] == [1280, 720]
    b = info["budget"]
    assert sum(b.values()) <= 8000 and min(b["objects"], b["workspace"]) > 500
    # a ninth of the pixels to fit, and no loss: the surfaces are covered and the colours match
    assert covered >= got[0][1] - 0.005 and psnr >= got[0][2] - 0.5, (got[120000][1:], got[0][1:])


def test_fit_pixels_is_checked():
    from fgs_core.errors import ConfigError
    from fgs_gaussian.representation import GaussianRepresentation

    with pytest.raises(ConfigError, match="fit_pixels must be >= 0"):
        GaussianRepresentation(fit_pixels=-1)
