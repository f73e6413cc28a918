"""Registers the ReKep-style baseline's components."""

from fgs_core.hookspecs import hookimpl


@hookimpl
def fgs_register_components(registry):
    from fgs_rekep.config import ReKepCostScorerConfig, ReKepSubgoalConfig

    registry.add("sampler", "rekep", ReKepSubgoalConfig)
    registry.add("scorer", "rekep_cost", ReKepCostScorerConfig)
