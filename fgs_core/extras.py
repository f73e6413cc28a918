"""Optional dependencies imported on demand, with an error that names the extra to install."""

from __future__ import annotations

import contextlib
import importlib
import os
from types import ModuleType
from typing import Iterator

from fgs_core.errors import ConfigError

__all__ = ["CALIBRATE_EXTRA", "import_cv2_aruco", "import_quietly", "quiet_output"]

CALIBRATE_EXTRA = "pip install 'forecast-gs[calibrate]'"


def import_cv2_aruco(feature: str, needs: str):
    """The cv2 module with ``cv2.aruco.<needs>``, or a ``ConfigError`` saying that ``feature``
    needs OpenCV and naming the extra."""
    try:
        import cv2
    except ImportError as exc:
        raise ConfigError(f"{feature} needs OpenCV: {CALIBRATE_EXTRA} ({exc})") from None
    if not hasattr(cv2, "aruco") or not hasattr(cv2.aruco, needs):
        raise ConfigError(f"{feature} needs OpenCV >= 4.7 with the aruco module (cv2.aruco.{needs}): {CALIBRATE_EXTRA}")
    return cv2


@contextlib.contextmanager
def quiet_output() -> Iterator[None]:
    """Silence what C code prints on the process's stdout and stderr (file descriptors 1 and 2)
    for the duration: PyBullet's build line, URDF importer warnings. Python exceptions still
    propagate; where there are no real descriptors (a captured stream), nothing changes."""
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # pragma: no cover - no real file descriptors
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


def import_quietly(module: str, install: str) -> ModuleType:
    """Import ``module`` with its start-up prints silenced (``quiet_output``), or raise an
    ``ImportError`` that says what to install (``install``, e.g. "pip install 'forecast-gs[sim]'")."""
    try:
        with quiet_output():
            return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(f"{module} is not installed: {install} ({exc})") from exc
