"""height_parts: an instance's height map split at its steps, on sampled surfaces of the
objects that merge by colour (side by side, stacked) and of single objects that must stay
whole (a hollow mug, an open box, a lying can, a bowl cut by a hole in the depth)."""

from __future__ import annotations

import numpy as np
import pytest

from fgs_detectors.footprint_split import height_parts, stack_parts, waist_parts

RNG = np.random.default_rng(0)
CELL, STEP, RADIUS = 0.004, 0.015, 0.012


def cylinder(c, r, h, z0=0.0, n=4000, hollow=False):
    """Top (or rim and floor when ``hollow``) and side of an upright cylinder, 1 mm noise."""
    a = RNG.random(n) * 2 * np.pi
    q = np.sqrt(RNG.random(n)) * r
    z = np.full(n, z0 + h)
    if hollow:
        z[q < r - 0.005] = z0 + 0.01
    top = np.c_[c[0] + q * np.cos(a), c[1] + q * np.sin(a), z]
    a2 = RNG.random(n) * 2 * np.pi
    side = np.c_[c[0] + r * np.cos(a2), c[1] + r * np.sin(a2), z0 + RNG.random(n) * h]
    return np.r_[top, side] + RNG.normal(0, 0.001, (2 * n, 3))


def box(c, s, z0=0.0, n=4000):
    top = np.c_[c[0] + (RNG.random(n) - 0.5) * s[0], c[1] + (RNG.random(n) - 0.5) * s[1], np.full(n, z0 + s[2])]
    side = np.c_[c[0] + (RNG.random(n) - 0.5) * s[0], np.full(n, c[1] - s[1] / 2), z0 + RNG.random(n) * s[2]]
    return np.r_[top, side] + RNG.normal(0, 0.001, (2 * n, 3))


def open_box(c, s, wall=0.01):
    floor = box(c, (s[0], s[1], 0.0), n=6000)
    walls = [box((c[0], c[1] + sgn * (s[1] - wall) / 2), (s[0], wall, s[2])) for sgn in (-1, 1)]
    walls += [box((c[0] + sgn * (s[0] - wall) / 2, c[1]), (wall, s[1], s[2])) for sgn in (-1, 1)]
    return np.concatenate([floor + [0, 0, 0.005], *walls])


def lying_can(c, r, length, n=6000):
    a = RNG.random(n) * np.pi
    x = c[0] + (RNG.random(n) - 0.5) * length
    return np.c_[x, c[1] + r * np.cos(a), r + r * np.sin(a)] + RNG.normal(0, 0.001, (n, 3))


def _surface_of_revolution(radius, height, n=6000):
    """Points on the side of a solid of revolution about z: ``radius(z)`` for z in [0, height]."""
    a = RNG.random(n) * 2 * np.pi
    z = RNG.random(n) * height
    r = radius(z)
    return np.c_[r * np.cos(a), r * np.sin(a), z] + RNG.normal(0, 0.001, (n, 3))


def parts(points):
    return np.bincount(height_parts(points, CELL, STEP, RADIUS))


@pytest.mark.parametrize(
    "name, first, second",
    [
        ("a block beside a mug", cylinder((0, 0), 0.05, 0.095, hollow=True), box((0.0775, 0), (0.055, 0.055, 0.055))),
        ("a block on a book", box((0, 0), (0.2, 0.15, 0.03)), box((0.02, 0.01), (0.055, 0.055, 0.055), z0=0.03)),
        ("a can on a tin", cylinder((0, 0), 0.055, 0.048), cylinder((0, 0), 0.033, 0.12, z0=0.048)),
    ],
)
def test_objects_of_different_heights_come_apart(name, first, second):
    labels = height_parts(np.r_[first, second], CELL, STEP, RADIUS)
    assert labels.max() == 1, name
    a, b = labels[: len(first)], labels[len(first):]
    # each object's top goes to one part, and the two parts differ (the split runs down a
    # column: the top of the one below counts where the other does not cover it)
    lo, hi = second[:, :2].min(axis=0) - 0.01, second[:, :2].max(axis=0) + 0.01
    uncovered = ~np.all((first[:, :2] >= lo) & (first[:, :2] <= hi), axis=1)
    top_a = a[(first[:, 2] > first[:, 2].max() - 0.004) & uncovered]
    top_b = b[second[:, 2] > second[:, 2].max() - 0.004]
    assert np.mean(top_a == np.bincount(top_a).argmax()) > 0.9 and np.mean(top_b == np.bincount(top_b).argmax()) > 0.9
    assert np.bincount(top_a).argmax() != np.bincount(top_b).argmax()


