"""Samplers of candidate final poses: ``uniform``, ``sobol``, ``grid`` (and ``cem`` in
``fgs_samplers.cem``).

Each draws (x, y, yaw) for the moved object's centroid over the task's target region
(``fgs_samplers.region``) and rests it on the region's surface: the centroid goes to
(x, y, rest_z), turned by yaw about the vertical axis through its current centroid, so the
candidate's world-frame transform is T = [Rz(yaw), p - Rz(yaw) c]. All randomness comes from
the ``rng`` given to ``sample``; the work is vectorised.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from fgs_core.config import component_options
from fgs_core.geometry.placement import ObjectGeometry, yaw_transforms
from fgs_core.geometry.polygons import polygon_area
from fgs_core.types import Candidate, Scene, TaskSpec
from fgs_samplers.config import GridSamplerConfig, SobolSamplerConfig, UniformSamplerConfig
from fgs_samplers.region import TargetRegion, target_region

__all__ = ["RegionSampler", "UniformSampler", "SobolSampler", "GridSampler", "make_candidates"]


def make_candidates(
    task: TaskSpec,
    obj: ObjectGeometry,
    region: TargetRegion,
    xy: np.ndarray,
    yaw: np.ndarray,
    sampler: str,
    extra: dict | None = None,
    release: float = 0.0,
) -> list[Candidate]:
    """Candidates placing the object's centroid at (xy, region.rest_z) with the given yaws: the
    forecast is the object resting on the region's surface. ``release`` (m) goes into each
    provenance as ``release_m``: how far above that pose the planner should let go (the
    samplers' ``clearance``)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    pos = np.c_[xy, np.full(len(xy), region.rest_z)]
    T = yaw_transforms(obj.centroid, pos, yaw)
    out = []
    for i in range(len(xy)):
        prov = {"sampler": sampler, "xy": xy[i].tolist(), "z": region.rest_z, "yaw": float(yaw[i]), "region": region.relation}
        if release:
            prov["release_m"] = float(release)
        if extra:
            prov.update({k: (v[i] if isinstance(v, (list, np.ndarray)) else v) for k, v in extra.items()})
        out.append(Candidate(object_id=task.object_id, T=T[i], provenance=prov))
    return out


class RegionSampler:
    """Shared options of the region samplers.

    ``yaw_range_deg``: [min, max) yaw about the vertical (deg, relative to the current
    orientation); ``clearance`` (m): height above the support at release (the candidate itself
    rests on the support, the forecast of where the object settles; the clearance is in its
    provenance as ``release_m`` for the planner);
    ``inset_inside``/``inset_on``: the region polygon is shrunk by this fraction of the object's
    radius; ``sector_half_angle_deg``: half width of the sector for directional relations;
    ``band_width`` (m): radial width of a band without a ``max_gap``; ``base_yaw`` (rad): the
    robot base's yaw in the world.
    """

    name = "region"

    config_class: type = UniformSamplerConfig

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of the sampler's ``config_class`` (``fgs_samplers.config``),
        declared there once."""
        o = self.options = component_options(self.config_class, options, f"sampler={self.name}")
        lo, hi = (float(v) for v in o.yaw_range_deg)  # a [low, high] pair: its domain (fgs_samplers.config)
        self.yaw_lo, self.yaw_hi = math.radians(lo), math.radians(hi)

    def region(self, scene: Scene, task: TaskSpec) -> tuple[TargetRegion, ObjectGeometry]:
        """The target region of ``task`` and the moved object's geometry."""
        # the options extend RegionOptions; the forecast rests on the surface (clearance 0): the
        # release height above it is the planner's, from each candidate's ``release_m``
        return target_region(scene, task, dataclasses.replace(self.options, clearance=0.0))

    def describe_room(self, scene: Scene, task: TaskSpec) -> dict:
        """The room in the task's target region (``fgs_core.geometry.occupancy.room_report``), measured
        as ``sampler=free_space`` with this sampler's region options and its own defaults
        would: what a ``no_feasible_candidate`` episode's error and record report."""
        from fgs_samplers.config import _RegionOptions
        from fgs_samplers.free_space import FreeSpaceSampler

        shared = {f.name: getattr(self.options, f.name) for f in dataclasses.fields(_RegionOptions)}
        return FreeSpaceSampler(**shared).describe_room(scene, task)

    def yaw_of(self, u: np.ndarray) -> np.ndarray:
        return self.yaw_lo + np.asarray(u, dtype=float) * (self.yaw_hi - self.yaw_lo)

    def unit_samples(self, n: int, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def sample(self, scene: Scene, task: TaskSpec, n: int, rng: np.random.Generator) -> list[Candidate]:
        """``n`` candidates of ``task.object_id`` over the task's target region."""
        if n <= 0:
            return []
        region, obj = self.region(scene, task)
        u = self.unit_samples(int(n), rng)
        return make_candidates(task, obj, region, region.map_unit(u[:, :2]), self.yaw_of(u[:, 2]), self.name, release=self.options.clearance)


class UniformSampler(RegionSampler):
    """Independent uniform samples of (x, y) over the region's area and of yaw."""

    name = "uniform"
    config_class = UniformSamplerConfig

    def unit_samples(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return rng.random((n, 3))


class SobolSampler(RegionSampler):
    """Scrambled Sobol points (scipy.stats.qmc) in (x, y, yaw), the scrambling seeded from the
    rng; the first n points of a 2^m sequence, so any n keeps the low-discrepancy prefix."""

    name = "sobol"
    config_class = SobolSamplerConfig

    def unit_samples(self, n: int, rng: np.random.Generator) -> np.ndarray:
        from scipy.stats import qmc

        seed = int(rng.integers(0, 2**63 - 1))
        eng = qmc.Sobol(d=3, scramble=True, rng=np.random.default_rng(seed))
        m = max(int(math.ceil(math.log2(max(n, 2)))), 1)
        return eng.random_base2(m)[:n]


class GridSampler(RegionSampler):
    """A regular lattice over the region (a square lattice in x,y for polygons, a polar one
    for bands) times ``yaw_steps`` evenly spaced yaws, thinned evenly to exactly n.

    ``random_offset``: shift the lattice and the yaws by one random fraction of a cell, drawn
    from the rng (a randomly shifted grid); False makes the sampler deterministic."""

    name = "grid"
    config_class = GridSamplerConfig

    @property
    def deterministic(self) -> bool:
        return not self.options.random_offset

    def sample(self, scene: Scene, task: TaskSpec, n: int, rng: np.random.Generator) -> list[Candidate]:
        if n <= 0:
            return []
        region, obj = self.region(scene, task)
        n_yaw = min(self.options.yaw_steps, n)
        n_xy = int(math.ceil(n / n_yaw))
        off = rng.random(3) if self.options.random_offset else np.full(3, 0.5)
        xy = self._lattice(region, n_xy, off[:2])
        span = self.yaw_hi - self.yaw_lo
        full_turn = abs(span - 2 * math.pi) < 1e-9
        if full_turn or n_yaw == 1:
            yaws = self.yaw_lo + (np.arange(n_yaw) + off[2]) * span / n_yaw
        else:
            yaws = self.yaw_lo + np.linspace(0, 1, n_yaw) * span
        XY = np.repeat(xy, n_yaw, axis=0)
        Y = np.tile(yaws, len(xy))
        keep = _even_subset(len(XY), n)
        return make_candidates(task, obj, region, XY[keep], Y[keep], self.name, release=self.options.clearance)

    @staticmethod
    def _lattice(region: TargetRegion, count: int, off: np.ndarray) -> np.ndarray:
        if region.kind == "band":
            # polar lattice in the unit square of the band's area-uniform map
            side = int(math.ceil(math.sqrt(count)))
            g = (np.stack(np.meshgrid(np.arange(side), np.arange(side), indexing="ij"), -1).reshape(-1, 2) + off) / side
            return region.map_unit(g)[_even_subset(side * side, count)]
        lo, hi = region.bounds()
        area = abs(polygon_area(region.polygon))
        step = math.sqrt(max(area, 1e-8) / max(count, 1))
        for _ in range(40):
            xs = lo[0] + (np.arange(int((hi[0] - lo[0]) / step) + 2) + off[0] - 0.5) * step
            ys = lo[1] + (np.arange(int((hi[1] - lo[1]) / step) + 2) + off[1] - 0.5) * step
            pts = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)
            pts = pts[region.contains(pts)]
            if len(pts) >= count:
                return pts[_even_subset(len(pts), count)]
            step *= 0.85
        # a sliver of a region: fall back to its area-uniform map on a 1-D lattice
        return region.map_unit(np.c_[(np.arange(count) + off[0]) / count, np.full(count, 0.5)])


def _even_subset(m: int, n: int) -> np.ndarray:
    """n indices spread evenly over range(m) (all of them, repeated if n > m)."""
    if n >= m:
        return np.arange(n) % m
    return np.round(np.linspace(0, m - 1, n)).astype(int)
