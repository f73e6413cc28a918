"""Configs of the scorers (dataclasses only; nothing heavy is imported here).

Every scorer returns one ``Score`` per candidate, lower is better; terms are named ``E_<kind>``
(relation energies, m), ``E`` (their weighted sum) and ``Phi_<name>`` (feasibility
penalties, m or m-equivalents). ``reject_above``: a candidate whose total exceeds it is
marked infeasible with the reason (null: never). See docs/scorers.md and docs/relations.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from fgs_core.options import finite, in_range, non_negative, positive


@dataclass
class ConstraintsScorerConfig:
    """E = sum_k w_k E_k over the task's relations."""

    _target_: str = "fgs_scorers.constraints.ConstraintsScorer"
    weights: dict[str, float] = non_negative(factory=dict)  # relation kind -> multiplier of its weight
    params: dict[str, Any] = field(default_factory=dict)  # relation kind -> default parameters
    reject_above: Optional[float] = non_negative(0.05)  # m, on the placement relation's energy
    reject_secondary_above: Optional[float] = non_negative(None)  # m, on every other relation's (null: rank only)
    base_yaw: float = finite(0.0)  # rad, the robot base's yaw in the world


@dataclass
class WorkspaceScorerConfig:
    """Phi_workspace: distance outside the workspace box and the reach annulus of the base."""

    _target_: str = "fgs_scorers.workspace.WorkspaceScorer"
    base_xyz: list[float] = finite(factory=lambda: [0.0, 0.0, 0.0], length=3)
    min_reach: float = non_negative(0.20)  # m, horizontal
    max_reach: float = positive(0.80)  # m, horizontal
    margin: float = non_negative(0.0)  # m, shrink the workspace box
    reject_above: Optional[float] = non_negative(0.01)  # m


@dataclass
class SupportScorerConfig:
    """Phi_support: centre of mass over the support polygon, overhang, tilt, height gap, and a
    small preference for room between the footprint and the support's edge."""

    _target_: str = "fgs_scorers.support.SupportScorer"
    margin: float = non_negative(0.005)
    height_tol: float = non_negative(0.015)
    w_com: float = non_negative(1.0)
    w_overhang: float = non_negative(1.0)
    w_tilt: float = non_negative(1.0)
    w_gap: float = non_negative(1.0)
    preferred_room: float = non_negative(0.05)  # m between the footprint and the support's edge wanted
    w_room: float = non_negative(0.2)  # weight of the shortfall; 0 turns the preference off
    min_coverage: Optional[float] = in_range(0.75, 0.0, 1.0)  # fraction of the footprint's area that must lie over the support (null: never rejected)
    coverage_tolerance: float = non_negative(0.008)  # m: a footprint point this close outside the support still counts as over it
    reject_above: Optional[float] = non_negative(None)


@dataclass
class FclScorerConfig:
    """Phi_collision and Phi_clearance with python-fcl (pip install forecast-gs[collision])."""

    _target_: str = "fgs_scorers.collision.FclScorer"
    clearance: float = non_negative(0.01)  # m, wanted free space around the object
    tolerance: float = non_negative(0.004)  # m, contact allowed (the object's collision core is shrunk by it)
    voxel: float = positive(0.005)  # m, voxel size of containers' collision geometry
    container_geometry: str = "voxels"  # voxels | hull
    w_clearance: float = non_negative(1.0)
    reject_above: Optional[float] = non_negative(0.0)  # m of penetration (any core collision)
    floor_band: float = non_negative(0.012)  # m above the target container's floor left to the analytic floor check
    broad_phase: bool = True  # skip fcl for candidates whose box (grown by clearance) meets no obstacle's box; false: fcl decides every pair


@dataclass
class PyBulletScorerConfig:
    """Phi_physics: displacement while settling in a physics copy of the reconstructed scene
    (pip install forecast-gs[sim])."""

    _target_: str = "fgs_scorers.physics.PyBulletScorer"
    settle_s: float = positive(0.3)  # s of settling simulated per candidate
    timestep: float = positive(0.0041666666666666666)  # s (1/240)
    mass: float = positive(0.1)  # kg of the moved object
    friction: float = non_negative(0.8)
    voxel: float = positive(0.01)  # m, voxel size of containers' collision geometry
    reject_above: Optional[float] = non_negative(0.05)  # m of displacement
    rolling_friction: float = non_negative(0.005)  # m, also spinning friction: resists rolling up to a 5 mm offset
    solver_iterations: int = positive(20)


@dataclass
class CompositeScorerConfig:
    """E + lam * sum_j w_j Phi_j over sub-scorers; rejects with the reasons kept."""

    _target_: str = "fgs_scorers.composite.CompositeScorer"
    scorers: list[Any] = field(default_factory=lambda: ["constraints", "workspace", "fcl", "support"])
    weights: dict[str, float] = non_negative(factory=dict)  # sub-scorer name -> w_j (default 1)
    lam: float = non_negative(1.0)
    reject: dict[str, float] = non_negative(factory=dict)  # term -> threshold
    options: dict[str, Any] = field(default_factory=dict)  # sub-scorer name -> options
