"""What a moved object leaves behind in a Gaussian scene: its rim, and the hole under it.

Two things show where an object was once ``GaussianScene.transform`` has moved it:

* **The rim.** The Gaussians at the edge of an object's masks (a mask a pixel or two short of
  the object, colour bleeding at its silhouette, its contact line with the table) are not the
  object's by label, so they stay behind as an outline in the object's colour. ``rim_indices``
  finds them: background Gaussians within ``radius`` of the object's x,y hull, between the
  support and the object's top, whose colour is nearer to some Gaussian of the object than to
  any of the surface around it (a ring beyond the rim at the object's base). They move with it.
* **The hole.** No view saw the surface under the object, nor the part of it the object hid
  from every camera, so where it stood the renderer shows the background colour. ``fill_rows``
  covers the object's old footprint (its x,y hull, with the rim), and around it (up to the
  object's height away) the cells no surface Gaussian covers, with flat Gaussians on the surface
  it stood on, each one's colour, height, opacity and features taken from the background's
  surface Gaussians nearest to it around the footprint (inverse-distance weights over the 8
  nearest): the surface behind it, continued under it.

Neither changes the observed scene or any object's geometry: only the scenes ``transform``
returns, what ``forecast.png`` and ``forecast.ply`` show. numpy and scipy only.
"""

from __future__ import annotations

import numpy as np

from fgs_core.geometry.placement import polygon_signed_distance
from fgs_core.geometry.polygons import convex_hull_2d

__all__ = ["rim_indices", "fill_rows"]

_RING_M = 0.03  # m beyond the rim: the surface around the object the colours are compared with
_SURFACE_BAND_M = 0.01  # m: surface Gaussians lie this close to the object's base height


def _base_height(means: np.ndarray, obj_idx: np.ndarray, poly: np.ndarray, around: np.ndarray, opacity: np.ndarray,
                 table_height: float) -> float:
    """The height the object stood on: the median height of the opaque Gaussians of ``around``
    (the surface's candidates) 1 to 4 cm beyond its x,y hull ``poly`` and no higher than its low
    end (a round object's underside is never seen, so its own lowest Gaussians can be centimetres
    above the surface). Fewer than 8 such Gaussians: the low end of its own Gaussians, not below
    the table."""
    mo = means[obj_idx]
    low = float(np.percentile(mo[:, 2], 2))
    pts = means[around]
    sd = polygon_signed_distance(poly, pts[:, :2])
    ring = (sd > 0.01) & (sd <= 0.04) & (pts[:, 2] <= low + _SURFACE_BAND_M) & (opacity[around] > 0.3)
    if ring.sum() >= 8:
        return float(np.median(pts[ring, 2]))
    return max(low, float(table_height))


def rim_indices(model, obj_idx: np.ndarray, others: np.ndarray, table_height: float, radius: float = 0.015,
                min_opacity: float = 0.05) -> np.ndarray:
    """Indices (sorted) of the Gaussians of ``others`` (the candidates: not of any object) that
    are the object's rim; empty when ``radius`` <= 0 or nothing is near."""
    from scipy.spatial import cKDTree

    obj_idx, others = np.asarray(obj_idx, dtype=np.int64), np.asarray(others, dtype=np.int64)
    if radius <= 0 or len(obj_idx) < 3 or len(others) == 0:
        return np.zeros(0, dtype=np.int64)
    means = np.asarray(model.means, dtype=float)
    colors = np.asarray(model.colors, dtype=float)
    op = np.asarray(model.opacities, dtype=float)
    mo = means[obj_idx]
    poly = convex_hull_2d(mo[:, :2])
    base, top = _base_height(means, obj_idx, poly, others, op, table_height), float(mo[:, 2].max())
    pts = means[others]
    sd = polygon_signed_distance(poly, pts[:, :2])
    near = (sd <= radius) & (pts[:, 2] >= base - _SURFACE_BAND_M) & (pts[:, 2] <= top) & (op[others] > min_opacity)
    ring = (sd > radius) & (sd <= radius + _RING_M) & (np.abs(pts[:, 2] - base) <= _SURFACE_BAND_M) & (op[others] > min_opacity)
    cand = others[near]
    if len(cand) == 0:
        return np.zeros(0, dtype=np.int64)
    d_obj = cKDTree(colors[obj_idx]).query(colors[cand])[0]
    if ring.sum() >= 3:
        d_bg = cKDTree(colors[others[ring]]).query(colors[cand])[0]
    else:  # nothing around to compare with: only what matches the object's colours closely
        d_bg = np.full(len(cand), 0.1)
    return np.sort(cand[d_obj < d_bg])


def _grown(poly: np.ndarray, by: float) -> np.ndarray:
    """The convex polygon ``poly`` grown by ``by`` (m): the hull of its vertices moved 16 ways."""
    th = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
    ring = (poly[:, None, :] + by * np.stack([np.cos(th), np.sin(th)], axis=1)[None]).reshape(-1, 2)
    return convex_hull_2d(ring)


