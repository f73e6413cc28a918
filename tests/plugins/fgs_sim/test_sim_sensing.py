"""Cameras and sensor noise of the simulated world: calibration, depth and detection noise."""

from __future__ import annotations

import copy
import time

import numpy as np
import pytest

from fgs_sim.config import DepthNoiseConfig, DetectionNoiseConfig

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def clean_env(task_dicts, robot_dict):
    from fgs_sim.env import SimEnv

    env = SimEnv(task=copy.deepcopy(task_dicts["apple_to_bowl"]), robot=robot_dict, depth_noise=False, detection_noise=False)
    yield env
    env.close()


def test_projection_matches_rendered_depth(clean_env):
    env = clean_env
    obs = env.reset(0)
    apple = env.object_pose("apple")[:3, 3]
    for f in obs.frames:
        cam = f.camera
        (u, v), z = cam.project(apple[None])[0][0], cam.project(apple[None])[1][0]
        ui, vi = int(round(u)), int(round(v))
        det = {d.label: d for d in f.detections}
        assert "apple" in det, cam.name
        # the apple's centre projects into its mask, and the surface there is nearer than the
        # centre by less than the apple's radius
        assert det["apple"].mask[vi, ui]
        d = f.depth[vi, ui]
        assert 0.0 < z - d < 0.045, (cam.name, z, d)
        # back-projecting table pixels lands on the plane z = 0
        table = f.valid_depth() & ~np.any([dd.mask for dd in f.detections], axis=0)
        vs, us = np.nonzero(table)
        pick = np.linspace(0, len(vs) - 1, 200).astype(int)
        vs, us = vs[pick], us[pick]
        zz = f.depth[vs, us]
        K = cam.K
        pc = np.stack([(us - K[0, 2]) * zz / K[0, 0], (vs - K[1, 2]) * zz / K[1, 1], zz], axis=1)
        pw = pc @ cam.T_world_cam[:3, :3].T + cam.T_world_cam[:3, 3]
        on_table = pw[np.abs(pw[:, 0] - 0.35) < 0.6]  # the table top spans x in [-0.3, 1.0]
        on_table = on_table[np.abs(on_table[:, 2]) < 0.05]
        assert len(on_table) > 50
        # half a pixel of principal-point error would already give about 1.4 mm here
        assert np.median(np.abs(on_table[:, 2])) < 0.0005, cam.name


def test_cameras_are_calibrated_like_a_real_rig(clean_env):
    obs = clean_env.reset(0)
    assert len(obs.frames) == 3
    for f in obs.frames:
        T = f.camera.T_world_cam
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
        assert np.linalg.det(T[:3, :3]) > 0.999
        # OpenCV: the optical axis (z) points down towards the table, image y points down too
        assert T[2, 2] < 0 and T[2, 1] < 0
        assert f.rgb.shape == (240, 320, 3) and f.depth.dtype == np.float32
    assert obs.table_height == 0.0
    assert obs.robot.joint_names == tuple(clean_env.robot.arm_joints)


