"""Registers the selectors of fgs_selectors."""

from fgs_core.hookspecs import hookimpl

from fgs_selectors.config import AutoSelectorConfig


@hookimpl
def fgs_register_components(registry):
    registry.add("selector", "auto", AutoSelectorConfig)