@pytest.mark.parametrize("levels", [True, False])
def test_a_tin_one_step_taller_than_the_book_it_stands_against(levels):
    # the tin's top is 1.5 cm (one step) above the book's: along their edge neighbouring cells
    # differ by less than a step about half the time, which joins the two tops into one region;
    # cut between the two levels, the book, the tin and the can on it come apart
    book = box((0, 0), (0.21, 0.15, 0.03))
    tin = cylinder((0.105 + 0.047, 0.0), 0.046, 0.045)
    can = cylinder((0.152, 0.0), 0.033, 0.12, z0=0.045)
    labels = height_parts(np.r_[book, tin, can], CELL, STEP, RADIUS, levels=levels)
    a, b, c = np.split(labels, [len(book), len(book) + len(tin)])
    side = (tin[:, 2] < 0.04) & (np.hypot(tin[:, 0] - 0.152, tin[:, 1]) > 0.04)  # the tin's side wall
    major = [int(np.bincount(x).argmax()) for x in (a, b[side], c)]
    apart = len(set(major)) == 3 and np.mean(a == major[0]) > 0.95 and np.mean(b[side] == major[1]) > 0.9
    assert apart == levels  # without the level cut, the tin's side goes with the book


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_pan_beside_a_tray_keeps_its_floor(seed):
    # a pan's floor and rim are two levels joined by its sloping wall (a sector of it unseen, so
    # the rim is no closed ring); cut apart, its floor (at the tray's height) would join the tray
    global RNG
    RNG = np.random.default_rng(seed)
    floor = cylinder((0, 0), 0.09, 0.005)
    wall = _surface_of_revolution(lambda z: 0.09 + 0.4 * z, 0.05)
    wall = wall[np.abs(np.arctan2(wall[:, 1], wall[:, 0]) - np.pi / 2) > 0.6]
    tray = open_box((0.237, 0), (0.25, 0.2, 0.02))
    labels = height_parts(np.r_[floor, wall, tray], CELL, STEP, RADIUS)
    pan, rest = labels[: len(floor) + len(wall)], labels[len(floor) + len(wall):]
    assert np.mean(pan == pan[0]) > 0.99 and np.mean(rest == pan[0]) < 0.01


@pytest.mark.parametrize(
    "name, points",
    [
        ("a hollow mug", cylinder((0, 0), 0.05, 0.095, hollow=True)),
        ("an open box", open_box((0, 0), (0.3, 0.25, 0.07))),
        ("a lying can", lying_can((0, 0), 0.033, 0.12)),
        ("a box", box((0, 0), (0.16, 0.06, 0.2))),
    ],
)
def test_one_object_stays_whole(name, points):
    assert len(parts(points)) == 1, name


def test_a_hole_in_the_depth_is_no_step():
    # an open box whose middle a hole in the depth left unseen: two halves, no step between them
    pts = open_box((0, 0), (0.3, 0.25, 0.07))
    pts = pts[np.abs(pts[:, 0]) > 0.02]
    assert len(parts(pts)) == 1


def test_same_heights_side_by_side_are_not_split_by_it():
    # what this cue cannot see: two equal mugs touching (no step between them)
    assert len(parts(np.r_[cylinder((0, 0), 0.05, 0.095), cylinder((0.1, 0), 0.05, 0.095)])) == 1


def _disc(c, r, n=3000):
    a = RNG.random(n) * 2 * np.pi
    q = np.sqrt(RNG.random(n)) * r
    return np.c_[c[0] + q * np.cos(a), c[1] + q * np.sin(a)]


def _rect(c, s, n=3000):
    return np.c_[c[0] + (RNG.random(n) - 0.5) * s[0], c[1] + (RNG.random(n) - 0.5) * s[1]]


@pytest.mark.parametrize(
    "name, first, second",
    [
        ("two mugs", _disc((0, 0), 0.05), _disc((0.1, 0), 0.05)),
        ("two cans", _disc((0, 0), 0.033), _disc((0.066, 0), 0.033)),
    ],
)
def test_a_waist_parts_objects_of_one_height(name, first, second):
    labels = waist_parts(np.r_[first, second], CELL, 0.015, 0.7)
    a, b = labels[: len(first)], labels[len(first):]
    assert labels.max() == 1 and np.mean(a == a[0]) > 0.95 and np.mean(b == b[0]) > 0.95 and a[0] != b[0], name


@pytest.mark.parametrize(
    "name, xy",
    [
        ("a box", _rect((0, 0), (0.16, 0.06))),
        ("a bowl", _disc((0, 0), 0.08)),
        ("a drill's T", np.r_[_rect((0, 0), (0.18, 0.06)), _rect((0.05, 0.07), (0.04, 0.1))]),
        ("an L", np.r_[_rect((0, 0), (0.2, 0.05)), _rect((0.075, 0.075), (0.05, 0.2))]),
        ("a pan and its handle", np.r_[_disc((0, 0), 0.09), _rect((0.14, 0), (0.12, 0.025))]),
        # a basket's floor seen in two patches between its walls: the parts are not compact
        ("a basket seen in patches", np.r_[_rect((0, 0), (0.24, 0.012)), _rect((0, 0.2), (0.24, 0.012)),
                                          _rect((-0.115, 0.1), (0.012, 0.2)), _rect((-0.06, 0.1), (0.08, 0.1)),
                                          _rect((0.06, 0.1), (0.08, 0.1))]),
    ],
)
def test_no_waist_in_one_object(name, xy):
    assert waist_parts(xy, CELL, 0.015, 0.7).max() == 0, name



