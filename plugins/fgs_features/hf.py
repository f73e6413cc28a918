"""Shared code of the transformers-backed extractors (``clip``, ``dinov2``): image
preprocessing and upsampling patch features to per-pixel features (loading a model from a
local directory is ``fgs_core.models``)."""

from __future__ import annotations

import numpy as np

from fgs_core.models import load_cached, read_norm, require_vision, resolve_model_dir  # re-exported: one home in the core

__all__ = ["require_vision", "resolve_model_dir", "load_cached", "preprocess", "patch_grid_to_pixels", "read_norm"]

def preprocess(rgb: np.ndarray, short_side: int, patch: int, mean: np.ndarray, std: np.ndarray):
    """(H,W,3) uint8 -> (1,3,h,w) float tensor, resized so the short side is about
    ``short_side`` and both sides are multiples of ``patch``, then normalised."""
    torch = require_vision("features=clip and features=dinov2")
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
    require_vision("features=clip and features=dinov2")
    import torch.nn.functional as F

    gh, gw = grid
    t = tokens.reshape(gh, gw, -1).permute(2, 0, 1)[None].float()
    up = F.interpolate(t, size=size, mode="bilinear", align_corners=False)[0].permute(1, 2, 0)
    up = F.normalize(up, dim=-1)
    return up.contiguous().numpy().astype(np.float32, copy=False)
