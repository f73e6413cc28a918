"""Loading pretrained models from local directories: one home for what every
transformers-backed plugin needs (feature extractors, detectors, labellers).

Light: torch and transformers are imported only by ``require_vision``, when a model is about
to be loaded. Nothing is downloaded unless a component's ``local_files_only`` is false.
"""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path
from typing import Any, Callable

import numpy as np

from fgs_core.errors import ConfigError

__all__ = ["VISION_EXTRA", "require_vision", "resolve_model_dir", "load_cached", "read_norm"]

VISION_EXTRA = "pip install 'forecast-gs[vision]'"

_lock = threading.Lock()
_cache: dict[tuple, Any] = {}


def require_vision(component: str):
    """Import torch and transformers and return torch, or raise an ImportError that names
    ``component`` (``features=clip``) and the extra to install."""
    try:
        import torch
        import transformers  # noqa: F401  (checked here so the message names the extra)
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(f"{component} needs torch and transformers: {VISION_EXTRA}") from e
    return torch


def resolve_model_dir(model_path: str | os.PathLike | None, component: str, option: str, local_files_only: bool = True) -> str:
    """Check ``model_path`` (the value of the config key ``option``, e.g.
    ``labeller.model_path``) for ``component`` and return it as a string.

    With ``local_files_only`` (the default) it must be a directory holding ``config.json`` (a
    model saved with ``save_pretrained``); otherwise it is passed through to transformers as a
    hub id, which may download it. The errors name the directory looked in, the extra to
    install and the switch that allows a download (``<group>.local_files_only=false``).
    """
    switch = f"{option.split('.')[0]}.local_files_only=false"
    if model_path is None or str(model_path).strip() == "":
        raise ConfigError(
            f"{component} needs {option}: a local directory with a model saved by transformers "
            f"(config.json and weights; {VISION_EXTRA}); no weights are downloaded unless {switch}, "
            f"with a hub id as {option}"
        )
    p = Path(os.path.expanduser(str(model_path)))
    if p.is_dir() and (p / "config.json").is_file():
        return str(p)
    if local_files_only:
        what = "does not exist" if not p.exists() else "has no config.json (not a saved transformers model)"
        raise ConfigError(
            f"{component}: the model directory {str(p.resolve())!r} ({option}={str(model_path)!r}) {what}; "
            f"save a model there with transformers ({VISION_EXTRA}), or set {switch} to let transformers "
            f"fetch a hub id"
        )
    return str(model_path)


def load_cached(key: tuple, loader: Callable[[], Any]) -> Any:
    """Call ``loader`` once per ``key`` in this process and keep the result (a model is loaded
    once however many components use it)."""
    with _lock:
        if key not in _cache:
            _cache[key] = loader()
        return _cache[key]


def read_norm(model_dir: str, default_mean, default_std) -> tuple[np.ndarray, np.ndarray]:
    """Image mean and std from the model's ``preprocessor_config.json`` when present."""
    path = Path(model_dir) / "preprocessor_config.json"
    mean, std = default_mean, default_std
    if path.is_file():
        try:
            data = json.loads(path.read_text())
            mean = data.get("image_mean", mean)
            std = data.get("image_std", std)
        except (OSError, ValueError):
            pass
    return np.asarray(mean, dtype=np.float32), np.asarray(std, dtype=np.float32)
