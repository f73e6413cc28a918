"""What a moved object leaves behind (``fgs_gaussian.vacate``): its rim goes with it, and its
old place shows the surface around it instead of the background colour."""

import numpy as np

from fgs_core.types import Bounds, SceneObject
from fgs_gaussian.model import GaussianModel
from fgs_gaussian.scene import GaussianScene
from fgs_gaussian.synthetic import look_at

SH_C0 = 0.28209479177387814
TABLE, YELLOW = np.array([0.6, 0.45, 0.3]), np.array([0.95, 0.85, 0.1])


def _model():
    """A textured table of Gaussians with a hole where a yellow box stood (never seen), the box,
    and its rim: yellow Gaussians at table height around its base that no mask claimed."""
    rng = np.random.default_rng(0)
    s = 0.004
    g = np.stack(np.meshgrid(np.arange(0.3, 0.7, s), np.arange(-0.2, 0.2, s)), -1).reshape(-1, 2)
    box_lo, box_hi = np.array([0.46, -0.04]), np.array([0.54, 0.04])
    shadow = np.all((g >= box_lo - 0.002) & (g <= box_hi + [0.03, 0.002]), axis=1)  # under it, and the strip it hid
    g = g[~shadow]
    table = np.c_[g, np.zeros(len(g))]
    tcol = TABLE + rng.normal(0, 0.03, size=(len(g), 3))
    u = rng.uniform(size=(1500, 3))
    box = np.c_[box_lo + u[:, :2] * (box_hi - box_lo), 0.005 + u[:, 2] * 0.04]
    box[:300, 2] = 0.045  # its top
    th = np.linspace(0, 2 * np.pi, 80, endpoint=False)
    rim = np.c_[0.5 + 0.043 * np.sign(np.cos(th)) * np.minimum(1, np.abs(np.cos(th)) * 1.5),
                0.043 * np.sign(np.sin(th)) * np.minimum(1, np.abs(np.sin(th)) * 1.5), np.full(80, 0.002)]
    means = np.concatenate([table, box, rim]).astype(np.float32)
    cols = np.concatenate([tcol, np.tile(YELLOW, (len(box), 1)), np.tile(YELLOW, (80, 1))])
    n = len(means)
    scales = np.tile([s * 0.7, s * 0.7, 0.0005], (n, 1))
    scales[len(table):] = 0.003
    m = GaussianModel(means=means, quats=np.tile(np.float32([1, 0, 0, 0]), (n, 1)), log_scales=np.log(scales).astype(np.float32),
                      opacity_logits=np.full(n, 4.0, np.float32), f_dc=((cols - 0.5) / SH_C0).astype(np.float32))
    box_idx = np.arange(len(table), len(table) + len(box))
    rim_idx = np.arange(len(table) + len(box), n)
    return m, box_idx, rim_idx


def _scene(**kw):
    m, box_idx, rim_idx = _model()
    obj = SceneObject("box_0", "box", np.asarray(m.means[box_idx], float), m.colors[box_idx], box_idx)
    return GaussianScene(m, (obj,), None, Bounds(np.array([0.2, -0.3, -0.02]), np.array([0.8, 0.3, 0.3])),
                         background_color=(1.0, 1.0, 1.0), **kw), rim_idx


def _old_place(scene, cam):
    before = scene.render(cam)
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.15, 0.0]
    return before, T, np.asarray(before.instance == 0)


def test_the_rim_moves_with_the_object_and_the_hole_shows_the_table():
    scene, rim_idx = _scene(forecast_rim_m=0.015, forecast_fill=True)
    rim, fill = scene.vacated("box_0")
    assert set(rim_idx) <= set(rim) and len(rim) < len(rim_idx) + 20  # the yellow rim, hardly any table
    cam = look_at("c", [0.5, -0.35, 0.45], [0.5, 0.0, 0.0], 160, 120)
    before, T, old = _old_place(scene, cam)
    from scipy.ndimage import binary_dilation

    place = binary_dilation(old, iterations=3)
    moved = scene.transform("box_0", T)
    assert np.allclose(moved.model.means[rim_idx], scene.model.means[rim_idx] + T[:3, 3], atol=1e-6)
    assert len(moved.model) == len(scene.model) + len(fill["means"])
    after = moved.render(cam)
    px = after.rgb[place & (after.instance != 0)].astype(float) / 255
    assert len(px) > 200
    assert np.median(np.linalg.norm(px - TABLE, axis=1)) < 0.08  # the table's colour continued ...
    assert (px.min(axis=1) > 0.9).mean() < 0.02  # ... no background white showing ...
    assert (np.linalg.norm(px - YELLOW, axis=1) < 0.25).mean() < 0.01  # ... and no yellow outline