def test_depth_noise_statistics(task_dicts, robot_dict, clean_env):
    from fgs_sim.env import SimEnv
    from fgs_sim.sensing import apply_depth_noise

    ideal = clean_env.reset(0).frames[0].depth
    rng = np.random.default_rng(0)
    model = DepthNoiseConfig()
    fx = float(clean_env.cameras[0].K[0, 0])
    noisy = apply_depth_noise(ideal, rng, model, fx=fx)
    valid0 = ideal > 0
    valid1 = noisy > 0
    assert valid1.sum() < valid0.sum()  # holes and edge dropout
    both = valid0 & valid1
    err = noisy[both] - ideal[both]
    assert abs(float(np.median(err))) < 0.001  # unbiased
    # noise grows with depth (quadratic model): compare near and far pixels on smooth regions
    from scipy import ndimage

    smooth = both & (ndimage.maximum_filter(ideal, 5) - ndimage.minimum_filter(ideal, 5) < 0.01)
    near = smooth & (ideal < np.quantile(ideal[smooth], 0.2))
    far = smooth & (ideal > np.quantile(ideal[smooth], 0.8))
    s_near, s_far = np.std(noisy[near] - ideal[near]), np.std(noisy[far] - ideal[far])
    assert s_far > s_near > 0.0005
    # dropout concentrates at depth discontinuities
    edges = (ndimage.maximum_filter(ideal, 3) - ndimage.minimum_filter(ideal, 3)) > model.edge_threshold_m
    edges &= valid0
    interior = valid0 & ~ndimage.binary_dilation(edges, iterations=3)
    miss_edge = 1.0 - valid1[edges].mean()
    miss_interior = 1.0 - valid1[interior].mean()
    assert miss_edge > 0.3 and miss_interior < 0.05 and miss_edge > 5 * miss_interior
    # projector shadows fall on the background left of nearer surfaces (projector at +u)
    quiet = DepthNoiseConfig(lateral_sigma_px=0, sigma_base_m=0, sigma_quad_m=0, edge_dropout_prob=0, hole_rate=0, pixel_dropout_prob=0)
    inrange = valid0 & (ideal >= quiet.min_range_m) & (ideal <= quiet.max_range_m)
    shadowed = (apply_depth_noise(ideal, np.random.default_rng(0), quiet, fx=fx) == 0) & inrange
    assert shadowed.sum() > 20
    vs, us = np.nonzero(shadowed)

    def nearer_within(sign: int) -> np.ndarray:
        hit = np.zeros(len(vs), dtype=bool)
        for k in range(1, quiet.max_shadow_px + 1):
            u2 = np.clip(us + sign * k, 0, ideal.shape[1] - 1)
            z2 = ideal[vs, u2]
            hit |= (z2 > 0) & (z2 < ideal[vs, us] - 0.005)
        return hit

    assert nearer_within(+1).mean() > 0.95  # every shadow has a nearer surface to its right
    assert nearer_within(-1).mean() < nearer_within(+1).mean()
    # the env applies it by default and not with depth_noise=false
    with SimEnv(task=copy.deepcopy(task_dicts["apple_to_bowl"]), robot=robot_dict) as env:
        d_on = env.reset(0).frames[0].depth
    assert not np.array_equal(d_on, ideal)
    np.testing.assert_array_equal(clean_env.reset(0).frames[0].depth, ideal)
    assert (d_on == 0).sum() > (ideal == 0).sum()


def test_detection_noise_model():
    from fgs_sim.sensing import noisy_detections

    H, W = 40, 50
    masks = []
    for k, lab in enumerate(["apple", "bowl", "cup"]):
        m = np.zeros((H, W), bool)
        m[5 + 10 * k : 12 + 10 * k, 10:30] = True
        masks.append((m, lab))
    vocab = ["apple", "bowl", "cup", "lemon"]
    rng = np.random.default_rng(0)
    exact = noisy_detections(masks, vocab, rng, DetectionNoiseConfig(), enabled=False)
    assert [d.label for d in exact] == ["apple", "bowl", "cup"]
    assert all(np.array_equal(d.mask, m) for d, (m, _) in zip(exact, masks))
    none = noisy_detections(masks, vocab, rng, DetectionNoiseConfig(miss_prob=1.0))
    assert none == ()
    wrong = noisy_detections(masks, vocab, rng, DetectionNoiseConfig(miss_prob=0.0, wrong_label_prob=1.0, max_mask_morph_px=0))
    assert len(wrong) == 3
    for d in wrong:
        truth = next(lab for m, lab in masks if np.array_equal(m, d.mask))
        assert d.label != truth and d.label in vocab
    morph = noisy_detections(masks * 20, vocab, rng, DetectionNoiseConfig(miss_prob=0.0, wrong_label_prob=0.0, max_mask_morph_px=2))
    sizes = {int(d.mask.sum()) for d in morph}
    assert min(sizes) < 140 < max(sizes)  # eroded and dilated versions of the 7x20 masks
    # seeded: same rng seed, same detections
    a = noisy_detections(masks, vocab, np.random.default_rng(5), DetectionNoiseConfig(miss_prob=0.3, wrong_label_prob=0.3))
    b = noisy_detections(masks, vocab, np.random.default_rng(5), DetectionNoiseConfig(miss_prob=0.3, wrong_label_prob=0.3))
    assert [d.label for d in a] == [d.label for d in b] and [d.confidence for d in a] == [d.confidence for d in b]


