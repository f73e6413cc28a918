"""The polygon helpers the samplers and scorers share: the unit-square map onto a polygon."""

import numpy as np
import pytest

from fgs_core.geometry.placement import convex_hull_2d, polygon_area, polygon_centroid, polygon_signed_distance, sample_polygon


def _ngon(n, r=0.1, phase=0.3, center=(0.6, 0.05)):
    th = phase + 2 * np.pi * np.arange(n) / n
    return np.asarray(center) + r * np.stack([np.cos(th), np.sin(th)], axis=1)


@pytest.mark.parametrize("poly", [_ngon(3), _ngon(7), np.array([[0.0, 0.0], [0.3, 0.0], [0.3, 0.1], [0.0, 0.1]])])
def test_the_map_is_area_uniform_and_stays_inside(poly):
    u = np.random.default_rng(0).random((40000, 2))
    p = sample_polygon(poly, u)
    assert np.all(polygon_signed_distance(poly, p) <= 1e-9)
    # the share of samples in each half-plane through the centroid matches its area share
    g = polygon_centroid(poly)
    for d in (np.array([1.0, 0.0]), np.array([0.6, 0.8])):
        clipped = poly[(poly - g) @ d <= 0]
        pts = np.concatenate([clipped, _cut(poly, g, d)])
        share = abs(polygon_area(convex_hull_2d(pts))) / abs(polygon_area(poly))
        assert abs(np.mean((p - g) @ d <= 0) - share) < 0.01


def _cut(poly, g, d):
    """The points where the line through g normal to d crosses the polygon's edges."""
    a, b = poly, np.roll(poly, -1, axis=0)
    sa, sb = (a - g) @ d, (b - g) @ d
    m = sa * sb < 0
    t = sa[m] / (sa[m] - sb[m])
    return a[m] + t[:, None] * (b[m] - a[m])


def test_a_redescribed_polygon_maps_each_sample_to_nearly_the_same_point():
    """A re-observed container gives its floor polygon with other vertices: another first
    vertex, an extra vertex on an edge, sub-millimetre noise. The samples must barely move
    (a triangle fan from vertex 0 moved some by centimetres)."""
    poly = _ngon(9, r=0.05)
    u = np.random.default_rng(1).random((2000, 2))
    base = sample_polygon(poly, u)
    rolled = np.roll(poly, 4, axis=0)
    extra = np.insert(poly, 3, 0.5 * (poly[2] + poly[3]), axis=0)
    noisy = poly + np.random.default_rng(2).normal(0, 5e-5, poly.shape)
    for other, tol in ((rolled, 1e-12), (extra, 1e-12), (noisy, 1e-3)):
        moved = np.linalg.norm(sample_polygon(other, u) - base, axis=1)
        assert moved.max() < tol, moved.max()
    clockwise = sample_polygon(poly[::-1], u)
    assert np.abs(clockwise - base).max() < 1e-12


def test_the_centroid_of_a_rectangle_is_its_middle():
    rect = np.array([[0.0, 0.0], [0.4, 0.0], [0.4, 0.2], [0.0, 0.2]])
    assert np.allclose(polygon_centroid(rect), [0.2, 0.1])


def test_one_hull_for_footprints_and_point_sets():
    from fgs_core.geometry import polygons as geometry

    rng = np.random.default_rng(0)
    pts = rng.normal(size=(200, 2))
    a, b = geometry.convex_hull_2d(pts), convex_hull_2d(pts)
    # the same qhull hull, counter-clockwise; the footprint's rounded to the nanometre and
    # started at its lowest-x vertex
    assert len(a) == len(b) and np.allclose(np.sort(a, axis=0), np.sort(b, axis=0), atol=1e-9)
    assert polygon_area(a) > 0 and polygon_area(b) > 0 and np.argmin(b[:, 0]) == 0
    line = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])
    assert np.array_equal(geometry.convex_hull_2d(line), line)  # points: the distinct points
    box = convex_hull_2d(line, pad=0.1)  # a footprint must have an inside: the padded box
    assert box.shape == (4, 2) and polygon_area(box) == pytest.approx(2.2 * 2.2)
    with pytest.raises(ValueError):
        convex_hull_2d(np.zeros((0, 2)))


def _signed_distance_one_block(poly, points):
    """polygon_signed_distance written as one (points, edges) block: the reference it must match."""
    q = np.asarray(points, dtype=float).reshape(-1, 2)
    a = np.asarray(poly, dtype=float)
    e = np.roll(a, -1, axis=0) - a
    length = np.linalg.norm(e, axis=1)
    length = np.where(length > 0, length, 1.0)
    normal = np.stack([e[:, 1], -e[:, 0]], axis=1) / length[:, None]
    rx, ry = q[:, 0:1] - a[:, 0], q[:, 1:2] - a[:, 1]
    out = (rx * normal[:, 0] + ry * normal[:, 1]).max(axis=1)
    o = out > 0
    t = np.clip((rx[o] * e[:, 0] + ry[o] * e[:, 1]) / length**2, 0.0, 1.0)
    dx, dy = rx[o] - t * e[:, 0], ry[o] - t * e[:, 1]
    out[o] = np.sqrt((dx * dx + dy * dy).min(axis=1))
    return out.reshape(np.shape(points)[:-1])


@pytest.mark.parametrize("vertices", [3, 12, 200])
def test_signed_distance_in_blocks_is_bit_identical_to_one_block(vertices):
    rng = np.random.default_rng(vertices)
    ang = np.sort(rng.uniform(0, 2 * np.pi, vertices))
    poly = convex_hull_2d(np.c_[np.cos(ang), 0.6 * np.sin(ang)] * 0.1)
    pts = rng.normal(size=(700, 41, 2)) * 0.08  # more point-edge pairs than one block holds
    d = polygon_signed_distance(poly, pts)
    assert d.shape == (700, 41) and (d < 0).any() and (d > 0).any()
    assert np.array_equal(d, _signed_distance_one_block(poly, pts))
    assert np.array_equal(polygon_signed_distance(poly, pts[0, 0]), _signed_distance_one_block(poly, pts[0, 0]))


def test_moved_hull_points_are_the_rotated_points_and_match_einsum_to_the_bit_about_z():
    """candidate_geometry rotates the hull by broadcast products (``_rotate_points``): for
    rotations about z, the samplers' only kind, its result is einsum's to the last bit; for any
    rotation it is R @ p."""
    from scipy.spatial.transform import Rotation

    from fgs_core.geometry.placement import _rotate_points

    rng = np.random.default_rng(3)
    v = rng.normal(size=(48, 3)) * 0.05 + [0.5, 0.1, 0.04]
    yaw = Rotation.from_euler("z", rng.uniform(-np.pi, np.pi, (500, 1))).as_matrix()
    assert np.array_equal(_rotate_points(yaw, v), np.einsum("kij,vj->kvi", yaw, v))
    anyr = Rotation.random(200, random_state=4).as_matrix()
    np.testing.assert_allclose(_rotate_points(anyr, v), np.einsum("kij,vj->kvi", anyr, v), rtol=0, atol=1e-15)
    assert _rotate_points(yaw[:3], np.zeros((0, 3))).shape == (3, 0, 3)
