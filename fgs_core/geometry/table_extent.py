"""The table's measured extent: the surface every placement that rests on the table uses.

The workspace box says where the robot may act, not where the table ends. A real table ends,
often well inside the robot's reach, and an object set down past its edge falls. The table's
outline is measured from the scene itself, never taken from a simulator:

1. the background's points (``Scene.background``: the point cloud's table voxels, the
   Gaussians' means) within ``band_m`` of ``scene.table_height`` and inside the workspace's
   x,y box are laid on a grid of ``cell_m`` cells;
2. the cells under the objects standing on the table (their lowest point within
   ``2 * band_m`` + 1 cm of it) are added: the table goes on under them, though no camera
   sees it there;
3. a one-cell closing fills the gaps of a sparse sampling, and the 8-connected region with the
   most cells seen (not under an object) is the table. A chair seat, a shelf or a second
   table at the same height beyond a gap of a few centimetres is a region of its own and is
   left out;
4. the outline is the convex hull of that region's points and its objects' footprints.

When the cells seen of that region cover less than ``min_area_m2`` (a scene with no
background, a table seen only in slivers), the table is the workspace's x,y rectangle;
``TableExtent.measured`` says which. What it cannot do: a table that is not convex (an L, a
round table with a bite) is taken as its hull, and a surface at the table's height that
touches its edge (a second table pushed against it) joins it.

Units: metres; frame: the world, z up. numpy and scipy (labelling, the hull) only.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from fgs_core.geometry.polygons import convex_hull_2d, polygon_area
from fgs_core.types import Scene, SupportSurface

__all__ = ["TableExtent", "table_extent", "table_surface", "workspace_rectangle", "keeps_footprint_inside"]


@dataclass(frozen=True)
class TableExtent:
    """The table's outline ``polygon`` (M,2, world x,y, counter-clockwise) at ``height`` (m);
    ``measured``: True when it came from the scene's points, False for the workspace
    rectangle; ``area_m2`` the polygon's area; ``cells`` the grid cells of the chosen region."""

    polygon: np.ndarray
    height: float
    measured: bool
    area_m2: float
    cells: int = 0

    def surface(self) -> SupportSurface:
        return SupportSurface(polygon=self.polygon, height=self.height, wall_height=0.0, kind="flat")

    def to_json(self) -> dict:
        return {"measured": self.measured, "area_m2": round(self.area_m2, 4), "cells": self.cells,
                "height": self.height, "polygon": [[round(float(x), 4), round(float(y), 4)] for x, y in self.polygon]}


def workspace_rectangle(scene: Scene) -> np.ndarray:
    """The workspace's x,y box as a counter-clockwise (4,2) polygon."""
    lo, hi = np.asarray(scene.workspace.lower, dtype=float), np.asarray(scene.workspace.upper, dtype=float)
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


_CACHE: "OrderedDict[tuple, tuple[Scene, TableExtent]]" = OrderedDict()
_CACHE_SIZE = 8


def table_extent(scene: Scene, band_m: float = 0.01, cell_m: float = 0.01, min_area_m2: float = 0.02) -> TableExtent:
    """The table of ``scene``, measured as the module says (the last few results are kept:
    scorers and samplers ask for it once per batch of candidates)."""
    key = (id(scene), float(band_m), float(cell_m), float(min_area_m2))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is scene:  # a strong reference: the id cannot be reused while cached
        _CACHE.move_to_end(key)
        return hit[1]
    ext = _measure(scene, band_m, cell_m, min_area_m2)
    _CACHE[key] = (scene, ext)
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return ext


def table_surface(scene: Scene) -> SupportSurface:
    """The table as the ``SupportSurface`` a table placement rests on (``table_extent``)."""
    return table_extent(scene).surface()


def _fallback(scene: Scene, cells: int = 0) -> TableExtent:
    rect = workspace_rectangle(scene)
    return TableExtent(rect, float(scene.table_height), False, abs(polygon_area(rect)), cells)


