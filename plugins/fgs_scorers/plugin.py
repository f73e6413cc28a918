"""Registers the scorers of fgs_scorers."""

from fgs_core.hookspecs import hookimpl
from fgs_scorers.config import (
    CompositeScorerConfig,
    ConstraintsScorerConfig,
    FclScorerConfig,
    PyBulletScorerConfig,
    SupportScorerConfig,
    WorkspaceScorerConfig,
)


@hookimpl
def fgs_register_components(registry):
    registry.add("scorer", "constraints", ConstraintsScorerConfig)
    registry.add("scorer", "workspace", WorkspaceScorerConfig)
    registry.add("scorer", "support", SupportScorerConfig)
    registry.add("scorer", "fcl", FclScorerConfig)
    registry.add("scorer", "pybullet", PyBulletScorerConfig)
    registry.add("scorer", "composite", CompositeScorerConfig)
