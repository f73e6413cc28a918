"""The plugin module named by the entry point: it registers the components."""

from fgs_core import hookimpl


@hookimpl
def fgs_register_components(registry):
    from fgs_example_plugin.config import CenteredScorerConfig

    registry.add("scorer", "example_centered", CenteredScorerConfig)
