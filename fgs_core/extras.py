"""Optional dependencies imported on demand, with an error that names the extra to install."""

from __future__ import annotations

from fgs_core.interfaces import ConfigError

__all__ = ["CALIBRATE_EXTRA", "import_cv2_aruco"]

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