def fill_rows(model, moved_idx: np.ndarray, table_height: float, surface_idx: np.ndarray | None = None, k: int = 8,
              ) -> dict[str, np.ndarray] | None:
    """The per-Gaussian arrays of flat Gaussians covering what ``moved_idx`` (the object and its
    rim) hid on the surface it stands on: its footprint, and beyond it, up to the object's height
    (at most 8 cm) away, the cells no surface Gaussian covers (the part of the surface the object
    shadowed from every view). From the surface Gaussians around it (``surface_idx``: those that
    may be copied, the background; default every other Gaussian): ``means``, ``quats``,
    ``log_scales``, ``opacity_logits``, ``f_dc`` and ``source`` (for each, the nearest surface
    Gaussian, whose other per-Gaussian values it takes). None when there is no surface around
    the footprint to continue."""
    from scipy.spatial import cKDTree

    moved_idx = np.asarray(moved_idx, dtype=np.int64)
    means = np.asarray(model.means, dtype=float)
    n = len(means)
    if len(moved_idx) < 3:
        return None
    mo = means[moved_idx]
    poly = convex_hull_2d(mo[:, :2])
    rest = np.arange(n) if surface_idx is None else np.asarray(surface_idx, dtype=np.int64)
    rest = np.setdiff1d(rest, moved_idx)
    op = np.asarray(model.opacities, dtype=float)
    base = _base_height(means, moved_idx, poly, rest, op, table_height)
    reach = float(np.clip(mo[:, 2].max() - base, 0.02, 0.08))
    outer = _grown(poly, reach)
    flat = rest[(np.abs(means[rest, 2] - base) <= _SURFACE_BAND_M) & (op[rest] > 0.3)]
    sd = polygon_signed_distance(outer, means[flat, :2])
    flat = flat[sd <= 0.04]
    surface = flat[polygon_signed_distance(poly, means[flat, :2]) > 0]  # around the footprint, not under it
    if len(surface) < k:
        return None
    # the surface's own colours: not a neighbour's left-behind rim or a stray Gaussian
    col = np.asarray(model.colors, dtype=float)[surface]
    off = np.linalg.norm(col - np.median(col, axis=0), axis=1)
    keep = off <= max(3.0 * float(np.median(off)), 0.08)
    if keep.sum() >= k:
        surface = surface[keep]
    sxy = means[surface, :2]
    tree = cKDTree(sxy)
    spacing = float(np.clip(np.median(tree.query(sxy, k=2)[0][:, 1]), 0.002, 0.01))
    lo, hi = outer.min(axis=0), outer.max(axis=0)
    xs, ys = np.arange(lo[0], hi[0] + 1e-9, spacing), np.arange(lo[1], hi[1] + 1e-9, spacing)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    under = polygon_signed_distance(poly, grid) <= spacing
    bare = (polygon_signed_distance(outer, grid) <= 0) & (tree.query(grid)[0] > 1.5 * spacing)
    grid = grid[under | bare]
    if len(grid) == 0:
        return None
    d, j = tree.query(grid, k=k)
    w = 1.0 / np.maximum(d, 1e-4) ** 2
    w /= w.sum(axis=1, keepdims=True)
    src = surface[j]  # (G,k)

    def blend(a: np.ndarray) -> np.ndarray:
        a = np.asarray(a, dtype=float)[src]
        return np.einsum("gk,gk...->g...", w, a)

    z = blend(means[:, 2])
    scales = np.asarray(model.log_scales, dtype=float)
    thin = float(np.median(np.min(scales[surface], axis=1)))
    log_scales = np.c_[np.full((len(grid), 2), np.log(0.75 * spacing)), np.full(len(grid), thin)]
    quats = np.zeros((len(grid), 4))
    quats[:, 0] = 1.0  # (w, x, y, z): the disc's thin axis along z, flat on the surface
    return {
        "means": np.c_[grid, z],
        "quats": quats,
        "log_scales": log_scales,
        "opacity_logits": blend(model.opacity_logits),
        "f_dc": blend(model.f_dc),
        "source": src[:, 0],
    }


def append_rows(model, rows: dict[str, np.ndarray]):
    """``model`` with the Gaussians of ``rows`` (``fill_rows``) appended; every per-Gaussian
    array the rows do not give (higher SH, features, extra properties) is its source's."""
    import dataclasses

    src = rows["source"]

    def cat(a, new=None):
        if a is None:
            return None
        a = np.asarray(a)
        add = a[src] if new is None else np.asarray(new, dtype=a.dtype).reshape((len(src),) + a.shape[1:])
        return np.concatenate([a, add], axis=0)

    return dataclasses.replace(
        model,
        means=cat(model.means, rows["means"]), quats=cat(model.quats, rows["quats"]), log_scales=cat(model.log_scales, rows["log_scales"]),
        opacity_logits=cat(model.opacity_logits, rows["opacity_logits"]), f_dc=cat(model.f_dc, rows["f_dc"]),
        f_rest=None if model.f_rest is None else cat(model.f_rest, np.zeros((len(src), np.shape(model.f_rest)[1]))),
        features=cat(model.features), info=dict(model.info), extra={k: cat(v) for k, v in model.extra.items()},
        file_quats=None if model.file_quats is None else cat(model.file_quats, rows["quats"]),
    )
