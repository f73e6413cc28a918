"""Registers the planners of fgs_planners (config classes only; nothing heavy is imported)."""

from fgs_core.hookspecs import hookimpl
from fgs_planners.config import OmplPlannerConfig, PlacoOmplPlannerConfig, PlacoPlannerConfig


@hookimpl
def fgs_register_components(registry):
    registry.add("planner", "placo", PlacoPlannerConfig)
    registry.add("planner", "ompl", OmplPlannerConfig)
    registry.add("planner", "placo_ompl", PlacoOmplPlannerConfig)
