"""View-dependent colour of a 3DGS file's spherical-harmonics coefficients, for the viewer.

The browser's splat renderer takes one RGB per Gaussian, so the viewer evaluates the SH colour
here, at the direction from the viewing camera's centre to each Gaussian's mean (world frame),
and sends the colours again when the camera has moved (``fgs_viewer.app``).

Conventions are those of the 3DGS PLY files (and of ``fgs_gaussian``, which the viewer may
not import): ``f_dc_0..2`` the degree-0 coefficient per channel; ``f_rest_*`` degrees 1..d
channel-major (column ``c*(K-1) + j`` is channel ``c``'s coefficient of basis function
``j+1``, K = (d+1)^2); real harmonics ordered by degree l, then m = -l..l, with the signs of
the 3DGS renderer (degree 1: -c1 y, c1 z, -c1 x). Colour = 0.5 + sum coefficient * basis,
clamped to [0, 1]. numpy only.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["REST_COUNTS", "degree_of_rest", "coefficients", "basis", "view_colors"]

SH_C0 = 0.5 / math.sqrt(math.pi)
#: number of ``f_rest`` properties of each SH degree: 3 channels x ((d+1)^2 - 1)
REST_COUNTS = {d: 3 * ((d + 1) ** 2 - 1) for d in range(4)}


def degree_of_rest(n_rest: int) -> int | None:
    """The SH degree of ``n_rest`` ``f_rest`` properties, or None when it matches none."""
    for d, k in REST_COUNTS.items():
        if k == n_rest:
            return d
    return None


def coefficients(f_dc: np.ndarray, f_rest: np.ndarray) -> np.ndarray:
    """(N, K, 3) float32 coefficients (basis function, channel) of ``f_dc`` (N,3) and the
    channel-major ``f_rest`` (N, 3*(K-1))."""
    n = len(f_dc)
    k1 = f_rest.shape[1] // 3
    rest = np.asarray(f_rest, np.float32).reshape(n, 3, k1).transpose(0, 2, 1)
    return np.concatenate([np.asarray(f_dc, np.float32).reshape(n, 1, 3), rest], axis=1)


def basis(d: np.ndarray, degree: int) -> np.ndarray:
    """(N, (degree+1)^2) real SH basis values at the unit directions ``d`` (N,3)."""
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    cols = [np.full_like(x, SH_C0)]
    if degree >= 1:
        c1 = math.sqrt(3.0 / (4.0 * math.pi))
        cols += [-c1 * y, c1 * z, -c1 * x]
    if degree >= 2:
        a, b, c = math.sqrt(15.0 / (4.0 * math.pi)), math.sqrt(5.0 / (16.0 * math.pi)), math.sqrt(15.0 / (16.0 * math.pi))
        xx, yy, zz = x * x, y * y, z * z
        cols += [a * x * y, -a * y * z, b * (2 * zz - xx - yy), -a * x * z, c * (xx - yy)]
    if degree >= 3:
        e = (math.sqrt(35.0 / (32.0 * math.pi)), math.sqrt(105.0 / (4.0 * math.pi)), math.sqrt(21.0 / (32.0 * math.pi)),
             math.sqrt(7.0 / (16.0 * math.pi)), math.sqrt(105.0 / (16.0 * math.pi)))
        xx, yy, zz = x * x, y * y, z * z
        cols += [-e[0] * y * (3 * xx - yy), e[1] * x * y * z, -e[2] * y * (4 * zz - xx - yy), e[3] * z * (2 * zz - 3 * xx - 3 * yy),
                 -e[2] * x * (4 * zz - xx - yy), e[4] * z * (xx - yy), -e[0] * x * (xx - 3 * yy)]
    return np.stack(cols, axis=1)


def view_colors(means: np.ndarray, coef: np.ndarray, eye: np.ndarray, chunk: int = 262_144) -> np.ndarray:
    """(N,3) colours in [0,1] of Gaussians at ``means`` (N,3) with coefficients ``coef``
    (N,K,3), seen from the camera centre ``eye`` (3,), world frame."""
    n, k = coef.shape[:2]
    degree = int(round(math.sqrt(k))) - 1
    out = np.empty((n, 3), np.float32)
    eye = np.asarray(eye, np.float32)
    for s in range(0, n, chunk):
        d = np.asarray(means[s:s + chunk], np.float32) - eye
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        b = basis(d, degree)
        out[s:s + chunk] = 0.5 + np.einsum("nk,nkc->nc", b, coef[s:s + chunk])
    return np.clip(out, 0.0, 1.0)
