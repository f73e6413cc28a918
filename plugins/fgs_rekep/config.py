"""Configs of the ReKep-style baseline (no heavy imports)."""

from __future__ import annotations

from dataclasses import dataclass

from fgs_core.options import finite, non_negative, positive


@dataclass
class ReKepSubgoalConfig:
    """``sampler=rekep``: one subgoal from keypoint constraints.

    ``object_keypoints``/``reference_keypoints``: keypoints per object (k-means over position
    and colour, snapped to the nearest observed point). ``feature_weight``: weight of colour
    (or semantic features) against position (metres) in the clustering. The subgoal solver
    minimises constraint cost + ``collision_weight`` * collision cost + ``reach_weight`` *
    reachability cost over (dx, dy, dz, yaw) with scipy's ``dual_annealing``
    (``global_iterations``) then ``minimize`` (``local_method``). ``reach_radius`` (m) is the
    arm's comfortable reach from the base at ``base_xy``; ``clearance`` (m) the keypoint
    clearance to other objects' points.
    """

    _target_: str = "fgs_rekep.subgoal.ReKepSubgoalSampler"
    object_keypoints: int = positive(4)
    reference_keypoints: int = positive(6)
    feature_weight: float = non_negative(0.05)
    global_iterations: int = positive(60)
    local_method: str = "L-BFGS-B"
    collision_weight: float = non_negative(5.0)
    reach_weight: float = non_negative(1.0)
    reach_radius: float = positive(0.80)
    base_xy: tuple[float, float] = finite((0.0, 0.0), length=2)
    clearance: float = non_negative(0.01)
    search_radius: float = positive(0.35)


@dataclass
class ReKepCostScorerConfig:
    """``scorer=rekep_cost``: reports the subgoal's solved keypoint cost; filters nothing
    (ReKep does not verify a final state before acting)."""

    _target_: str = "fgs_rekep.subgoal.ReKepCostScorer"
