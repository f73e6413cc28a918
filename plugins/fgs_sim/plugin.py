"""Registers the simulated world as ``env=sim``."""

from fgs_core.hookspecs import hookimpl

from fgs_sim.config import SimEnvConfig


@hookimpl
def fgs_register_components(registry):
    registry.add("env", "sim", SimEnvConfig)
