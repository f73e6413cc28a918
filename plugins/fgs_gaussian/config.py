"""Config of the Gaussian representation (dataclasses only; no heavy imports)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional

from fgs_core.options import in_range, non_negative, positive


@dataclass
class GaussianConfig:
    """``representation=gaussian``: semantic 3D Gaussian splatting fitted to the RGB-D views.

    Fitting: ``iterations`` optimiser steps over all views, Adam with per-group learning rates;
    loss = (1 - ssim_weight) * L1 + ssim_weight * (1 - SSIM) on colour, plus
    ``depth_weight`` * masked L1 on depth (metres) when ``depth_supervision``.
    ``depth_supervision=false`` is the "w/o Depth" ablation: no depth in the initialisation
    (``random_init_points`` Gaussians spread inside the workspace) and no depth loss.
    Working resolution: the fit runs on the views downscaled by the smallest integer factor
    that brings their total pixel count to at most ``fit_pixels`` (0: full resolution; the
    default keeps env=sim's four 320x240 views whole and fits one 1280x720 view at 640x360).
    Renders of the scene (forecasts, checks) are drawn at any camera's full size.
    Initialisation back-projects every ``init_stride``-th pixel of every view and keeps at most
    ``max_gaussians`` after voxel thinning (``init_voxel`` metres), split between the objects,
    the rest of the workspace (the table) and what lies outside it (floor, walls, the backdrop
    behind pixels without depth) by the pixels each covers, so that none is left empty. Densification (clone/split
    of Gaussians whose screen-space gradient exceeds ``densify_grad_threshold``) runs every
    ``densify_every`` steps between ``densify_from`` and ``densify_until``; Gaussians whose
    opacity falls below ``prune_opacity`` are removed. With ``prune_floaters``, the fit ends by
    removing the floaters: Gaussians outside the workspace grown by ``floater_margin_m`` that
    no view's depth supports within ``floater_tolerance_m`` (``fgs_gaussian.floaters``); the
    count is ``fit.floaters_pruned`` in ``episode.json``.
    Features: per-pixel features of the ``features`` component are compressed to
    ``feature_dim`` channels and distilled into each Gaussian (visibility-weighted mean of the
    features it projects onto, the minimiser of the paper's L_feat).
    Objects: Gaussians whose best label score exceeds ``label_threshold`` are grouped per label
    and split into spatial clusters (``cluster_radius`` metres, at least
    ``min_cluster_size`` Gaussians).
    ``background``: the RGB colour in [0,1] behind all Gaussians; null estimates it from the
    pixels without depth (sky, far plane). ``backend``: ``cpu`` (compiled kernel) or ``gsplat`` (CUDA only). ``num_threads`` 0 keeps
    torch's setting.
    ``sh_degree``: the fit learns degree 0 (view-independent colour) only; PLY files of degree
    1 to 3 are read, rendered and written back (``fgs_gaussian.ply``). ``ply_normals``: the
    exported ``scene.ply`` has ``nx ny nz`` properties (zeros, as the 3DGS trainer writes them)
    for tools that expect them; off, the file has none.
    """

    _target_: str = "fgs_gaussian.representation.GaussianRepresentation"
    iterations: int = positive(80)
    depth_supervision: bool = True
    backend: str = "cpu"
    sh_degree: int = in_range(0, 0, 3)
    feature_dim: int = positive(16)
    max_gaussians: int = positive(30000)
    fit_pixels: int = non_negative(320000)
    init_stride: int = positive(2)
    init_voxel: float = positive(0.003)
    random_init_points: int = non_negative(20000)
    lr_means: float = non_negative(0.0001)
    lr_scales: float = non_negative(0.005)
    lr_quats: float = non_negative(0.001)
    lr_opacity: float = non_negative(0.05)
    lr_colors: float = non_negative(0.01)
    ssim_weight: float = non_negative(0.2)
    depth_weight: float = non_negative(1.0)
    densify: bool = True
    densify_from: int = non_negative(20)
    densify_until: int = non_negative(60)
    densify_every: int = positive(20)
    densify_grad_threshold: float = non_negative(0.02)
    prune_opacity: float = in_range(0.02, 0.0, 1.0)
    prune_floaters: bool = True
    floater_margin_m: float = non_negative(0.05)  # m, the workspace box grown by this before a Gaussian counts as outside
    floater_tolerance_m: float = non_negative(0.02)  # m, off the observed depth along the ray (or twice the Gaussian's size) still supports it
    label_threshold: float = in_range(0.5, 0.0, 1.0)
    cluster_radius: float = non_negative(0.012)
    min_cluster_size: int = non_negative(30)
    background: Optional[List[float]] = in_range(None, 0.0, 1.0)
    num_threads: int = non_negative(0)
    seed: int = non_negative(0)
    text_encoder: Optional[str] = None
    ply_normals: bool = False
    # What a forecast shows where the moved object was (fgs_gaussian.vacate; only the scenes
    # `transform` returns, never the observed scene or any object's geometry): the background
    # Gaussians within this many metres of the object's x,y hull that have its colour (its rim:
    # mask edges, its contact line) move with it (0: none) ...
    forecast_rim_m: float = non_negative(0.015)
    # ... and its old footprint is covered with flat Gaussians continuing the surface around it
    # (the surface no view saw under it; false: the background colour shows through)
    forecast_fill: bool = True
