"""Fitting: input validation before any optimisation, quality with and without depth."""

import dataclasses

import numpy as np
import pytest

from fgs_core.errors import ConfigError, ObservationError
from fgs_core.types import FeatureMap
from fgs_gaussian.synthetic import depth_error_on_objects, psnr


def _with_frame(obs, i, **changes):
    frames = list(obs.frames)
    frames[i] = dataclasses.replace(frames[i], **changes)
    return dataclasses.replace(obs, frames=tuple(frames))


@pytest.fixture(scope="module")
def rep(small_cfg):
    from fgs_gaussian.representation import GaussianRepresentation

    return GaussianRepresentation(**small_cfg)


def test_mismatched_frame_size_names_the_frame(rep, small_observation):
    f = small_observation.frames[1]
    bad = _with_frame(small_observation, 1, depth=f.depth[:-4])
    with pytest.raises(ObservationError, match=r"frame 1 \(cam1\): depth"):
        rep.build(bad)


def test_camera_size_mismatch(rep, small_observation):
    f = small_observation.frames[0]
    cam = dataclasses.replace(f.camera, width=f.camera.width + 1)
    with pytest.raises(ObservationError, match="frame 0 .*camera says"):
        rep.build(_with_frame(small_observation, 0, camera=cam))


def test_depth_in_millimetres(rep, small_observation):
    f = small_observation.frames[2]
    with pytest.raises(ObservationError, match="frame 2 .*millimetres"):
        rep.build(_with_frame(small_observation, 2, depth=f.depth * 1000.0))


def test_all_nan_depth(rep, small_observation):
    f = small_observation.frames[3]
    with pytest.raises(ObservationError, match="frame 3 .*every depth pixel is missing"):
        rep.build(_with_frame(small_observation, 3, depth=np.full_like(f.depth, np.nan)))


def test_non_orthonormal_rotation(rep, small_observation):
    f = small_observation.frames[0]
    T = np.array(f.camera.T_world_cam, copy=True)
    T[:3, :3] *= 1.1
    with pytest.raises(ObservationError, match="frame 0 .*not orthonormal"):
        rep.build(_with_frame(small_observation, 0, camera=dataclasses.replace(f.camera, T_world_cam=T)))


def test_empty_feature_vocabulary(rep, small_observation):
    feats = [FeatureMap(np.zeros(f.depth.shape + (4,), np.float32), (), np.zeros((0, 4), np.float32)) for f in small_observation.frames]
    with pytest.raises(ObservationError, match="frame 0 .*vocabulary is empty"):
        rep.build(small_observation, feats)


def test_bad_config_is_a_config_error():
    from fgs_gaussian.representation import GaussianRepresentation

    with pytest.raises(ConfigError, match="backend='vulkan' is not valid"):
        GaussianRepresentation(backend="vulkan")
    with pytest.raises(ConfigError, match="unknown option"):
        GaussianRepresentation(iteratons=3)


def test_missing_depth_is_masked_not_zero(small_observation):
    """Init back-projects only valid pixels: punching holes in the depth adds no Gaussian at
    the camera centre or at depth 0."""
    from fgs_gaussian.fit import init_from_depth

    f = small_observation.frames[0]
    d = f.depth.copy()
    d[::3] = np.nan
    d[1::3] = 0.0
    obs = _with_frame(small_observation, 0, depth=d)
    P, C, S, src, normals = init_from_depth(obs, 1, 0.0, 10**9, np.random.default_rng(0))
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    from0 = src[:, 0] == 0
    assert from0.sum() == int((np.isfinite(d) & (d > 0)).sum())
    cam_centre = f.camera.T_world_cam[:3, 3]
    assert np.linalg.norm(P[from0] - cam_centre, axis=1).min() > 0.2


def test_fit_reproduces_the_views_and_depth(small_built, small_observation):
    info = small_built.model.info
    assert info["loss_last"] < info["loss_first"]
    assert psnr(small_built, small_observation) > 28.0
    assert depth_error_on_objects(small_built, small_observation) < 0.005


def test_without_depth_runs_and_is_worse(small_built, small_observation, small_cfg):
    from fgs_gaussian.representation import GaussianRepresentation

    rep = GaussianRepresentation(**{**small_cfg, "depth_supervision": False, "random_init_points": 4000, "densify": True,
                                    "densify_from": 5, "densify_until": 12, "densify_every": 5})
    # depth is not used at all: even all-NaN depth is accepted
    frames = tuple(dataclasses.replace(f, depth=np.full_like(f.depth, np.nan)) for f in small_observation.frames)
    s = rep.build(dataclasses.replace(small_observation, frames=frames))
    assert s.model.info["depth_supervision"] is False
    assert psnr(s, small_observation) < psnr(small_built, small_observation) - 3.0
    assert depth_error_on_objects(s, small_observation) > 2 * depth_error_on_objects(small_built, small_observation)
