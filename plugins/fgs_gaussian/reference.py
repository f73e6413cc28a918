"""A small pure-PyTorch Gaussian rasterizer: the reference the compiled kernel is tested against.

It follows the same rules as ``rasterize.cpp`` (EWA projection with a 0.3 px^2 dilation,
the same frustum clamp of the Jacobian, alpha = min(0.99, o * exp(power)), contributions below
1/255 skipped, a pixel stops when its transmittance would fall under 1e-4) but evaluates every
Gaussian at every pixel, so it is only for tiny scenes. Gradients come from autograd.
"""

from __future__ import annotations

import torch

ALPHA_MIN = 1.0 / 255.0
ALPHA_MAX = 0.99
T_MIN = 1e-4
DILATE = 0.3


def quat_to_rotmat(q: torch.Tensor) -> torch.Tensor:
    """(N,4) unit quaternions (w, x, y, z) to (N,3,3) rotation matrices."""
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        ],
        dim=-1,
    ).reshape(q.shape[:-1] + (3, 3))


def project(means, quats, scales, viewmat, fx, fy, cx, cy, width, height, near=0.01):
    """Project Gaussians: returns mean2d (N,2) pixels, conic (N,3) = (a, b, c) of the inverse 2D
    covariance, camera depth z (N,), a visibility mask (N,) and the 2D covariance (N,2,2)."""
    Rv = viewmat[:3, :3]
    tv = viewmat[:3, 3]
    pc = means @ Rv.T + tv
    x, y, z = pc.unbind(-1)
    zs = torch.where(z > near, z, torch.ones_like(z))
    lx_lo = -(cx + 0.15 * width) / fx
    lx_hi = (width - cx + 0.15 * width) / fx
    ly_lo = -(cy + 0.15 * height) / fy
    ly_hi = (height - cy + 0.15 * height) / fy
    tx = torch.clamp(x / zs, lx_lo, lx_hi)
    ty = torch.clamp(y / zs, ly_lo, ly_hi)
    zero = torch.zeros_like(zs)
    J = torch.stack([fx / zs, zero, -fx * tx / zs, zero, fy / zs, -fy * ty / zs], dim=-1).reshape(-1, 2, 3)
    Rq = quat_to_rotmat(quats)
    M = Rq * scales[:, None, :]
    S = M @ M.transpose(1, 2)
    T = J @ Rv
    cov2 = T @ S @ T.transpose(1, 2) + DILATE * torch.eye(2, dtype=means.dtype)
    A, B, C = cov2[:, 0, 0], cov2[:, 0, 1], cov2[:, 1, 1]
    det = A * C - B * B
    conic = torch.stack([C / det, -B / det, A / det], dim=-1)
    u = fx * x / zs + cx
    v = fy * y / zs + cy
    visible = (z > near) & (det > 0)
    return torch.stack([u, v], dim=-1), conic, z, visible, cov2


def rasterize_reference(means, quats, scales, opacities, values, viewmat, fx, fy, cx, cy, width, height, near=0.01):
    """Render (values (H,W,C), depth (H,W), alpha (H,W)) by brute force over all pixels and
    Gaussians. ``quats`` must be unit length, ``scales`` are standard deviations (metres),
    ``opacities`` in [0,1], ``viewmat`` the 4x4 world-to-camera transform."""
    mean2d, conic, z, visible, _ = project(means, quats, scales, viewmat, fx, fy, cx, cy, width, height, near)
    order = torch.argsort(torch.where(visible, z, torch.full_like(z, float("inf"))).detach())
    order = order[visible[order]]
    mean2d, conic, z, op, vals = mean2d[order], conic[order], z[order], opacities[order], values[order]
    ys, xs = torch.meshgrid(torch.arange(height, dtype=means.dtype), torch.arange(width, dtype=means.dtype), indexing="ij")
    pix = torch.stack([xs.reshape(-1), ys.reshape(-1)], dim=-1)  # (P,2)
    d = pix[:, None, :] - mean2d[None, :, :]  # (P,N,2)
    a, b, c = conic[:, 0], conic[:, 1], conic[:, 2]
    power = -0.5 * (a * d[..., 0] ** 2 + c * d[..., 1] ** 2) - b * d[..., 0] * d[..., 1]
    alpha = torch.clamp(op[None, :] * torch.exp(power), max=ALPHA_MAX)
    keep = (power <= 0) & (alpha >= ALPHA_MIN)
    alpha = torch.where(keep, alpha, torch.zeros_like(alpha))
    # a pixel stops before the Gaussian that would take its transmittance under T_MIN
    cum = torch.cumprod(1 - alpha.detach(), dim=1)
    alpha = torch.where(cum >= T_MIN, alpha, torch.zeros_like(alpha))
    one = torch.ones_like(alpha[:, :1])
    Tr = torch.cumprod(torch.cat([one, 1 - alpha[:, :-1]], dim=1), dim=1)
    w = alpha * Tr
    out_v = (w @ vals).reshape(height, width, -1)
    out_d = (w @ z).reshape(height, width)
    out_a = w.sum(dim=1).reshape(height, width)
    return out_v, out_d, out_a


def photometric_loss_reference(img, ref, ssim_weight=0.2):
    """(1 - w) * mean |img - ref| + w * (1 - SSIM) of (H,W,C) images, SSIM with an 11-tap
    Gaussian window (sigma 1.5) and zero padding: the reference of the kernel's loss."""
    import torch.nn.functional as F

    C = img.shape[2]
    k = torch.exp(-0.5 * ((torch.arange(11, dtype=img.dtype) - 5) / 1.5) ** 2)
    k = k / k.sum()
    win = (k[:, None] * k[None, :]).expand(C, 1, 11, 11)
    x, y = img.permute(2, 0, 1)[None], ref.permute(2, 0, 1)[None]

    def blur(t):
        return F.conv2d(t, win, padding=5, groups=C)

    m1, m2 = blur(x), blur(y)
    sxx, syy, sxy = blur(x * x) - m1 * m1, blur(y * y) - m2 * m2, blur(x * y) - m1 * m2
    c1, c2 = 1e-4, 9e-4
    ssim = ((2 * m1 * m2 + c1) * (2 * sxy + c2)) / ((m1 * m1 + m2 * m2 + c1) * (sxx + syy + c2))
    return (1 - ssim_weight) * (img - ref).abs().mean() + ssim_weight * (1 - ssim.mean())
