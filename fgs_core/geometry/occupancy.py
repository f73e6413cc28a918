"""Free room on the table: an occupancy map of the places a moved object can rest, and the
room it leaves in a target region.

``occupancy_map`` lays a square grid of cells (``cell`` m) over an x,y box and, for each of a
few yaws of the moved object, marks every cell centre where the object, its centroid put
there and turned by that yaw, would

* leave the limits (its x,y footprint outside the workspace's x,y box, or outside a convex
  ``limits`` polygon: the table's measured outline, ``fgs_core.geometry.table_extent``), or
* come closer than ``clearance`` (m) to another object's footprint.

Footprints are the x,y convex hulls of the objects' points (``fgs_core.geometry.placement``). For two
convex footprints the distance between the moved one placed at p and an obstacle B is the
distance from p to the Minkowski sum B + (-P), P the moved footprint about its centroid, so
each (obstacle, yaw) is one convex polygon and a cell test is one signed distance: the cell
is occupied when it lies inside that polygon grown by ``clearance``. The map keeps which
obstacle covers each cell, so a failure can say by whom the room
is taken (the nearest obstacle of each cell).

``room_report`` measures a target region on such a map (its area, how much of it lies
outside the limits or is taken and by which objects); the pipeline puts it, with the
candidates' reasons counted (``fgs_core.app.failures``), into a ``no_feasible_candidate``
episode's ``error`` and ``sampling`` record.

Units: metres, radians; frame: the world (z up). numpy (and scipy's hull) only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from fgs_core.geometry.placement import (
    ObjectGeometry,
    footprint_hull,
    object_geometry,
    polygon_signed_distance,
    yaw_rotations,
)
from fgs_core.geometry.table_extent import keeps_footprint_inside
from fgs_core.types import Scene

__all__ = ["minkowski_sum", "OccupancyMap", "occupancy_map", "room_report"]


def minkowski_sum(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Minkowski sum of two convex x,y polygons (M,2) and (N,2): a convex CCW polygon, the
    hull of every pairwise sum."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    return footprint_hull((a[:, None, :] + b[None, :, :]).reshape(-1, 2), pad=1e-6)


@dataclass(frozen=True)
class OccupancyMap:
    """Cells of the table and whether the moved object fits there, per yaw.

    ``centers`` (N,2) the cell centres (x,y, m), ``cell`` their side (m), ``yaws`` (Y,) the yaws
    (rad, about z through the object's centroid, relative to its current pose);
    ``inside`` (Y,N): the footprint stays inside the limits; ``owner`` (Y,N): -1 where no
    obstacle comes within ``clearance``, else the index in ``obstacle_ids`` of the nearest one
    (of a ``first`` one when it is among them). ``free`` = inside and no owner."""

    centers: np.ndarray
    cell: float
    yaws: np.ndarray
    inside: np.ndarray
    owner: np.ndarray
    obstacle_ids: tuple[str, ...]
    clearance: float

    @property
    def free(self) -> np.ndarray:
        return self.inside & (self.owner < 0)

    @property
    def cell_area(self) -> float:
        return self.cell * self.cell


def _moved_polygon(obj: ObjectGeometry) -> np.ndarray:
    return np.asarray(obj.polygon, dtype=float) - np.asarray(obj.centroid, dtype=float)[:2]


def occupancy_map(
    scene: Scene,
    moved: ObjectGeometry,
    lo: np.ndarray,
    hi: np.ndarray,
    yaws: Sequence[float],
    cell: float = 0.01,
    clearance: float = 0.01,
    exclude: Sequence[str] = (),
    first: Sequence[str] = (),
    offset: Sequence[float] = (0.5, 0.5),
    limits: np.ndarray | None = None,
) -> OccupancyMap:
    """The occupancy map of ``moved`` (its ``ObjectGeometry``) over the x,y box [lo, hi].

    ``yaws`` (rad): the turns tried; ``cell`` (m): the grid step; ``clearance`` (m): the gap
    kept to every other object's footprint; ``exclude``: ids that are no obstacle (the moved
    object itself always is none; a support kind's reference, which the object goes into or
    onto); ``first``: ids that own the cells they cover before nearer others (a band's
    reference, so the report can tell its own area from its neighbours'); a cell covered by
    several others goes to the nearest; ``offset``: where in its cell the lattice starts (fractions, 0.5: centred). The
    limits are the scene's workspace x,y box and, when given, the convex counter-clockwise
    ``limits`` polygon (M,2): the footprint stays wholly inside both."""
    if cell <= 0:
        raise ValueError(f"occupancy cell must be > 0 m, got {cell}")
    lo = np.asarray(lo, dtype=float)[:2]
    hi = np.asarray(hi, dtype=float)[:2]
    off = np.asarray(offset, dtype=float)
    nx = max(int(math.floor((hi[0] - lo[0]) / cell)), 1)
    ny = max(int(math.floor((hi[1] - lo[1]) / cell)), 1)
    xs = lo[0] + (np.arange(nx) + off[0]) * cell
    ys = lo[1] + (np.arange(ny) + off[1]) * cell
    centers = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)
    yaws = np.asarray(list(yaws), dtype=float).reshape(-1)
    P = _moved_polygon(moved)
    wlo = np.asarray(scene.workspace.lower, dtype=float)[:2]
    whi = np.asarray(scene.workspace.upper, dtype=float)[:2]
    skip = set(exclude) | {moved.id}
    obstacles = [o for o in scene.objects if o.id not in skip and len(o.points) > 0]
    obstacles.sort(key=lambda o: o.id not in set(first))  # stable: scene order otherwise
    polys = [object_geometry(o, scene.table_height).polygon for o in obstacles]
    Y, N = len(yaws), len(centers)
    inside = np.zeros((Y, N), dtype=bool)
    owner = np.full((Y, N), -1, dtype=int)
    R = yaw_rotations(yaws)[:, :2, :2]
    firsts = set(first)
    for y in range(Y):
        RP = P @ R[y].T  # the footprint turned by this yaw, about its centroid
        inside[y] = np.all((centers + RP.min(axis=0) >= wlo) & (centers + RP.max(axis=0) <= whi), axis=1)
        if limits is not None:
            inside[y] &= keeps_footprint_inside(limits, RP, centers)
        best = np.full(N, np.inf)  # the gap to the owner so far: a cell goes to the nearest obstacle
        locked = np.zeros(N, dtype=bool)  # owned by one of `first`
        for j, B in enumerate(polys):
            grown = minkowski_sum(B, -RP)
            blo, bhi = grown.min(axis=0) - clearance, grown.max(axis=0) + clearance
            near = np.flatnonzero(~locked & np.all((centers >= blo) & (centers <= bhi), axis=1))
            if len(near) == 0:
                continue
            d = polygon_signed_distance(grown, centers[near])
            take = near[(d < clearance) & (d < best[near])]
            owner[y, take] = j
            best[take] = d[(d < clearance) & (d < best[near])]
            if obstacles[j].id in firsts:
                locked[take] = True
    return OccupancyMap(centers, float(cell), yaws, inside, owner, tuple(o.id for o in obstacles), float(clearance))


def room_report(occ: OccupancyMap, in_region: np.ndarray) -> dict:
    """What ``occ`` says about the cells of a target region, ``in_region`` (Y,N) (a cell of
    the region at a yaw: the relation holds there, ignoring the other objects).

    A cell counts once, in the first of: ``free`` (some yaw fits), ``outside_workspace`` (no
    yaw keeps the footprint inside the limits: the workspace and the table's outline), ``occupied`` (every yaw that stays inside
    meets an obstacle; ``occupied_by`` names them with their share, the obstacle that blocks
    the most yaws of the cell). Areas in m^2."""
    in_region = np.asarray(in_region, dtype=bool)
    region_cells = in_region.any(axis=0)
    free_cells = (in_region & occ.free).any(axis=0)
    inside_cells = (in_region & occ.inside).any(axis=0)
    outside = region_cells & ~inside_cells
    occupied = region_cells & inside_cells & ~free_cells
    by: dict[str, float] = {}
    idx = np.flatnonzero(occupied)
    if len(idx):
        own = np.where(in_region[:, idx] & occ.inside[:, idx], occ.owner[:, idx], -1)
        for k in range(len(idx)):
            vals = own[:, k][own[:, k] >= 0]
            if len(vals):
                j = int(np.bincount(vals).argmax())
                by[occ.obstacle_ids[j]] = by.get(occ.obstacle_ids[j], 0.0) + occ.cell_area
    a = occ.cell_area
    return {
        "cell_m": occ.cell,
        "yaws": len(occ.yaws),
        "clearance_m": occ.clearance,
        "region_m2": float(region_cells.sum() * a),
        "free_m2": float(free_cells.sum() * a),
        "outside_workspace_m2": float(outside.sum() * a),
        "occupied_m2": float(occupied.sum() * a),
        "occupied_by": {k: float(v) for k, v in sorted(by.items(), key=lambda kv: -kv[1])},
    }