def stacks(points):
    return stack_parts(points, 0.01, 0.006, 0.02, 0.025)


@pytest.mark.parametrize(
    "name, lower, upper",
    [
        ("a jar on a tin 8 mm wider", cylinder((0, 0), 0.055, 0.048), cylinder((0, 0), 0.047, 0.1, z0=0.048)),
        ("a can on a tin", cylinder((0, 0), 0.055, 0.048), cylinder((0, 0), 0.033, 0.12, z0=0.048)),
    ],
)
def test_a_stack_of_about_one_footprint_is_cut_where_it_narrows(name, lower, upper):
    labels = stacks(np.r_[lower, upper])
    a, b = labels[: len(lower)], labels[len(lower):]
    # the lower object's side below its top rim, and the upper object above it
    assert np.mean(a[lower[:, 2] < 0.04] == 0) > 0.95 and np.mean(b[upper[:, 2] > 0.06] == 1) > 0.95, name


@pytest.mark.parametrize(
    "name, points",
    [
        ("a mug", cylinder((0, 0), 0.05, 0.095, hollow=True)),
        ("a box", box((0, 0), (0.16, 0.06, 0.2))),
        ("a bottle and its neck", np.r_[cylinder((0, 0), 0.04, 0.16), cylinder((0, 0), 0.013, 0.06, z0=0.16)]),
        ("a bowl, widening up", _surface_of_revolution(lambda z: 0.04 + 0.5 * z, 0.06)),
        ("a cup narrowing up", _surface_of_revolution(lambda z: 0.05 - 0.1 * z, 0.09)),
    ],
)
def test_one_object_is_not_cut_as_a_stack(name, points):
    assert stacks(points).max() == 0, name


def test_a_taller_object_beside_a_lower_one_is_not_a_stack():
    # a mug beside a block, left together: it narrows above the block, but off its axis
    pts = np.r_[cylinder((0, 0), 0.05, 0.095, hollow=True), box((0.0775, 0), (0.055, 0.055, 0.055))]
    assert stacks(pts).max() == 0


def test_a_ball_is_not_a_stack():
    # it narrows above its equator, and its width changes all along: no upright sides
    ball = _surface_of_revolution(lambda z: np.sqrt(np.maximum(0.04**2 - (z - 0.04) ** 2, 0.0)), 0.08)
    assert stacks(ball).max() == 0


def sphere(c, r, n=6000):
    """The upper surface of a ball resting on the table (what cameras above see), 1 mm noise."""
    v = RNG.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v[:, 2] = np.abs(v[:, 2]) * 0.9 + 0.1 * v[:, 2]
    return np.c_[c[0] + r * v[:, 0], c[1] + r * v[:, 1], r + r * v[:, 2]] + RNG.normal(0, 0.001, (n, 3))


def strip(points, other):
    from fgs_detectors.footprint_split import coplanar_strip

    return coplanar_strip(points, other, CELL, 0.005, 0.025)


def test_a_spine_given_to_the_ball_against_the_book_goes_back_to_the_book():
    # a 21 x 15 x 3 cm book whose 2 cm red spine (y > 0.055) colour gave to the red ball
    # (r 4 cm) lying against that edge
    book = box((0, 0), (0.21, 0.15, 0.03))
    spine = book[:, 1] > 0.055
    ball = sphere((0.0, 0.075 + 0.041), 0.04)
    apple = np.concatenate([ball, book[spine]])
    moved = strip(apple, book[~spine])
    assert moved[len(ball):].mean() > 0.9  # the spine's points, top and side
    assert moved[: len(ball)].mean() < 0.02  # hardly any of the ball's


@pytest.mark.parametrize(
    "name, mine",
    [
        # a tall box with, at its foot, a flat box of the book's height that goes on 5 cm past
        # the book's edge: a same-height neighbour's top, not a strip of the book
        ("a same-height box beside it", lambda: np.concatenate([box((0.0, 0.185), (0.15, 0.12, 0.1)), box((0.0, 0.1), (0.1, 0.05, 0.03))])),
        # nothing of this instance lies at the book's height
        ("a ball alone", lambda: sphere((0.0, 0.116), 0.04)),
        # an eraser of the book's height against its edge: all of the instance is at that
        # height, an object of its own
        ("a flat box of its height", lambda: box((0.0, 0.0855), (0.06, 0.02, 0.03))),
    ],
)
def test_what_is_not_a_strip_of_the_book_stays(name, mine):
    book = box((0, 0), (0.21, 0.15, 0.03))
    assert not strip(mine(), book).any(), name


def test_an_object_without_a_flat_top_takes_no_strip():
    ball = sphere((0.0, 0.0), 0.04)
    block = box((0.0, 0.06), (0.04, 0.02, 0.04))
    assert not strip(block, ball).any()


def test_the_detector_takes_the_waist_solidity_option():
    from fgs_detectors.geometric import GeometricDetector

    assert GeometricDetector().cfg.waist_solidity == 0.8
    assert GeometricDetector(waist_solidity=0.5).cfg.waist_solidity == 0.5
