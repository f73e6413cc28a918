"""Spherical-harmonics colour of 3D Gaussians, degrees 0 to 3, in the 3DGS conventions.

Frame and direction: a Gaussian's colour is evaluated at the unit direction from the camera
centre to its mean, in the world frame (the frame of the means), as the 3DGS trainer does.

Coefficients: ``f_dc`` (N,3) is the degree-0 coefficient per channel (R, G, B). ``f_rest``
(N, 3*(K-1)), K = (d+1)^2, holds degrees 1..d *channel-major*, as the 3DGS PLY files store
them: column ``c*(K-1) + j`` is channel ``c``'s coefficient of basis function ``j+1``. Basis
functions are ordered by degree l, then order m = -l..l (index l*l + l + m). The basis is
the real spherical harmonics with the Condon-Shortley phase kept, i.e. for m < 0
sqrt(2) Im Y_l^|m|, for m = 0 Y_l^0, for m > 0 sqrt(2) Re Y_l^m, with Y_l^m the complex
orthonormal harmonics (polar angle from +z, azimuth from +x towards +y). For degree 1 that
is (-c1 y, c1 z, -c1 x), c1 = sqrt(3 / 4 pi): the signs of the 3DGS renderer.

Colour = 0.5 + sum over basis functions of coefficient * basis value; the callers clamp it
(``GaussianModel.view_colors``). The functions here take numpy arrays or torch tensors.
"""

from __future__ import annotations

import math

import numpy as np

SH_C0 = 0.5 / math.sqrt(math.pi)  # Y_0^0
_C1 = math.sqrt(3.0 / (4.0 * math.pi))
_C2 = (math.sqrt(15.0 / (4.0 * math.pi)), math.sqrt(5.0 / (16.0 * math.pi)), math.sqrt(15.0 / (16.0 * math.pi)))
_C3 = (math.sqrt(35.0 / (32.0 * math.pi)), math.sqrt(105.0 / (4.0 * math.pi)), math.sqrt(21.0 / (32.0 * math.pi)),
       math.sqrt(7.0 / (16.0 * math.pi)), math.sqrt(105.0 / (16.0 * math.pi)))

#: number of ``f_rest`` values of each SH degree: 3 channels x ((d+1)^2 - 1) coefficients
REST_COUNTS = {d: 3 * ((d + 1) ** 2 - 1) for d in range(4)}


def degree_of(n_rest: int) -> int:
    """The SH degree of ``n_rest`` ``f_rest`` values; ``ValueError`` naming the valid counts."""
    for d, k in REST_COUNTS.items():
        if k == n_rest:
            return d
    valid = ", ".join(f"{k} (degree {d})" for d, k in REST_COUNTS.items())
    raise ValueError(f"{n_rest} f_rest values match no SH degree; the valid counts are {valid}")


def _stack(parts, like):
    if isinstance(like, np.ndarray):
        return np.stack(parts, axis=-1)
    import torch

    return torch.stack(parts, dim=-1)


def basis(dirs, degree: int):
    """(..., (degree+1)^2) values of the basis functions (ordered as in the module docstring)
    at the unit directions ``dirs`` (..., 3) (x, y, z in the world frame)."""
    if not 0 <= degree <= 3:
        raise ValueError(f"SH degree must be 0..3, got {degree}")
    x, y, z = dirs[..., 0], dirs[..., 1], dirs[..., 2]
    out = [x * 0 + SH_C0]
    if degree >= 1:
        out += [-_C1 * y, _C1 * z, -_C1 * x]
    if degree >= 2:
        xx, yy, zz = x * x, y * y, z * z
        out += [_C2[0] * x * y, -_C2[0] * y * z, _C2[1] * (2 * zz - xx - yy), -_C2[0] * x * z, _C2[2] * (xx - yy)]
    if degree >= 3:
        out += [
            -_C3[0] * y * (3 * xx - yy),
            _C3[1] * x * y * z,
            -_C3[2] * y * (4 * zz - xx - yy),
            _C3[3] * z * (2 * zz - 3 * xx - 3 * yy),
            -_C3[2] * x * (4 * zz - xx - yy),
            _C3[4] * z * (xx - yy),
            -_C3[0] * x * (xx - 3 * yy),
        ]
    return _stack(out, x)


def coefficients(f_dc, f_rest):
    """(N, K, 3) coefficients (basis function, channel) from ``f_dc`` (N,3) and the
    channel-major ``f_rest`` (N, 3*(K-1)) (None or no columns: degree 0)."""
    n = f_dc.shape[0]
    dc = f_dc.reshape(n, 1, 3)
    if f_rest is None or f_rest.shape[1] == 0:
        return dc
    k1 = f_rest.shape[1] // 3
    rest = f_rest.reshape(n, 3, k1)
    rest = rest.transpose(0, 2, 1) if isinstance(rest, np.ndarray) else rest.transpose(1, 2)
    if isinstance(rest, np.ndarray):
        return np.concatenate([dc, rest], axis=1)
    import torch

    return torch.cat([dc, rest], dim=1)


def view_directions(means, camera_center):
    """(N,3) unit directions from ``camera_center`` (3,) to ``means`` (N,3), world frame."""
    d = means - camera_center
    if isinstance(d, np.ndarray):
        return d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    return d / d.norm(dim=-1, keepdim=True).clamp_min(1e-12)


def colors(f_dc, f_rest, dirs):
    """(N,3) unclamped colour 0.5 + sum_k coefficient_k * basis_k(dirs) of every Gaussian at
    its direction ``dirs`` (N,3) (unit, world frame)."""
    coef = coefficients(f_dc, f_rest)
    degree = int(round(math.sqrt(coef.shape[1]))) - 1
    b = basis(dirs, degree)  # (N, K)
    return 0.5 + (b[:, :, None] * coef).sum(1)


def rotation_matrices(R, degree: int) -> list[np.ndarray]:
    """For each degree l in 1..``degree``, the (2l+1, 2l+1) matrix D_l with
    sum_m' D_l[m, m'] c_m' the coefficients of the function d -> f(R^T d), f having
    coefficients c: how SH coefficients change when the Gaussian is rotated by R (3x3) in the
    world frame. Solved exactly (degree-l harmonics are closed under rotation) from the basis
    at fixed well-spread directions."""
    R = np.asarray(R, dtype=float)
    rng = np.random.default_rng(0)
    d = rng.normal(size=(64, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    B = basis(d, degree)
    Bt = basis(d @ R, degree)  # rows: basis at R^T d
    out = []
    for l in range(1, degree + 1):
        s = slice(l * l, (l + 1) * (l + 1))
        out.append(np.linalg.lstsq(B[:, s], Bt[:, s], rcond=None)[0])
    return out


def rotate_rest(f_rest: np.ndarray, R) -> np.ndarray:
    """The channel-major ``f_rest`` (N, 3*(K-1)) of Gaussians rotated by R (3x3): their
    view-dependent colour turns with them."""
    f_rest = np.asarray(f_rest)
    if f_rest.shape[1] == 0:
        return f_rest.copy()
    degree = degree_of(f_rest.shape[1])
    n, k1 = len(f_rest), f_rest.shape[1] // 3
    rest = f_rest.reshape(n, 3, k1).astype(np.float64)
    out = np.empty_like(rest)
    for l, D in enumerate(rotation_matrices(R, degree), start=1):
        s = slice(l * l - 1, (l + 1) * (l + 1) - 1)
        out[:, :, s] = rest[:, :, s] @ D.T
    return out.reshape(n, 3 * k1).astype(f_rest.dtype)