def _measure(scene: Scene, band_m: float, cell_m: float, min_area_m2: float) -> TableExtent:
    from scipy import ndimage

    th = float(scene.table_height)
    lo = np.asarray(scene.workspace.lower, dtype=float)[:2]
    hi = np.asarray(scene.workspace.upper, dtype=float)[:2]
    bg = scene.background
    P = np.zeros((0, 3)) if bg is None else np.asarray(bg.points, dtype=float).reshape(-1, 3)
    P = P[np.isfinite(P).all(axis=1)]
    xy = P[(np.abs(P[:, 2] - th) <= band_m) & np.all((P[:, :2] >= lo) & (P[:, :2] <= hi), axis=1), :2]
    if len(xy) < 3:
        return _fallback(scene)
    shape = tuple(np.maximum(np.ceil((hi - lo) / cell_m).astype(int), 1).tolist())

    def cell_of(q: np.ndarray) -> np.ndarray:
        return np.clip(np.floor((q - lo) / cell_m).astype(int), 0, np.array(shape) - 1)

    seen = np.zeros(shape, dtype=bool)
    ij = cell_of(xy)
    seen[ij[:, 0], ij[:, 1]] = True
    grid = seen.copy()
    feet: list[tuple[np.ndarray, np.ndarray]] = []  # (x,y points, their cells) of each standing object
    for o in scene.objects:
        q = np.asarray(o.points, dtype=float).reshape(-1, 3)
        if len(q) < 3 or abs(float(q[:, 2].min()) - th) > 2 * band_m + 0.01:
            continue  # not standing on the table (on another object, held)
        foot = q[np.all((q[:, :2] >= lo) & (q[:, :2] <= hi), axis=1), :2]
        if len(foot):
            fij = cell_of(foot)
            feet.append((foot, fij))
            grid[fij[:, 0], fij[:, 1]] = True
    grid = ndimage.binary_closing(grid, iterations=1) | grid
    lab, k = ndimage.label(grid, structure=np.ones((3, 3), bool))
    if k == 0:
        return _fallback(scene)
    sizes = np.bincount(lab[seen], minlength=k + 1)  # cells of the table seen, not under objects
    sizes[0] = 0
    table = int(sizes.argmax())
    if sizes[table] * cell_m * cell_m < min_area_m2:
        return _fallback(scene, int(sizes[table]))
    pts = [xy[lab[ij[:, 0], ij[:, 1]] == table]]
    for foot, fij in feet:
        if np.any(lab[fij[:, 0], fij[:, 1]] == table):
            pts.append(foot)
    allp = np.concatenate(pts)
    if len(allp) > 40000:
        allp = allp[:: len(allp) // 40000 + 1]
    poly = convex_hull_2d(allp, degenerate="box", pad=cell_m / 2)
    return TableExtent(poly, th, True, abs(polygon_area(poly)), int(sizes[table]))


def keeps_footprint_inside(polygon: np.ndarray, footprint: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """(N,) True where the convex ``footprint`` (F,2, about its own reference point) put at each
    of ``centers`` (N,2) lies wholly inside the convex counter-clockwise ``polygon`` (M,2).

    A convex footprint P at c lies in a convex polygon when, for every edge with outward unit
    normal n and offset b (n . x <= b inside), n . c + max over p of (n . p) <= b: one test per
    edge and centre."""
    poly = np.asarray(polygon, dtype=float).reshape(-1, 2)
    a, e = poly, np.roll(poly, -1, axis=0) - poly
    ln = np.maximum(np.linalg.norm(e, axis=1), 1e-12)
    n = np.stack([e[:, 1], -e[:, 0]], axis=1) / ln[:, None]  # outward for a counter-clockwise polygon
    b = np.einsum("ij,ij->i", n, a)
    reach = (np.asarray(footprint, dtype=float).reshape(-1, 2) @ n.T).max(axis=0)  # (M,)
    c = np.asarray(centers, dtype=float).reshape(-1, 2)
    return np.all(c @ n.T + reach[None, :] <= b[None, :] + 1e-9, axis=1)