def test_detections_come_from_the_simulator_masks(clean_env):
    obs = clean_env.reset(2)
    for f in obs.frames:
        labels = sorted(d.label for d in f.detections)
        assert set(labels) <= set(clean_env.task.vocabulary)
        for d in f.detections:
            assert d.mask.shape == f.depth.shape and d.mask.dtype == bool and d.mask.any()
            assert d.confidence == 1.0
    assert "synonyms" in obs.metadata and "apple" in obs.metadata["vocabulary"]


def test_capture_of_all_cameras_is_fast(apple_env):
    apple_env.reset(0)
    t = time.perf_counter()
    for _ in range(3):
        apple_env._observe()
    per = (time.perf_counter() - t) / 3
    # 0.5 s is the target on an idle machine; allow for a busy test machine
    assert per < 1.5, per


def test_calibration_error_changes_only_the_reported_pose(task_dicts, robot_dict, clean_env):
    from fgs_sim.env import SimEnv

    exact = clean_env.reset(0)
    with SimEnv(
        task=copy.deepcopy(task_dicts["apple_to_bowl"]), robot=robot_dict, depth_noise=False, detection_noise=False,
        calibration_noise_m=0.005, calibration_noise_deg=0.5,
    ) as env:
        a = env.reset(0)
        b = env.reset(0)
    for fe, fa, fb in zip(exact.frames, a.frames, b.frames):
        np.testing.assert_array_equal(fe.depth, fa.depth)  # rendered from the true pose
        d = np.linalg.norm(fa.camera.T_world_cam[:3, 3] - fe.camera.T_world_cam[:3, 3])
        assert 1e-4 < d < 0.03
        np.testing.assert_array_equal(fa.camera.T_world_cam, fb.camera.T_world_cam)  # seeded
        R = fa.camera.T_world_cam[:3, :3]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)


def test_env_sim_miscalibrated_is_the_simulator_with_calibration_error():
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from fgs_core.registry import build_plugin_system, register_configs

    register_configs(build_plugin_system(extra_modules=["fgs_sim.plugin"]))
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
            plain = compose("config", overrides=[])
            off = compose("config", overrides=["env=sim_miscalibrated", "env.num_cameras=4"])
    finally:
        GlobalHydra.instance().clear()
    assert off.env._target_ == plain.env._target_ == "fgs_sim.env.SimEnv"
    assert (plain.env.calibration_noise_m, plain.env.calibration_noise_deg) == (0.0, 0.0)
    assert (off.env.calibration_noise_m, off.env.calibration_noise_deg) == (0.002, 0.2)
    assert off.env.num_cameras == 4  # the simulator's other fields are there to override
    assert off.env.depth_noise and off.env.detection_noise


def test_env_sim_hard_adds_detection_errors_to_a_worse_calibration():
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from fgs_core.registry import build_plugin_system, register_configs
    from fgs_sim.config import DetectionNoiseConfig

    register_configs(build_plugin_system(extra_modules=["fgs_sim.plugin"]))
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="fgs_conf", version_base="1.3"):
            hard = compose("config", overrides=["env=sim_hard"])
    finally:
        GlobalHydra.instance().clear()
    default = DetectionNoiseConfig()
    assert hard.env._target_ == "fgs_sim.env.SimEnv"
    assert (hard.env.calibration_noise_m, hard.env.calibration_noise_deg) == (0.005, 0.5)
    noise = hard.env.detection_noise_model
    assert noise.miss_prob > default.miss_prob and noise.wrong_label_prob > default.wrong_label_prob
    assert noise.max_mask_morph_px > default.max_mask_morph_px
    assert noise.min_visible_px == default.min_visible_px  # the fields it does not set keep their defaults
    assert hard.env.depth_noise and hard.env.detection_noise
