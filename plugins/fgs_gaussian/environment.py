"""The environment behind the Gaussians: a colour per world direction.

Far surfaces that the depth sensor does not reach (a floor beyond its range, the sky, a
wall) have no depth to place Gaussians on. Modelling them as Gaussian sheets far behind the
scene makes floaters (``fgs_gaussian.floaters``); instead the scene keeps what is seen
there as an equirectangular map of colour over world directions (z up, elevation -90..90
degrees, azimuth -180..180 degrees about z from +x), rendered where the Gaussians leave a
pixel transparent: ``rgb = colour + (1 - alpha) * environment(ray direction)``.

The map is filled from the input views after the fit: every pixel the Gaussians leave more
than 10 % transparent gives its residual colour ``(observed - rendered) / (1 - alpha)``.
Far surfaces are not at infinity (a floor's far edge moves between views), so each input
view keeps its own residual image, and a render looks each ray up in the image of the
input view whose centre is nearest the rendering camera's (exact for the input cameras, the
ones forecasts are drawn from). Where that view saw the ray's direction covered by
Gaussians or not at all, a coarse map over all directions answers: the views' residuals
averaged per bin of ``bin_deg`` degrees, weighted by ``1 - alpha``; bins no pixel saw take
the nearest seen bin's colour, and with no pixel at all the map is the fit's constant
background. Lookups interpolate bilinearly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["EnvironmentMap", "ViewBackground", "pixel_directions"]


def pixel_directions(camera) -> np.ndarray:
    """(H,W,3) unit world-frame directions of the rays through each pixel of ``camera``
    (OpenCV pinhole, pixel (u, v) at image coordinates (u, v), the back-projection's convention)."""
    K = np.asarray(camera.K, dtype=np.float64)
    R = np.asarray(camera.T_world_cam, dtype=np.float64)[:3, :3]
    vv, uu = np.mgrid[0 : int(camera.height), 0 : int(camera.width)].astype(np.float64)
    d = np.stack([(uu - K[0, 2]) / K[0, 0], (vv - K[1, 2]) / K[1, 1], np.ones_like(uu)], axis=-1) @ R.T
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def _angles(dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(elevation, azimuth) in degrees of unit directions (...,3)."""
    el = np.degrees(np.arcsin(np.clip(dirs[..., 2], -1.0, 1.0)))
    az = np.degrees(np.arctan2(dirs[..., 1], dirs[..., 0]))
    return el, az


@dataclass(frozen=True)
class ViewBackground:
    """What one input view saw behind the Gaussians: ``colors`` (H,W,3) float32 residual
    colours, ``valid`` (H,W) where the Gaussians left the pixel more than 10 % transparent;
    ``camera`` the view's (fit-resolution) camera."""

    camera: object
    colors: np.ndarray
    valid: np.ndarray

    def sample(self, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(colours (...,3), weight (...,) in [0,1]) of unit world directions (...,3): bilinear
        between the valid pixels around each ray's projection; weight 0 outside the image or
        where no valid pixel is near."""
        K = np.asarray(self.camera.K, dtype=np.float64)
        R = np.asarray(self.camera.T_world_cam, dtype=np.float64)[:3, :3]
        dc = np.asarray(dirs, dtype=np.float64) @ R
        z = dc[..., 2]
        zs = np.where(z > 1e-9, z, 1.0)
        fu = K[0, 0] * dc[..., 0] / zs + K[0, 2]
        fv = K[1, 1] * dc[..., 1] / zs + K[1, 2]
        h, w = self.valid.shape
        u0, v0 = np.floor(fu).astype(np.int64), np.floor(fv).astype(np.int64)
        au, av = fu - u0, fv - v0
        acc = np.zeros(dc.shape[:-1] + (3,))
        wsum = np.zeros(dc.shape[:-1])
        for du, dv, wt in ((0, 0, (1 - au) * (1 - av)), (1, 0, au * (1 - av)), (0, 1, (1 - au) * av), (1, 1, au * av)):
            uu, vv = u0 + du, v0 + dv
            ok = (z > 1e-9) & (uu >= 0) & (uu < w) & (vv >= 0) & (vv < h)
            uc, vc = np.clip(uu, 0, w - 1), np.clip(vv, 0, h - 1)
            wk = np.where(ok & self.valid[vc, uc], wt, 0.0)
            acc += wk[..., None] * self.colors[vc, uc]
            wsum += wk
        col = acc / np.maximum(wsum, 1e-12)[..., None]
        return col, np.clip(wsum, 0.0, 1.0)


@dataclass(frozen=True)
class EnvironmentMap:
    """``colors`` (n_el, n_az, 3) float32 in [0,1], bin (i, j) centred at elevation
    -90 + (i + 0.5) * 180 / n_el and azimuth -180 + (j + 0.5) * 360 / n_az degrees;
    ``views`` the input views' own backgrounds (module doc)."""

    colors: np.ndarray
    views: tuple = ()

    def render(self, camera) -> np.ndarray:
        """(H,W,3) float32: the environment behind every pixel of ``camera``: the nearest input
        view's residual where it saw the ray (blended by its bilinear weight), else the map."""
        dirs = pixel_directions(camera)
        out = self.lookup(dirs)
        if not self.views:
            return out
        centre = np.asarray(camera.T_world_cam, dtype=np.float64)[:3, 3]
        near = min(self.views, key=lambda v: float(np.linalg.norm(np.asarray(v.camera.T_world_cam, dtype=np.float64)[:3, 3] - centre)))
        col, wt = near.sample(dirs)
        return (wt[..., None] * col + (1.0 - wt[..., None]) * out).astype(np.float32)

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.colors.shape[0]), int(self.colors.shape[1])

    def lookup(self, dirs: np.ndarray) -> np.ndarray:
        """(...,3) colours in [0,1] for unit directions (...,3), bilinear between bin centres
        (wrapping in azimuth, clamped at the poles)."""
        n_el, n_az = self.shape
        el, az = _angles(np.asarray(dirs, dtype=np.float64))
        fi = np.clip((el + 90.0) * n_el / 180.0 - 0.5, 0.0, n_el - 1.0)
        fj = (az + 180.0) * n_az / 360.0 - 0.5
        i0 = np.floor(fi).astype(np.int64)
        i1 = np.minimum(i0 + 1, n_el - 1)
        j0 = np.floor(fj).astype(np.int64)
        wi, wj = (fi - i0)[..., None], (fj - j0)[..., None]
        j0m, j1m = j0 % n_az, (j0 + 1) % n_az
        c = self.colors
        top = c[i0, j0m] * (1 - wj) + c[i0, j1m] * wj
        bot = c[i1, j0m] * (1 - wj) + c[i1, j1m] * wj
        return (top * (1 - wi) + bot * wi).astype(np.float32)

    @classmethod
    def from_samples(cls, dirs: np.ndarray, colors: np.ndarray, weights: np.ndarray, fallback,
                     bin_deg: float = 1.0, views: tuple = ()) -> "EnvironmentMap":
        """The map of weighted colour samples: (M,3) unit directions, (M,3) colours, (M,)
        weights; bins without samples take the nearest sampled bin's colour, or ``fallback``
        (an RGB triple) when there is no sample."""
        from scipy import ndimage

        n_el, n_az = int(round(180.0 / bin_deg)), int(round(360.0 / bin_deg))
        dirs = np.asarray(dirs, dtype=np.float64).reshape(-1, 3)
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
        col = np.asarray(colors, dtype=np.float64).reshape(-1, 3)
        if len(dirs) == 0 or not (w > 0).any():
            return cls(np.broadcast_to(np.asarray(fallback, np.float32), (n_el, n_az, 3)).copy(), tuple(views))
        el, az = _angles(dirs)
        i = np.clip(((el + 90.0) * n_el / 180.0).astype(np.int64), 0, n_el - 1)
        j = np.clip(((az + 180.0) * n_az / 360.0).astype(np.int64), 0, n_az - 1)
        flat = i * n_az + j
        wsum = np.bincount(flat, weights=w, minlength=n_el * n_az)
        acc = np.stack([np.bincount(flat, weights=w * col[:, c], minlength=n_el * n_az) for c in range(3)], axis=1)
        seen = wsum > 0
        out = np.zeros((n_el * n_az, 3))
        out[seen] = acc[seen] / wsum[seen, None]
        out = out.reshape(n_el, n_az, 3)
        seen = seen.reshape(n_el, n_az)
        if not seen.all():
            _, (ii, jj) = ndimage.distance_transform_edt(~seen, return_indices=True)
            out = out[ii, jj]
        return cls(np.clip(out, 0.0, 1.0).astype(np.float32), tuple(views))
