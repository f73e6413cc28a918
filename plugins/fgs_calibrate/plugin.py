"""The calibration plugin: it contributes the ``fgs calibrate`` command
(``fgs_calibrate.command``) and no pipeline component. The implementation
(``fgs_calibrate.calibrate``) and OpenCV are imported when the command runs."""

from __future__ import annotations

from fgs_core.hookspecs import hookimpl


@hookimpl
def fgs_add_commands():
    from fgs_calibrate.command import CALIBRATE

    return [CALIBRATE]
