"""Registers the selectors of fgs_selectors."""

from fgs_core.hookspecs import hookimpl
from fgs_selectors.config import AutoSelectorConfig, HumanSelectorConfig, OracleSelectorConfig


@hookimpl
def fgs_register_components(registry):
    registry.add("selector", "auto", AutoSelectorConfig)
    registry.add("selector", "human", HumanSelectorConfig)
    registry.add("selector", "oracle", OracleSelectorConfig)
