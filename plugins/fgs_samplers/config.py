"""Configs of the samplers (dataclasses only; nothing heavy is imported here).

Every sampler draws the moved object's centroid over the task's target region (a container's
interior, a support surface, a band around the reference) and a yaw about the vertical; see
``fgs_samplers.region`` and ``docs/samplers.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

from fgs_core.options import finite, in_range, non_negative, positive
from fgs_core.relations import RegionOptions


@dataclass
class _RegionOptions(RegionOptions):
    """The region options every region sampler shares: ``fgs_core.relations.RegionOptions``
    (the insets, ``clearance``, the sector, the band, ``base_yaw``), declared there once, and the
    yaw range drawn from."""

    yaw_range_deg: list[float] = finite(factory=lambda: [-180.0, 180.0], pair=True)  # [min, max] yaw about z, deg, relative to the current orientation


@dataclass
class UniformSamplerConfig(_RegionOptions):
    """Independent uniform (x, y) over the region's area and yaw."""

    _target_: str = "fgs_samplers.samplers.UniformSampler"


@dataclass
class SobolSamplerConfig(_RegionOptions):
    """Scrambled Sobol (x, y, yaw), scrambling seeded from the episode's rng."""

    _target_: str = "fgs_samplers.samplers.SobolSampler"


@dataclass
class GridSamplerConfig(_RegionOptions):
    """A lattice over the region times yaw_steps yaws, thinned evenly to num_candidates."""

    _target_: str = "fgs_samplers.samplers.GridSampler"
    yaw_steps: int = positive(8)
    random_offset: bool = True  # shift the lattice by a random fraction of a cell (from the rng)


@dataclass
class CemSamplerConfig(_RegionOptions):
    """Cross-entropy refinement: `rounds` rounds of `n` samples, each drawn from a Gaussian
    fitted to the `elite_fraction` best so far (scored by `scorer`)."""

    _target_: str = "fgs_samplers.cem.CemSampler"
    rounds: int = positive(4)
    elite_fraction: float = in_range(0.2, 0.0, 1.0, lo_open=True)
    init: str = "sobol"  # first round: uniform or sobol
    min_std_m: float = non_negative(0.004)  # floor of the position standard deviation, m
    min_std_yaw_deg: float = non_negative(5.0)  # floor of the yaw standard deviation, deg
    # The scorer used to rank each round: a config with _target_ (instantiated by Hydra), or
    # null for a composite of constraints + workspace + support + fcl.
    scorer: Optional[Any] = None


@dataclass
class FreeSpaceSamplerConfig(_RegionOptions):
    """Candidates on the free cells of an occupancy map (``fgs_core.geometry.occupancy``) inside the
    target region: cells of `cell_m` times `yaw_steps` yaws, kept where the footprint stays in
    the workspace, `clearance_m` from every other object's footprint, and the placement
    relation's energy is at most `max_energy`; n of them drawn at random (all, best first, when
    fewer)."""

    _target_: str = "fgs_samplers.free_space.FreeSpaceSampler"
    cell_m: float = positive(0.01)  # m, side of a map cell (the lattice is shifted by a random fraction of it)
    yaw_steps: int = positive(8)  # yaws tried per cell, evenly over yaw_range_deg
    clearance_m: float = non_negative(0.01)  # m, gap kept between the moved footprint and every other object's (then half of it, then 0 m, where that leaves fewer than n)
    max_energy: float = non_negative(0.0)  # m, the placement relation's energy a free cell must meet
