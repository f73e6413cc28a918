"""Registers ``env=ur_rtde`` (the config only; ur-rtde is imported when an arm is driven)."""

from fgs_core.hookspecs import hookimpl
from fgs_ur.config import URRTDEEnvConfig


@hookimpl
def fgs_register_components(registry):
    registry.add("env", "ur_rtde", URRTDEEnvConfig)
