"""``sampler=free_space``: candidates where the moved object fits, on the free cells of an
occupancy map of the table inside the task's target region.

The region samplers (``uniform``, ``sobol``, ``grid``) spread their candidates over the whole
target region; on a crowded table most land in a neighbour or off the workspace, and a small
pocket of free room may get none of 64. This sampler first finds the room:

1. the target region (``fgs_samplers.region``) and its x,y box, cut to the workspace;
2. ``fgs_core.geometry.occupancy.occupancy_map`` over that box: cells of ``cell_m``, ``yaw_steps``
   yaws over ``yaw_range_deg``; a (cell, yaw) is free when the moved footprint stays in the
   workspace (and, for a region on the table, on the table's measured outline,
   ``fgs_core.geometry.table_extent``) and ``clearance_m`` from every other object's footprint (the reference of an
   ``inside``/``on`` relation is no obstacle: the object goes into or onto it);
3. of the free (cell, yaw) pairs, those inside a polygon region (a container's interior, a
   surface) whose placement relation's energy (its registered kind's, the one the
   ``constraints`` scorer rejects on) is at most ``max_energy``. For a band kind (``next_to``,
   ``left_of``...) the whole disc of the band's outer radius is mapped and the energy decides,
   so an elongated object may come closer than the band's inner radius where its relation
   allows it.

``n`` of the good pairs are drawn at random without replacement. When fewer are good, the
clearance is halved, then dropped (footprints may touch), and the room found is repeated up
to n; when none is good at all, the candidates are the nearest misses (free but with the
lowest energy, then occupied ones), so the scorer can say what is wrong with them. The lattice is shifted by a
random fraction of a cell and the yaws by a random fraction of their step (from the rng).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fgs_core.geometry.occupancy import occupancy_map, room_report
from fgs_core.geometry.placement import ObjectGeometry, candidate_geometry, yaw_transforms
from fgs_core.geometry.table_extent import table_extent
from fgs_core.relations import EnergyContext, primary_relation, relation_kind, resolve_params
from fgs_core.types import Candidate, Scene, TaskSpec
from fgs_samplers.config import FreeSpaceSamplerConfig
from fgs_samplers.samplers import RegionSampler, make_candidates

__all__ = ["FreeSpaceSampler", "region_room", "relation_energies"]


def relation_energies(scene: Scene, task, moved: ObjectGeometry, xy: np.ndarray, yaw: np.ndarray, rest_z: float,
                      base_yaw: float = 0.0) -> np.ndarray:
    """(K,) the energy (m) of ``task``'s placement relation (``fgs_core.relations.primary_relation``,
    its registered kind's ``energy``) for the object's centroid at (xy, rest_z) turned by
    ``yaw``; zeros when the task has none."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    rel = primary_relation(task)
    if rel is None or len(xy) == 0:
        return np.zeros(len(xy))
    spec = relation_kind(rel.kind)
    ref = scene.object(rel.reference) if rel.reference else None
    T = yaw_transforms(moved.centroid, np.c_[xy, np.full(len(xy), rest_z)], np.asarray(yaw, dtype=float).reshape(-1))
    e = np.asarray(spec.energy(candidate_geometry(moved, T), ref, resolve_params(rel), EnergyContext(scene=scene, base_yaw=base_yaw)), dtype=float)
    return np.nan_to_num(e, nan=1e3, posinf=1e3)


def region_room(scene: Scene, task: TaskSpec, region, obj, yaws: np.ndarray, cell: float, clearance: float, offset=(0.5, 0.5)):
    """The occupancy map of the region's x,y box (for a band: the disc of its outer radius)
    cut to the workspace, the (Y,N) mask of (cell, yaw) pairs whose centre lies in the region
    (``TargetRegion.contains``) and the (N,) mask of cells within the region's box that the
    relation's energy may still accept (the polygon of a polygon region, the band's disc)."""
    lo, hi = region.bounds()
    wlo = np.asarray(scene.workspace.lower, dtype=float)[:2]
    whi = np.asarray(scene.workspace.upper, dtype=float)[:2]
    lo = np.maximum(lo - cell, wlo)  # a centroid outside the workspace leaves it
    hi = np.minimum(hi + cell, whi)
    if np.any(hi <= lo):  # the region lies off the workspace: map it anyway, it is all outside
        lo, hi = region.bounds()
    limits = None if _excluded(region) else table_extent(scene).polygon  # a region on the table stays on it
    occ = occupancy_map(scene, obj, lo, hi, yaws, cell=cell, clearance=clearance, exclude=_excluded(region), first=_first(region),
                        offset=offset, limits=limits)
    in_region = region.contains(occ.centers)
    if region.kind == "polygon":
        reach = in_region
    else:
        reach = np.hypot(*(occ.centers - region.center).T) <= region.r_max + 1e-9
    return occ, np.tile(in_region, (len(occ.yaws), 1)), reach


