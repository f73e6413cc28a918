"""Shared code of the transformers-backed extractors (``clip``, ``dinov2``): loading a model
from a local directory once per process, image preprocessing, and upsampling patch features
to per-pixel features."""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path
from typing import Any, Callable

import numpy as np

from fgs_core.interfaces import ConfigError

__all__ = ["require_vision", "resolve_model_dir", "load_cached", "preprocess", "patch_grid_to_pixels", "read_norm"]

_lock = threading.Lock()
_cache: dict[tuple, Any] = {}


def require_vision():
    """Import torch and transformers, or raise an ImportError naming the extra to install."""
    try:
        import torch
        import transformers  # noqa: F401  (checked here so the message names the extra)
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("features=clip and features=dinov2 need torch and transformers: pip install forecast-gs[vision]") from e
    return torch


def resolve_model_dir(model_path: str | os.PathLike | None, component: str, local_files_only: bool = True) -> str:
    """Check ``model_path`` and return it as a string.

    With ``local_files_only`` (the default) it must be a directory holding ``config.json``
    (a model saved with ``save_pretrained``); otherwise a hub id is passed through to
    transformers, which may download it.
    """
    if model_path is None or str(model_path).strip() == "":
        raise ConfigError(
            f"features={component} needs features.model_path: a local directory with the model saved by "
            "transformers (config.json and weights); no weights are downloaded by default"
        )
    p = Path(os.path.expanduser(str(model_path)))
    if p.is_dir() and (p / "config.json").is_file():
        return str(p)
    if local_files_only:
        what = "does not exist" if not p.exists() else "has no config.json (not a saved transformers model)"
        raise ConfigError(
            f"features.model_path={str(model_path)!r} for features={component} {what}; give a local model "
            "directory, or set features.local_files_only=false to let transformers fetch a hub id"
        )
    return str(model_path)


def load_cached(key: tuple, loader: Callable[[], Any]) -> Any:
    """Call ``loader`` once per ``key`` in this process and keep the result."""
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


def preprocess(rgb: np.ndarray, short_side: int, patch: int, mean: np.ndarray, std: np.ndarray):
    """(H,W,3) uint8 -> (1,3,h,w) float tensor, resized so the short side is about
    ``short_side`` and both sides are multiples of ``patch``, then normalised."""
    torch = require_vision()
    import torch.nn.functional as F

    H, W = rgb.shape[:2]
    s = short_side / min(H, W)
    h = max(patch, int(round(H * s / patch)) * patch)
    w = max(patch, int(round(W * s / patch)) * patch)
    x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)[None].float() / 255.0
    x = F.interpolate(x, size=(h, w), mode="bilinear", align_corners=False, antialias=True)
    x = (x - torch.from_numpy(mean)[None, :, None, None]) / torch.from_numpy(std)[None, :, None, None]
    return x, (h // patch, w // patch)


def patch_grid_to_pixels(tokens, grid: tuple[int, int], size: tuple[int, int]) -> np.ndarray:
    """(N, D) patch tokens on a ``grid`` (rows, cols) -> (H, W, D) float32 unit features,
    bilinearly upsampled to ``size`` (H, W)."""
    require_vision()
    import torch.nn.functional as F

    gh, gw = grid
    t = tokens.reshape(gh, gw, -1).permute(2, 0, 1)[None].float()
    up = F.interpolate(t, size=size, mode="bilinear", align_corners=False)[0].permute(1, 2, 0)
    up = F.normalize(up, dim=-1)
    return up.contiguous().numpy().astype(np.float32, copy=False)
