"""Finding the loader of a recorded observation: the ``fgs_load_observation`` hook.

Every plugin may implement the firstresult hook; the first loader that recognises the path
wins. This package's own loaders (capture folder, nerfstudio) are hook implementations like
any third party's, registered by ``fgs_recorded.plugin``.
"""

from __future__ import annotations

import os
from typing import Any, Mapping

from fgs_core.interfaces import ObservationError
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
    if not path:
        raise ObservationError("no observation path given: set observation=PATH (a capture folder or transforms.json)")
    path = os.path.expanduser(str(path))
    if not os.path.exists(path):
        raise ObservationError(f"observation {path!r} does not exist; give a capture folder or a transforms.json")
    if system is None:
        from fgs_core.registry import get_plugin_system

        system = get_plugin_system()
    obs = system.hook.fgs_load_observation(path=path, config=dict(options or {}))
    if obs is None:
        obs = load_builtin(path, options)
    if obs is None:
        raise ObservationError(f"no observation loader recognises {path!r}; known formats: " + "; ".join(FORMATS))
    if not isinstance(obs, Observation):
        raise ObservationError(f"the loader for {path!r} returned {type(obs).__name__}, not an Observation")
    return obs
