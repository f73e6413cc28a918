"""The calibration plugin: it contributes the ``fgs calibrate`` command (``fgs_core/cli.py``
imports ``fgs_calibrate.calibrate`` when the command runs) and no pipeline component, so it
registers none; listing it here makes ``fgs plugins --json`` show its distribution."""

from __future__ import annotations

from fgs_core.hookspecs import hookimpl


@hookimpl
def fgs_register_components(registry) -> None:  # noqa: ARG001 - no component kind to add
    return None
