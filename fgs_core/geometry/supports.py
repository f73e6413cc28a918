"""The support surfaces an object offers, from its points: one estimator for every representation.

An object's points (world frame, metres, z up; the table is the plane z = ``table_height``)
say what it offers to an object put on or into it. The estimator reads them as a top-down
height map (the highest point in each ``cell`` x ``cell`` column; the point cloud's voxel
centres and the Gaussians' means alike) and, where the top is sampled sparsely, the same map
at cells twice as large. The *middle* of the footprint is its x,y hull shrunk by 30 % of its
smaller extent; the *top* is the 98th percentile of the map. It decides, in this order:

1. **container** (a bowl, an open box, a tray with a rim): the middle lies at least
   ``container_min_wall`` below the top (its median at least half that), seen as a surface
   (at least 15 % of its cells) and not covered by the top at the coarse cells (a closed box
   seen at a grazing angle puts a few stray points there). The surface is the hull of the
   cells lower than mid-wall, at the floor's height (the 20th percentile of the middle's
   heights at the coarse cells, where enough of them are seen: the highest of a few points
   per fine cell falls below a sparsely sampled floor), ``wall_height`` the top above it. A deep, narrow container whose inside no camera
   sees (a cup) is recognised by its rim around an empty middle (under 30 % of its cells
   filled, under 15 % at the coarse cells, which a solid object's top would fill), provided
   the rim is seen all around (60 % of the hull's perimeter, 7 of 8 directions from its
   centre: not a closed box's top seen from one end, nor its two edges seen along one face):
   floor at its lowest point.
2. **flat** top (a closed box of any height, a book, a plate, a sponge): the cells within
   ``flat_tol`` of the top are at least ``flat_min_fraction`` of the cells seen, their hull
   covers at least 70 % of the footprint's area (the side faces an oblique camera sees fall
   on the footprint's edge), they are level (a quadratic fitted to them falls less than half of
   ``flat_tol`` from their middle to their edge: not the crown of a fruit, nor a tool lying on
   its side) and the top covers the middle (60 % of its cells filled, or, for a top seen
   sparsely, 60 % of its coarse cells within ``flat_tol`` of the top). The surface is the hull
   of those cells at their median height.
3. **none**, with enough evidence: at least ``min_coverage`` of the footprint's coarse cells
   are seen and the shape offers neither (a round fruit, a tool on its side, a curved top).
4. **unknown**: too few points or cells, or too little of the footprint seen, to say.

``estimate_supports`` returns a ``SupportEstimate``: the surfaces (at most one), whether the
geometry decided (``evidence="geometry"``: the surfaces are what the shape offers, none
included) or could not (``"unknown"``: the grounder may fall back to the object's label), and
a one-line reason for notes and logs. Representations store ``supports`` and ``evidence`` on
their ``SceneObject``s (``SceneObject.supports``, ``SceneObject.support_evidence``).

What it cannot do: a camera within a few centimetres of a closed box's top sees only its
edges, which can still look like a cup's rim from every side; an object whose points are
noisier than ``flat_tol`` (a Gaussian fit at a very low resolution) shows no level top.

numpy and scipy only (the hull); pure functions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from fgs_core.geometry.polygons import convex_hull_2d, points_in_polygon, pull_towards_centroid
from fgs_core.types import SupportSurface

__all__ = ["SupportEstimate", "estimate_supports", "height_map", "above_flat_tops"]

Evidence = Literal["geometry", "unknown"]


@dataclass(frozen=True)
class SupportEstimate:
    """What an object offers, and whether its shape said so.

    ``supports``: the surfaces (empty for none and for unknown); ``evidence``: ``"geometry"``
    when the points decided (container, flat or none), ``"unknown"`` when there was too little
    of the shape to say; ``reason``: one line saying why, in words.
    """

    supports: tuple[SupportSurface, ...]
    evidence: Evidence
    reason: str

    @property
    def kind(self) -> str:
        """``container``, ``flat``, ``none`` (the shape offers no surface) or ``unknown``."""
        if self.supports:
            return self.supports[0].kind
        return "none" if self.evidence == "geometry" else "unknown"


def above_flat_tops(points: np.ndarray, supports: Sequence[SupportSurface], tol: float = 0.006) -> np.ndarray:
    """Mask of an object's ``points`` (N,3, world, metres) that stand more than ``tol`` above
    one of its flat tops (``kind == "flat"``), inside its polygon: a flat top has nothing of
    its own above it, so these are another object's, given to this one at a mask's edge (the
    sides of a can that stood on a coaster stay the coaster's points after the can has left,
    a wall where the next object is to go down). ``tol`` is ``estimate_supports``' flat_tol."""
    from fgs_core.geometry.polygons import points_in_polygon

    p = np.asarray(points, dtype=float).reshape(-1, 3)
    out = np.zeros(len(p), dtype=bool)
    for s in supports:
        if s.kind != "flat" or len(p) == 0:
            continue
        high = p[:, 2] > float(s.height) + tol
        if high.any():
            idx = np.flatnonzero(high)
            out[idx[points_in_polygon(p[idx, :2], np.asarray(s.polygon, dtype=float))]] = True
    return out


