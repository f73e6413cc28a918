"""Light config module: a dataclass per component, no heavy imports."""

from dataclasses import dataclass


@dataclass
class CenteredScorerConfig:
    """Score candidates by the horizontal distance (metres) of the moved object's centroid from
    the reference object's centroid, times ``weight``; infeasible beyond ``max_distance``."""

    _target_: str = "fgs_example_plugin.scorer.CenteredScorer"
    weight: float = 1.0
    max_distance: float = 0.5
