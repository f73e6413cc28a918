"""Registers the simulated world as ``env=sim`` and its naming stand-in as ``labeller=sim``."""

from fgs_core.hookspecs import hookimpl
from fgs_sim.config import SimEnvConfig, SimLabellerConfig


@hookimpl
def fgs_register_components(registry):
    registry.add("env", "sim", SimEnvConfig)
    registry.add("labeller", "sim", SimLabellerConfig)