def test_without_it_the_outline_and_the_hole_stay():
    scene, rim_idx = _scene()  # a scene of another tool's file: off unless asked for
    cam = look_at("c", [0.5, -0.35, 0.45], [0.5, 0.0, 0.0], 160, 120)
    before, T, old = _old_place(scene, cam)
    from scipy.ndimage import binary_dilation

    place = binary_dilation(old, iterations=3)
    moved = scene.transform("box_0", T)
    assert len(moved.model) == len(scene.model)
    assert np.array_equal(moved.model.means[rim_idx], scene.model.means[rim_idx])
    px = moved.render(cam).rgb[place].astype(float) / 255
    assert (px.min(axis=1) > 0.9).mean() > 0.2  # the hole
    assert (np.linalg.norm(px - YELLOW, axis=1) < 0.25).mean() > 0.01  # the outline


def test_the_observed_scene_and_its_objects_are_unchanged():
    scene, _ = _scene(forecast_rim_m=0.015, forecast_fill=True)
    means = scene.model.means.copy()
    idx = scene.object("box_0").indices.copy()
    scene.transform("box_0", np.eye(4))
    assert np.array_equal(scene.model.means, means) and np.array_equal(scene.object("box_0").indices, idx)


def test_a_round_objects_old_place_is_filled_though_its_underside_was_never_seen():
    """A ball's lowest Gaussians are 2 cm above the table (its underside was never seen), and the
    table's Gaussians lie 2 mm under ``table_height``: the fill finds the surface around it."""
    rng = np.random.default_rng(1)
    s, r, c = 0.004, 0.035, np.array([0.5, 0.0])
    g = np.stack(np.meshgrid(np.arange(0.3, 0.7, s), np.arange(-0.2, 0.2, s)), -1).reshape(-1, 2)
    g = g[np.linalg.norm(g - c, axis=1) > r + 0.002]  # the table under the ball, never seen
    table = np.c_[g, np.full(len(g), -0.002)]
    d = rng.normal(size=(4000, 3))
    ball = c.tolist() + [r] + r * d / np.linalg.norm(d, axis=1, keepdims=True)
    ball = ball[ball[:, 2] >= 0.02][:1200]
    red = np.array([0.85, 0.1, 0.1])
    means = np.concatenate([table, ball]).astype(np.float32)
    cols = np.concatenate([TABLE + rng.normal(0, 0.03, size=(len(table), 3)), np.tile(red, (len(ball), 1))])
    n = len(means)
    scales = np.tile([s * 0.7, s * 0.7, 0.0005], (n, 1))
    scales[len(table):] = 0.003
    m = GaussianModel(means=means, quats=np.tile(np.float32([1, 0, 0, 0]), (n, 1)), log_scales=np.log(scales).astype(np.float32),
                      opacity_logits=np.full(n, 4.0, np.float32), f_dc=((cols - 0.5) / SH_C0).astype(np.float32))
    idx = np.arange(len(table), n)
    obj = SceneObject("apple_0", "apple", np.asarray(m.means[idx], float), m.colors[idx], idx)
    scene = GaussianScene(m, (obj,), None, Bounds(np.array([0.2, -0.3, -0.02]), np.array([0.8, 0.3, 0.3])),
                          background_color=(1.0, 1.0, 1.0), forecast_rim_m=0.015, forecast_fill=True)
    _, fill = scene.vacated("apple_0")
    assert fill is not None
    assert np.all(np.abs(fill["means"][:, 2] + 0.002) < 0.003)  # on the table, not at the ball's low end
    cam = look_at("c", [0.5, -0.35, 0.45], [0.5, 0.0, 0.0], 160, 120)
    before, T, old = _old_place(scene, cam)
    px = scene.transform("apple_0", T).render(cam).rgb[old].astype(float) / 255
    assert len(px) > 200
    assert np.median(np.linalg.norm(px - TABLE, axis=1)) < 0.08 and (px.min(axis=1) > 0.9).mean() < 0.02
