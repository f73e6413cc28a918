"""Differentiable Gaussian rasterization on the CPU (compiled kernel), with an optional gsplat
backend on CUDA machines.

``rasterize(params..., camera)`` returns ``(values (H,W,C), depth (H,W), alpha (H,W))``:
``values`` are the per-Gaussian channels (colour, features) alpha-composited front to back
(view-dependent colour is evaluated per view before: ``GaussianModel.view_colors`` at
``PinholeView.center``, ``fgs_gaussian.sh``),
``depth`` the composited camera-z (metres, not divided by alpha) and ``alpha`` the accumulated
opacity. Gradients flow to means, unit quaternions (w, x, y, z), scales (standard deviations,
metres), opacities in [0,1] and values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from fgs_gaussian import _ext


@dataclass(frozen=True)
class PinholeView:
    """The camera of one rendered view: ``viewmat`` 4x4 world-to-camera (OpenCV frame)."""

    viewmat: np.ndarray
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def from_camera(cls, camera) -> "PinholeView":
        """From an ``fgs_core.types.CameraInfo``."""
        K = np.asarray(camera.K, dtype=float)
        return cls(
            viewmat=np.linalg.inv(np.asarray(camera.T_world_cam, dtype=float)),
            fx=float(K[0, 0]), fy=float(K[1, 1]), cx=float(K[0, 2]), cy=float(K[1, 2]),
            width=int(camera.width), height=int(camera.height),
        )

    @property
    def center(self) -> np.ndarray:
        """(3,) the camera centre in the world frame (where view-dependent colour is seen from)."""
        return np.linalg.inv(np.asarray(self.viewmat, dtype=float))[:3, 3]

    def viewmat_tensor(self) -> torch.Tensor:
        return torch.as_tensor(np.asarray(self.viewmat, dtype=np.float64))


class _RasterizeCPU(torch.autograd.Function):
    @staticmethod
    def forward(ctx, means, quats, scales, opacities, values, view, cam, near, stats):
        out_v, out_d, out_a = view.forward(
            means.detach(), quats.detach(), scales.detach(), opacities.detach(), values.detach(),
            cam.viewmat_tensor(), cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height, near,
        )
        ctx.view = view
        ctx.stats = stats
        return out_v, out_d, out_a

    @staticmethod
    def backward(ctx, g_v, g_d, g_a):
        gm, gq, gs, go, gval, g2d = ctx.view.backward(
            g_v if g_v is not None else torch.zeros(0),
            g_d if g_d is not None else torch.zeros(0),
            g_a if g_a is not None else torch.zeros(0),
        )
        if ctx.stats is not None:
            ctx.stats.append(g2d)
        return gm, gq, gs, go, gval, None, None, None, None


class CPURasterizer:
    """Holds one compiled ``View`` (its reusable buffers) per view slot.

    Outputs of ``render`` are overwritten by the next render of the same slot; call with a
    distinct ``slot`` for views whose outputs must live at the same time (one per training
    camera), or clone them.
    """

    def __init__(self, near: float = 0.01) -> None:
        self._ext = _ext.load()
        self._views: dict = {}
        self.near = float(near)

    def view(self, slot):
        v = self._views.get(slot)
        if v is None:
            v = self._views[slot] = self._ext.View()
        return v

    def render(self, means, quats, scales, opacities, values, cam: PinholeView, slot=0, grad_stats: list | None = None):
        """Composite ``values`` (N,C); see the module docstring. ``grad_stats``, when given,
        receives the (N,2) gradient of the loss with respect to the projected means after
        backward (for densification)."""
        if values.shape[1] == 0:
            raise ValueError("values must have at least one channel")
        return _RasterizeCPU.apply(means, quats, scales, opacities, values, self.view(slot), cam, self.near, grad_stats)

    def radii(self, slot=0) -> torch.Tensor:
        return self.view(slot).radii()

    def stats(self, slot=0) -> tuple[int, int]:
        nvis, entries = self.view(slot).stats()
        return int(nvis), int(entries)


def gsplat_available() -> bool:
    """True when gsplat is importable and CUDA is usable."""
    if not torch.cuda.is_available():
        return False
    try:
        import gsplat  # noqa: F401
    except Exception:
        return False
    return True


class GsplatRasterizer:
    """The same contract as ``CPURasterizer.render`` through gsplat (CUDA only)."""

    def __init__(self, near: float = 0.01) -> None:
        if not gsplat_available():
            raise ImportError("backend='gsplat' needs CUDA and gsplat (pip install gsplat); use backend='cpu'")
        import gsplat

        self._gsplat = gsplat
        self.near = float(near)

    def render(self, means, quats, scales, opacities, values, cam: PinholeView, slot=0, grad_stats=None):
        dev = torch.device("cuda")
        K = torch.tensor([[cam.fx, 0, cam.cx], [0, cam.fy, cam.cy], [0, 0, 1]], dtype=torch.float32, device=dev)
        vm = torch.as_tensor(np.asarray(cam.viewmat, dtype=np.float32), device=dev)
        vals = values.to(dev)
        C = vals.shape[1]
        rendered, alpha, _ = self._gsplat.rasterization(
            means.to(dev), quats.to(dev), scales.to(dev), opacities.reshape(-1).to(dev), vals,
            vm[None], K[None], cam.width, cam.height, near_plane=self.near, render_mode="RGB+D",
            sh_degree=None, packed=False,
        )
        out = rendered[0]
        return out[..., :C].to(values.device), out[..., C].to(values.device), alpha[0, ..., 0].to(values.device)


def make_rasterizer(backend: str = "cpu", near: float = 0.01):
    """``"cpu"`` (the compiled kernel, always available) or ``"gsplat"`` (CUDA)."""
    if backend == "cpu":
        return CPURasterizer(near)
    if backend == "gsplat":
        return GsplatRasterizer(near)
    raise ValueError(f"unknown rasterizer backend {backend!r}; valid: 'cpu', 'gsplat'")
