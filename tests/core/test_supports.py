"""fgs_core.geometry.supports: what an object's points say it offers (container, flat top, none, unknown).

Points come from exactly ray-cast depth views with noise (``fgs_core.testing.frames``, so a
view sees what it would: the top and the side faces towards it, not the underside), or, for the
shapes the ray caster lacks (an open box, a tray, a cup, a tool lying on its side), from their
sampled surfaces with noise."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_core.geometry.points import backproject
from fgs_core.geometry.polygons import points_in_polygon
from fgs_core.geometry.supports import estimate_supports
from fgs_core.testing.frames import Shape, default_cameras, render_frame
from fgs_core.testing.scenes import look_at_camera

TALL_BOX = Shape("box", "box", (0.55, 0.05, 0.105), (0.16, 0.06, 0.21), (0.8, 0.2, 0.1))  # a cracker box standing
LYING_BOX = Shape("box", "box", (0.55, 0.05, 0.03), (0.21, 0.16, 0.06), (0.8, 0.2, 0.1))
APPLE = Shape("sphere", "apple", (0.45, -0.15, 0.04), (0.04,), (0.85, 0.1, 0.1))
BOWL = Shape("bowl", "bowl", (0.58, -0.1, 0.0), (0.09, 0.055), (0.2, 0.4, 0.85))
ONE_CAMERA = [look_at_camera("front", [1.3, 0.1, 0.7], [0.5, 0.0, 0.02], width=320, height=240, fov_deg=50)]


def _seen(shapes, index, cameras=None, noise=0.003, seed=0):
    """World points of shape ``index`` over the views (depth noise ``noise * depth**2``)."""
    rng = np.random.default_rng(seed)
    out = []
    for cam in cameras or default_cameras():
        _, depth, inst = render_frame(shapes, cam, rng, depth_noise=noise, dropout=0.01)
        depth = np.nan_to_num(depth, nan=0.0)
        out.append(backproject(depth, cam, inst == index)[0])
    return np.concatenate(out)


def _noisy(pts, rng, sigma=0.0015):
    return pts + rng.normal(scale=sigma, size=pts.shape)


def _open_box(rng, size=(0.26, 0.2, 0.07), wall=0.005, n=6000):
    """An open box's floor and walls (inside and out) on the table, centred at (0.5, 0)."""
    sx, sy, sz = size
    floor = np.c_[rng.uniform(-sx / 2 + wall, sx / 2 - wall, n), rng.uniform(-sy / 2 + wall, sy / 2 - wall, n), np.full(n, wall)]
    walls = []
    for sign in (-1, 1):
        for inset in (0.0, wall):
            z = rng.uniform(0, sz, n // 4)
            walls.append(np.c_[np.full(n // 4, sign * (sx / 2 - inset)), rng.uniform(-sy / 2, sy / 2, n // 4), z])
            walls.append(np.c_[rng.uniform(-sx / 2, sx / 2, n // 4), np.full(n // 4, sign * (sy / 2 - inset)), z])
    rim = np.c_[rng.uniform(-sx / 2, sx / 2, n // 4), np.full(n // 4, sy / 2), np.full(n // 4, sz)]
    return _noisy(np.concatenate([floor, *walls, rim]) + [0.5, 0.0, 0.0], rng)


@pytest.mark.parametrize("cameras", [None, ONE_CAMERA], ids=["three views", "one oblique view"])
def test_a_tall_closed_box_offers_its_top(cameras):
    pts = _seen([TALL_BOX, APPLE], 0, cameras)
    est = estimate_supports(pts, table_height=0.0)
    assert est.kind == "flat" and est.evidence == "geometry", est.reason
    (top,) = est.supports
    assert abs(top.height - 0.21) < 0.005 and top.wall_height == 0.0
    assert points_in_polygon(np.array([[0.55, 0.05]]), top.polygon)[0]
    assert points_in_polygon(top.polygon, np.array([[0.465, -0.035], [0.635, -0.035], [0.635, 0.135], [0.465, 0.135]])).all()


def test_a_lying_closed_box_offers_its_top():
    est = estimate_supports(_seen([LYING_BOX], 0, ONE_CAMERA), table_height=0.0)
    assert est.kind == "flat" and abs(est.supports[0].height - 0.06) < 0.005, est.reason


def test_a_bowl_offers_its_floor():
    est = estimate_supports(_seen([BOWL, APPLE], 0), table_height=0.0)
    assert est.kind == "container" and est.evidence == "geometry", est.reason
    (floor,) = est.supports
    assert floor.height < 0.012 and floor.wall_height > 0.035
    assert points_in_polygon(np.array([[0.58, -0.1]]), floor.polygon)[0]


@pytest.mark.parametrize("size, wall", [((0.26, 0.2, 0.07), 0.06), ((0.28, 0.2, 0.025), 0.015)], ids=["open box", "tray"])
def test_an_open_box_and_a_tray_offer_their_floor(size, wall):
    est = estimate_supports(_open_box(np.random.default_rng(1), size), table_height=0.0)
    assert est.kind == "container", est.reason
    assert abs(est.supports[0].height - 0.005) < 0.004 and est.supports[0].wall_height > wall


def test_a_cup_whose_inside_is_unseen_is_still_a_container():
    rng = np.random.default_rng(2)
    th = rng.uniform(0, 2 * np.pi, 3000)
    z = rng.uniform(0.0, 0.09, 3000)
    wall = np.c_[0.5 + 0.04 * np.cos(th), 0.04 * np.sin(th), z]  # the outside of its wall, up to the rim
    est = estimate_supports(_noisy(wall, rng), table_height=0.0)
    assert est.kind == "container" and est.supports[0].wall_height > 0.07, est.reason


def test_a_round_fruit_offers_none_by_its_shape():
    est = estimate_supports(_seen([APPLE, BOWL], 0), table_height=0.0)
    assert est.kind == "none" and est.evidence == "geometry", est.reason


def test_a_tool_lying_on_its_side_offers_none():
    rng = np.random.default_rng(3)
    n = 4000
    x = rng.uniform(-0.08, 0.08, n)
    a = rng.uniform(0.0, np.pi, n)  # the upper half of a 3 cm handle lying along x
    r = 0.015
    pts = np.c_[0.5 + x, r * np.cos(a), r + r * np.sin(a)]
    est = estimate_supports(_noisy(pts, rng, 0.001), table_height=0.0)
    assert est.kind == "none" and est.evidence == "geometry", est.reason


@pytest.mark.parametrize("seed", [0, 1])
def test_a_closed_box_seen_at_a_grazing_angle_is_unknown_not_a_container(seed):
    # a camera 4 cm above the box's top, 75 cm away, sees its front face and hardly any of its
    # top: the top's edges around an unseen middle look like a cup's rim (the old rule said
    # container), but the rim is not seen all around and nothing fills the middle at 1 cm cells
    grazing = [look_at_camera("low", [1.3, 0.05, 0.25], [0.55, 0.05, 0.1], width=320, height=240, fov_deg=50)]
    est = estimate_supports(_seen([TALL_BOX], 0, grazing, seed=seed), table_height=0.0)
    assert est.kind == "unknown" and est.evidence == "unknown", est.reason
    assert "too little of its shape seen" in est.reason


def test_too_few_points_is_unknown():
    est = estimate_supports(np.random.default_rng(4).uniform(0, 0.05, (12, 3)), table_height=0.0)
    assert est.kind == "unknown" and est.evidence == "unknown" and not est.supports
    assert "too few points" in est.reason


def test_what_stands_over_a_flat_top_is_not_its_owners():
    from fgs_core.geometry.supports import above_flat_tops
    from fgs_core.types import SupportSurface

    top = SupportSurface(polygon=np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]]), height=0.01, kind="flat")
    pts = np.array([[0.05, 0.05, 0.012],   # the top's own noise
                    [0.05, 0.05, 0.05],    # a can's side left on the coaster
                    [0.15, 0.05, 0.05],    # outside the top's polygon
                    [0.05, 0.05, 0.0]])    # below it
    assert above_flat_tops(pts, [top]).tolist() == [False, True, False, False]
    bowl = SupportSurface(polygon=top.polygon, height=0.01, wall_height=0.05, kind="container")
    assert not above_flat_tops(pts, [bowl]).any()  # a container's walls rise above its floor
    assert not above_flat_tops(pts, []).any() and above_flat_tops(np.zeros((0, 3)), [top]).shape == (0,)