def height_map(points: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The highest z per x,y cell of (N,3) points: ``(hm (nx,ny) with NaN where empty, cell
    centres x (nx,), y (ny,))``, cells of ``cell`` metres from the points' lowest x and y."""
    xy = points[:, :2]
    lo = xy.min(axis=0)
    ij = np.floor((xy - lo) / cell).astype(np.int64)
    nx, ny = ij.max(axis=0) + 1
    hm = np.full((nx, ny), -np.inf)
    np.maximum.at(hm, (ij[:, 0], ij[:, 1]), points[:, 2])
    hm[~np.isfinite(hm)] = np.nan
    xs = lo[0] + (np.arange(nx) + 0.5) * cell
    ys = lo[1] + (np.arange(ny) + 0.5) * cell
    return hm, xs, ys


def _area(poly: np.ndarray) -> float:
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


def _extents(poly: np.ndarray) -> tuple[float, float]:
    """(long, short) extents in metres of a polygon along its principal axes."""
    c = poly - poly.mean(axis=0)
    _, vecs = np.linalg.eigh(c.T @ c)
    return tuple(float(v) for v in np.sort(np.ptp(c @ vecs, axis=0))[::-1])


def _fall(xy: np.ndarray, z: np.ndarray) -> float:
    """How far (m) the heights ``z`` over ``xy`` fall from the middle of their patch to its
    edge, along its long or its short axis, whichever falls more: a quadratic in the patch's
    principal axes fitted by least squares (noise averages out). About 0 for a level or
    tilted plane, the patch's height range for a crown (a fruit, a tool on its side)."""
    if len(z) < 12:
        return 0.0
    c = xy - xy.mean(axis=0)
    _, vecs = np.linalg.eigh(c.T @ c)
    uv = c @ vecs
    u, v = uv[:, 1], uv[:, 0]  # long axis, short axis
    A = np.c_[np.ones_like(u), u, v, u * u, v * v]
    coef = np.linalg.lstsq(A, z, rcond=None)[0]
    half_u, half_v = 0.5 * float(np.ptp(u)), 0.5 * float(np.ptp(v))
    return max(-min(coef[3], 0.0) * half_u**2, -min(coef[4], 0.0) * half_v**2)


class _Grid:
    """The height map of an object's points at one cell size, and the footprint's cells."""

    def __init__(self, pts: np.ndarray, cell: float, hull: np.ndarray, inner: np.ndarray, flat_tol: float) -> None:
        hm, xs, ys = height_map(pts, cell)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        self.filled = np.isfinite(hm)
        self.xy = np.c_[X[self.filled], Y[self.filled]]  # the filled cells' centres
        self.h = hm[self.filled]
        self.top = float(np.nanpercentile(hm, 98))
        self.near_top = self.h >= self.top - flat_tol
        all_xy = np.c_[X.ravel(), Y.ravel()]
        foot = points_in_polygon(all_xy, hull)
        self.coverage = float((self.filled.ravel() & foot).sum()) / max(int(foot.sum()), 1)
        self.in_inner = points_in_polygon(self.xy, inner)
        self.inner_cells = int(points_in_polygon(all_xy, inner).sum())
        self.inner_fill = self.in_inner.sum() / max(self.inner_cells, 1)
        self.inner_top = (self.in_inner & self.near_top).sum() / max(self.inner_cells, 1)


def _rim_coverage(hull: np.ndarray, rim_xy: np.ndarray, reach: float, step: float = 0.01) -> float:
    """The fraction of the perimeter of ``hull`` (sampled every ``step`` metres) that has a
    point of ``rim_xy`` within ``reach``: ~1 for a rim seen all around, less for a top seen
    from one end or along one face."""
    if len(rim_xy) == 0:
        return 0.0
    from scipy.spatial import cKDTree

    a, b = hull, np.roll(hull, -1, axis=0)
    samples = [a[i] + (b[i] - a[i]) * t for i in range(len(a)) for t in np.arange(0.0, 1.0, step / max(float(np.linalg.norm(b[i] - a[i])), step))]
    d, _ = cKDTree(rim_xy).query(np.asarray(samples))
    return float(np.mean(d <= reach))


def _sectors(xy: np.ndarray, centre: np.ndarray, n: int = 8) -> int:
    """In how many of ``n`` equal angular sectors around ``centre`` the points ``xy`` lie."""
    if len(xy) == 0:
        return 0
    ang = np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0])
    return len(np.unique(np.floor((ang + np.pi) / (2 * np.pi / n)).astype(int) % n))