class FreeSpaceSampler(RegionSampler):
    """Candidates on the free cells of the target region (``fgs_core.geometry.occupancy``)."""

    name = "free_space"
    config_class = FreeSpaceSamplerConfig

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        # cell_m > 0, yaw_steps >= 1, clearance_m >= 0: the options' domains (fgs_samplers.config)
        self.last_room: dict | None = None

    def _yaws(self, off: float) -> np.ndarray:
        span = self.yaw_hi - self.yaw_lo
        full_turn = abs(span - 2 * math.pi) < 1e-9
        if full_turn or self.options.yaw_steps == 1:
            return self.yaw_lo + (np.arange(self.options.yaw_steps) + off) * span / self.options.yaw_steps
        return self.yaw_lo + np.linspace(0, 1, self.options.yaw_steps) * span

    def room(self, scene: Scene, task: TaskSpec, offset=(0.5, 0.5), yaw_offset: float = 0.5):
        """The target region, the moved object's geometry and ``region_room``'s map and masks."""
        region, obj = self.region(scene, task)
        occ, in_region, reach = region_room(scene, task, region, obj, self._yaws(yaw_offset), self.options.cell_m, self.options.clearance_m, offset)
        return region, obj, occ, in_region, reach

    def describe_room(self, scene: Scene, task: TaskSpec) -> dict:
        """``fgs_core.geometry.occupancy.room_report`` of the task's target region (the pipeline's
        ``no_feasible_candidate`` diagnosis)."""
        _, _, occ, in_region, _ = self.room(scene, task)
        return room_report(occ, in_region)

    def sample(self, scene: Scene, task: TaskSpec, n: int, rng: np.random.Generator) -> list[Candidate]:
        if n <= 0:
            return []
        off = rng.random(3)
        region, obj, occ, in_region, reach = self.room(scene, task, off[:2], float(off[2]))
        self.last_room = room_report(occ, in_region)
        Y, N = occ.owner.shape
        XY = np.tile(occ.centers, (Y, 1))
        YAW = np.repeat(occ.yaws, N)
        tier = np.where(in_region.reshape(-1), 0, 1)
        energy = np.full(Y * N, np.inf)
        good: list[int] = []
        level_of: dict[int, float] = {}
        chunk = max(2 * n, 128)
        # clearance_m first; where that leaves fewer than n, half of it, then touching (0 m)
        levels = [self.options.clearance_m, 0.5 * self.options.clearance_m, 0.0] if self.options.clearance_m > 0 else [0.0]
        for level in levels:
            if level != self.options.clearance_m:
                occ_l = occupancy_map(scene, obj, *_box(occ, off[:2]), occ.yaws, cell=self.options.cell_m, clearance=level,
                                      exclude=_excluded(region), first=_first(region), offset=off[:2])
            else:
                occ_l = occ
            free = (occ_l.free & reach[None]).reshape(-1)
            free[good] = False
            # the free pairs in random order, those in the region's own band/polygon first; the
            # relation's energy (as costly as scoring) is evaluated in chunks until n meet it
            order = np.flatnonzero(free)
            order = order[rng.permutation(len(order))]
            order = order[np.argsort(tier[order], kind="stable")]
            for s in range(0, len(order), chunk):
                if len(good) >= n:
                    break
                part = order[s:s + chunk]
                todo = part[~np.isfinite(energy[part])]
                if len(todo):
                    energy[todo] = relation_energies(scene, task, obj, XY[todo], YAW[todo], region.rest_z, self.options.base_yaw)
                new = part[energy[part] <= self.options.max_energy + 1e-12].tolist()
                good += new
                level_of.update({i: level for i in new})
            if len(good) >= n:
                break
        if good:  # the room found, repeated when it holds fewer than n pairs
            pick = np.asarray(good, dtype=int)[np.arange(n) % len(good)]
        else:  # no room: the nearest misses, so the scorer says what is wrong with them
            tried = np.flatnonzero(np.isfinite(energy))
            tried = tried[np.argsort(energy[tried], kind="stable")]
            taken = np.flatnonzero((in_region & ~occ.free).reshape(-1))
            pick = np.concatenate([tried, taken[rng.permutation(len(taken))]]).astype(int)[:n]
            if len(pick) == 0:  # nothing of the region on the map
                pick = np.zeros(1, dtype=int)
            pick = pick[np.arange(n) % len(pick)]
        return make_candidates(task, obj, region, XY[pick], YAW[pick], self.name,
                               extra={"free": [int(i) in level_of for i in pick],
                                      "clearance_m": [level_of.get(int(i)) for i in pick], "free_found": int(len(good))},
                               release=self.options.clearance)


def _excluded(region) -> list[str]:
    """No obstacle: the reference an object goes into or onto (a polygon region's)."""
    return [region.reference_id] if region.kind == "polygon" and region.reference_id else []


def _first(region) -> list[str]:
    """A band's reference owns the cells it covers first (its own area is not its neighbours')."""
    return [region.reference_id] if region.reference_id and region.kind != "polygon" else []


def _box(occ, offset) -> tuple[np.ndarray, np.ndarray]:
    """The x,y box that lays the same lattice as ``occ``'s at ``offset``."""
    off = np.asarray(offset, dtype=float)
    lo = occ.centers.min(axis=0) - off * occ.cell
    n = np.round((occ.centers.max(axis=0) - occ.centers.min(axis=0)) / occ.cell) + 1
    return lo, lo + (n + 0.5) * occ.cell
