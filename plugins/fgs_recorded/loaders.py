"""Finding the loader of a recorded observation: the ``fgs_load_observation`` hook.

Every plugin may implement the firstresult hook; the first loader that recognises the path
wins. This package's own loaders (capture folder, nerfstudio) are hook implementations like
any third party's, registered by ``fgs_recorded.plugin``.
"""

from __future__ import annotations

from typing import Any, Mapping

from fgs_core.types import Observation

__all__ = ["FORMATS", "load_observation", "load_builtin"]

FORMATS = (
    "a capture folder with capture.json (fgs capture writes one; see docs/real-robot.md)",
    "a nerfstudio dataset: transforms.json with depth_file_path per frame",
)


def load_builtin(path: str, options: Mapping[str, Any] | None = None) -> Observation | None:
    """This package's loaders: a capture folder, then nerfstudio; None when neither fits."""
    from fgs_recorded.capture import is_capture, read_capture
    from fgs_recorded.nerfstudio import is_nerfstudio, read_nerfstudio

    if is_capture(path):
        return read_capture(path, options)
    if is_nerfstudio(path):
        return read_nerfstudio(path, options)
    return None


def load_observation(path: str, options: Mapping[str, Any] | None = None, system: Any = None) -> Observation:
    """Load ``path`` through the plugins' loaders (then this package's, if its plugin is not
    registered); ``ObservationError`` listing the known formats when nobody recognises it."""
    from fgs_core.registry import load_recorded_observation

    return load_recorded_observation(path, options, system=system, fallback=load_builtin, formats=FORMATS)