def estimate_supports(
    points: np.ndarray,
    table_height: float,
    cell: float = 0.005,
    container_min_wall: float = 0.012,
    flat_tol: float = 0.006,
    flat_min_fraction: float = 0.5,
    min_cells: int = 6,
    min_points: int = 20,
    min_coverage: float = 0.6,
) -> SupportEstimate:
    """The support surface of an object from its (N,3) world points (metres); see the module
    docstring for the rule. ``table_height`` is the z of the table plane."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < min_points:
        return SupportEstimate((), "unknown", f"too few points ({len(pts)} < {min_points})")
    hull = convex_hull_2d(pts[:, :2])
    if len(hull) < 3:
        return SupportEstimate((), "unknown", "its footprint is a line")
    # Interior: the hull shrunk well away from the walls.
    inner = pull_towards_centroid(hull, 0.3 * float(min(np.ptp(hull, axis=0))))
    g = _Grid(pts, cell, hull, inner, flat_tol)
    if g.filled.sum() < min_cells:
        return SupportEstimate((), "unknown", f"too small a footprint seen ({int(g.filled.sum())} cells of {100 * cell:.1f} cm)")
    coarse = _Grid(pts, 2 * cell, hull, inner, flat_tol)  # where the top is sampled sparsely
    top = rim = g.top
    floor_lo = float(pts[:, 2].min())
    # a floor seen as a surface (not a few stray points), and not under a top seen at 1 cm cells
    if g.in_inner.sum() >= max(min_cells, 0.15 * g.inner_cells) and coarse.inner_top < 0.3:
        interior_h = g.h[g.in_inner]
        # the floor's height from the coarse cells where they sample it: a cell's highest point
        # over few samples falls below the surface (the Gaussians' means: 3.7 mm under a box's
        # floor at 5 mm cells, 0.4-0.9 mm at 1 cm; the denser point cloud 0.5-0.8 mm either way)
        coarse_h = coarse.h[coarse.in_inner]
        floor = float(np.percentile(coarse_h if len(coarse_h) >= min_cells else interior_h, 20))
        wall = rim - floor
        if wall >= container_min_wall and float(np.median(interior_h)) < rim - 0.5 * container_min_wall:
            low = g.h < floor + 0.5 * wall
            low_xy = g.xy[low & points_in_polygon(g.xy, pull_towards_centroid(hull, 0.5 * cell))]
            if len(low_xy) >= 3:
                poly = convex_hull_2d(low_xy)
                if len(poly) >= 3:
                    surface = SupportSurface(polygon=poly, height=floor, wall_height=float(wall), kind="container")
                    return SupportEstimate((surface,), "geometry", f"container: its floor lies {100 * wall:.1f} cm below its rim")
    if (
        g.inner_cells >= min_cells and g.inner_fill < 0.3 and coarse.inner_fill < 0.15 and rim - floor_lo >= container_min_wall
        # a rim all around (not a top seen from one end, nor its two edges seen along a face)
        and _rim_coverage(hull, g.xy[g.near_top], reach=2 * cell) >= 0.6 and _sectors(g.xy[g.near_top], hull.mean(axis=0)) >= 7
    ):
        # A deep, narrow container (a cup): the cameras see its rim and walls but not its
        # floor. A solid object would show its top here. Floor at the lowest point seen.
        poly = pull_towards_centroid(hull, 2 * cell)
        surface = SupportSurface(polygon=poly, height=floor_lo, wall_height=float(rim - floor_lo), kind="container")
        return SupportEstimate((surface,), "geometry", "container: a rim around an unseen inside")

    # Flat top.
    raised = top - table_height > 0.003
    if g.near_top.sum() >= min_cells and raised:
        patch = convex_hull_2d(g.xy[g.near_top])
        fall = _fall(g.xy[g.near_top], g.h[g.near_top])
        level = fall < 0.5 * flat_tol
        broad = len(patch) >= 3 and _area(patch) >= 0.7 * _area(hull)
        most = g.near_top.mean() >= flat_min_fraction
        covers = g.inner_cells < min_cells or g.inner_fill >= 0.6 or coarse.inner_top >= 0.6
        if level and broad and most and covers:
            height = float(np.median(g.h[g.near_top]))
            ext = _extents(patch)
            surface = SupportSurface(polygon=patch, height=height, wall_height=0.0, kind="flat")
            return SupportEstimate(
                (surface,), "geometry",
                f"flat top {100 * ext[0]:.0f} x {100 * ext[1]:.0f} cm, {100 * (height - table_height):.1f} cm above the table",
            )
        if not level and coarse.coverage >= min_coverage:
            return SupportEstimate((), "geometry", f"its top is curved (falls {1000 * fall:.0f} mm to its edge)")
    if coarse.coverage < min_coverage:
        return SupportEstimate((), "unknown", f"too little of its shape seen ({100 * coarse.coverage:.0f} % of its footprint)")
    if not raised:
        return SupportEstimate((), "geometry", "it lies flat on the table (no height to offer a surface)")
    return SupportEstimate((), "geometry", "neither a level top nor an interior")
