"""Fitting a semantic Gaussian field to multi-view RGB-D observations.

``fit(obs, features, cfg)`` validates the input, initialises Gaussians from the back-projected
depth of every view (or, without depth supervision, uniformly inside the workspace), optimises
L1 + SSIM on colour plus a masked L1 on depth (alpha-weighted), densifies and prunes, and finally distils the
per-pixel features into every Gaussian. Everything is in the world frame, metres.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from fgs_core.app.progress import bar as progress_bar
from fgs_core.errors import ObservationError
from fgs_core.types import FeatureMap, Observation
from fgs_core.validation import validate_observation
from fgs_gaussian.environment import EnvironmentMap, ViewBackground, pixel_directions
from fgs_gaussian.model import SH_C0, GaussianModel


def validate(obs: Observation, features: Sequence[FeatureMap] | None, need_depth: bool = True) -> None:
    """Raise ``ObservationError`` naming the frame and the problem for input the fit cannot use
    (the checks every representation shares, ``fgs_core.validation``)."""
    validate_observation(obs, features, need_depth=need_depth)


# --------------------------------------------------------------------------- helpers


class _ViewLoss:
    """The loss of one training view from the rasterizer's outputs (values, depth, alpha): the
    photometric loss of values + (1 - alpha) * bg against the view's image, plus
    ``depth_weight`` * the masked L1 of the rendered depth against alpha * the observed depth
    over the view's valid pixels (the rendered depth is alpha-weighted: against the observed
    depth itself the Gaussians sank behind the surface; ``depth_weight`` None: no depth term). One compiled call computes the value and the gradients of all three
    outputs; the view's reference planes and float mask are computed on first use."""

    @staticmethod
    def make():
        import torch

        from fgs_gaussian import _ext

        ext = _ext.load()
        prepared: dict[int, tuple] = {}  # id(view) -> (view, reference planes, float mask)

        class Fn(torch.autograd.Function):
            @staticmethod
            def forward(ctx, values, depth, alpha, view, bg, ssim_weight, depth_weight):
                hit = prepared.get(id(view))
                if hit is None or hit[0] is not view:
                    hit = prepared[id(view)] = (view, ext.photometric_reference(view.rgb), view.mask.to(torch.float32))
                use_depth = depth_weight is not None and view.nvalid > 0
                loss, g_v, g_d, g_a = ext.view_loss(
                    values.detach(), depth.detach(), alpha.detach(), bg, hit[1], float(ssim_weight),
                    view.depth if use_depth else torch.zeros(0), hit[2] if use_depth else torch.zeros(0),
                    float(depth_weight or 0.0), float(view.nvalid),
                )
                ctx.save_for_backward(g_v, g_d, g_a)
                return loss

            @staticmethod
            def backward(ctx, g):
                g_v, g_d, g_a = ctx.saved_tensors
                return g_v * g, g_d * g, g_a * g, None, None, None, None

        return Fn.apply


def _voxel_thin(points: np.ndarray, voxel: float, rng: np.random.Generator) -> np.ndarray:
    """Indices of one random point per occupied voxel."""
    if voxel <= 0 or len(points) == 0:
        return np.arange(len(points))
    keys = np.floor(points / voxel).astype(np.int64)
    perm = rng.permutation(len(points))
    _, first = np.unique(keys[perm], axis=0, return_index=True)
    return np.sort(perm[first])


@dataclass
class _View:
    cam: object  # PinholeView
    rgb: object  # torch (H,W,3) float in [0,1]
    depth: object  # torch (H,W), 0 where missing
    mask: object  # torch (H,W) bool, valid depth
    nvalid: int


def _prepare_views(obs: Observation):
    import torch

    from fgs_gaussian.rasterizer import PinholeView

    views = []
    for f in obs.frames:
        d = np.asarray(f.depth, dtype=np.float32)
        valid = np.isfinite(d) & (d > 0)
        views.append(
            _View(
                cam=PinholeView.from_camera(f.camera),
                rgb=torch.from_numpy(np.asarray(f.rgb, dtype=np.float32) / 255.0),
                depth=torch.from_numpy(np.where(valid, d, 0.0).astype(np.float32)),
                mask=torch.from_numpy(valid),
                nvalid=int(valid.sum()),
            )
        )
    return views


# Gaussians per candidate pixel of each class when the budget is split (``budget_split``): the
# floor, walls and backdrop outside the workspace are thinned 3x coarser, so count a third
_CLASS_WEIGHT = {"objects": 1.0, "workspace": 1.0, "outside": 1.0 / 3.0}


def budget_split(max_points: int, pixels: dict[str, int], counts: dict[str, int]) -> dict[str, int]:
    """How many of each class's ``counts`` candidates (after thinning) to keep within
    ``max_points``: each class's fair share is proportional to the pixels it covers
    (``pixels``, weighted by ``_CLASS_WEIGHT``); a class with fewer candidates than its share
    keeps them all and the rest is shared again among the others (water filling). So no class
    can take the whole budget and leave another empty (at 1280x720 the objects' pixels alone
    exceed it), and when everything fits, everything is kept."""
    alloc: dict[str, int] = {}
    active = [k for k in counts if counts[k] > 0]
    alloc.update({k: 0 for k in counts if counts[k] <= 0})
    remaining = int(max_points)
    while active:
        w = {k: _CLASS_WEIGHT[k] * max(1, int(pixels.get(k, 0))) for k in active}
        tot = sum(w.values())
        fits = [k for k in active if counts[k] <= remaining * w[k] / tot]
        if not fits:
            alloc.update({k: int(remaining * w[k] / tot) for k in active})
            break
        for k in fits:
            alloc[k] = int(counts[k])
            remaining -= int(counts[k])
            active.remove(k)
    return alloc


def init_from_depth(obs: Observation, stride: int, voxel: float, max_points: int, rng: np.random.Generator, workspace=None,
                    backdrop: bool = False, object_masks=None, budget: dict | None = None):
    """Back-project every ``stride``-th valid depth pixel of every view: returns world points
    (N,3), colours (N,3) in [0,1], per-point footprint std (N,) in metres and, per point, the
    (frame, row, col) it came from and the surface normal (N,3) facing the camera.
    ``object_masks`` (one (H,W) bool per frame, optional) mark
    pixels of objects: all of them are used, thinned finer, and served first from the budget
    (then the rest of the workspace, then what lies outside it), within each class's share of
    the budget (``budget_split``); ``budget`` (a dict, optional) receives how many each kept.
    ``backdrop`` adds Gaussians far behind large regions
    without depth (only for colour; the depth loss ignores those pixels)."""
    pts, cols, sizes, src, objflag, nrm = [], [], [], [], [], []
    for i, f in enumerate(obs.frames):
        d = np.asarray(f.depth, dtype=np.float64)
        H, W = d.shape
        grid = np.zeros((H, W), dtype=bool)
        grid[::stride, ::stride] = True
        om = np.zeros((H, W), dtype=bool) if object_masks is None else np.asarray(object_masks[i], dtype=bool)
        grid |= om  # every pixel of a detected object, every stride-th elsewhere
        ok = grid & np.isfinite(d) & (d > 0)
        vv, uu = np.nonzero(ok)
        z = d[vv, uu]
        on_obj = om[vv, uu]
        K = np.asarray(f.camera.K, dtype=float)
        x = (uu - K[0, 2]) / K[0, 0] * z
        y = (vv - K[1, 2]) / K[1, 1] * z
        pc = np.stack([x, y, z], axis=1)
        T = np.asarray(f.camera.T_world_cam, dtype=float)
        pts.append(pc @ T[:3, :3].T + T[:3, 3])
        nrm.append(_normals(d, K, vv, uu) @ T[:3, :3].T)
        cols.append(np.asarray(f.rgb)[vv, uu].astype(np.float64) / 255.0)
        sizes.append(z * stride / (0.5 * (K[0, 0] + K[1, 1])))
        src.append(np.stack([np.full(len(z), i), vv, uu], axis=1))
        objflag.append(on_obj)
        if backdrop and ok.any():
            # large regions without depth (sky, beyond the sensor's range): a backdrop of
            # Gaussians behind everything, so their colour is explained; small holes are skipped
            from scipy.ndimage import binary_erosion

            miss = ~(np.isfinite(d) & (d > 0))
            miss = binary_erosion(miss, iterations=3, border_value=1)
            s2 = 2 * stride
            bv, bu = np.mgrid[0:H:s2, 0:W:s2]
            m = miss[bv, bu]
            bv, bu = bv[m], bu[m]
            if len(bv):
                zb = np.full(len(bv), 1.3 * float(np.max(z)))
                pcb = np.stack([(bu - K[0, 2]) / K[0, 0] * zb, (bv - K[1, 2]) / K[1, 1] * zb, zb], axis=1)
                pts.append(pcb @ T[:3, :3].T + T[:3, 3])
                cols.append(np.asarray(f.rgb)[bv, bu].astype(np.float64) / 255.0)
                sizes.append(zb * s2 / (0.5 * (K[0, 0] + K[1, 1])))
                src.append(np.stack([np.full(len(bv), i), bv, bu], axis=1))
                objflag.append(np.zeros(len(bv), dtype=bool))
                nrm.append(-pcb / np.linalg.norm(pcb, axis=1, keepdims=True) @ T[:3, :3].T)
    P, Cc, S, SRC, OBJ, NRM = (np.concatenate(a) for a in (pts, cols, sizes, src, objflag, nrm))
    # the workspace gets the budget first (voxel ``voxel``); the rest of the view (floor, walls)
    # is thinned 3x coarser and fills what is left
    inside = np.ones(len(P), dtype=bool) if workspace is None else workspace.contains(P)
    objs = np.nonzero(OBJ & inside)[0]
    ins = np.nonzero(inside & ~OBJ)[0]
    out = np.nonzero(~inside)[0]
    pixels = {"objects": len(objs), "workspace": len(ins), "outside": len(out)}
    objs = objs[_voxel_thin(P[objs], 0.6 * voxel, rng)]
    ins = ins[_voxel_thin(P[ins], voxel, rng)]
    out = out[_voxel_thin(P[out], 3 * voxel, rng)]
    quota = budget_split(max_points, pixels, {"objects": len(objs), "workspace": len(ins), "outside": len(out)})
    if len(objs) > quota["objects"]:
        objs = rng.choice(objs, size=quota["objects"], replace=False)
    if len(ins) > quota["workspace"]:
        ins = rng.choice(ins, size=quota["workspace"], replace=False)
    ins = np.concatenate([objs, ins])
    left = max_points - len(ins)
    if len(out) > left:
        out = rng.choice(out, size=left, replace=False)
    if budget is not None:
        budget.update({"objects": int(len(objs)), "workspace": int(len(ins) - len(objs)), "outside": int(len(out))})
    S = S.copy()
    S[out] = np.maximum(S[out], 1.5 * voxel)
    keep = np.sort(np.concatenate([ins, out]))
    P, S = P[keep], S[keep]
    if len(P) > 4:
        # std from the spacing of the kept points (as 3DGS does), within [0.5, 6] pixel footprints
        from scipy.spatial import cKDTree

        dist = cKDTree(P).query(P, k=4)[0][:, 1:]
        spacing = np.sqrt(np.mean(dist**2, axis=1))
        S = np.clip(0.5 * spacing, 0.5 * S / stride, 6.0 * S)
    return P, Cc[keep], S, SRC[keep], NRM[keep]


def _normals(depth: np.ndarray, K: np.ndarray, vv: np.ndarray, uu: np.ndarray) -> np.ndarray:
    """Camera-frame unit normals at pixels (vv, uu) from central differences of the
    back-projected depth, facing the camera; the viewing direction where a neighbour is missing."""
    H, W = depth.shape
    d = np.where(np.isfinite(depth) & (depth > 0), depth, np.nan)

    def point(v, u):
        v, u = np.clip(v, 0, H - 1), np.clip(u, 0, W - 1)
        z = d[v, u]
        return np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)

    du = point(vv, uu + 1) - point(vv, uu - 1)
    dv = point(vv + 1, uu) - point(vv - 1, uu)
    n = np.cross(du, dv)
    c = point(vv, uu)
    norm = np.linalg.norm(n, axis=1)
    # reject missing neighbours and depth jumps (edges), where the difference is not a surface
    span = np.maximum(np.linalg.norm(du, axis=1), np.linalg.norm(dv, axis=1))
    good = np.isfinite(norm) & (norm > 0) & (span < 0.05 * c[:, 2])
    ray = -c / np.linalg.norm(c, axis=1, keepdims=True)
    n = np.where(good[:, None], n / np.where(norm > 0, norm, 1.0)[:, None], ray)
    n = np.where(np.sum(n * ray, axis=1, keepdims=True) < 0, -n, n)
    return n


def quats_from_normals(n: np.ndarray) -> np.ndarray:
    """(N,4) unit quaternions (w, x, y, z) rotating +z onto the unit normals n."""
    w = 1.0 + n[:, 2]
    q = np.stack([w, -n[:, 1], n[:, 0], np.zeros(len(n))], axis=1)
    flip = w < 1e-6
    q[flip] = [0.0, 1.0, 0.0, 0.0]
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _feature_rows(features: np.ndarray, as_float64: bool = False) -> np.ndarray:
    """Flat indices of the pixels of an (H,W,F) feature map whose feature norm exceeds 1e-6
    (computed in float64 when ``as_float64``, else in the map's dtype). Without a whole-map
    temporary: the pixels with any non-zero value are found first (a sum of squares per pixel)
    and the norm is taken over those only, which gives the same pixels as the norm of every
    one. The dense float64 copy this replaces is 236 MB a 320x240 view of 384-dimensional
    features (2.8 GB at 1280x720); the feature space and the object masks of the default rig's
    four views took 7.7 s with them, 0.9 s without (bench/bench_gaussian.py's build)."""
    f = np.asarray(features)
    f = f.reshape(-1, f.shape[-1])
    cand = np.flatnonzero(np.einsum("ij,ij->i", f, f) > 0)
    sub = f[cand].astype(np.float64) if as_float64 else f[cand]
    return cand[np.linalg.norm(sub, axis=1) > 1e-6]


def _object_masks(obs: Observation, features):
    """Per frame, the pixels that belong to some object: a detection's mask or a non-zero
    feature."""
    out = []
    for i, f in enumerate(obs.frames):
        m = np.zeros(np.asarray(f.depth).shape, dtype=bool)
        for d in f.detections:
            m |= np.asarray(d.mask, dtype=bool)
        if features is not None:
            m.reshape(-1)[_feature_rows(features[i].features)] = True
        out.append(m)
    return out


def estimate_background(obs: Observation) -> np.ndarray:
    """The colour behind everything (RGB in [0,1]): the median colour of the pixels without
    depth when they are at least 2% of the views (sky, far plane), else black."""
    cols = []
    n = 0
    for f in obs.frames:
        d = np.asarray(f.depth)
        miss = ~(np.isfinite(d) & (d > 0))
        n += d.size
        cols.append(np.asarray(f.rgb)[miss].reshape(-1, 3))
    c = np.concatenate(cols) if cols else np.zeros((0, 3))
    if len(c) < 0.02 * max(n, 1):
        return np.zeros(3)
    return np.median(c, axis=0).astype(np.float64) / 255.0


def init_random(obs: Observation, n: int, rng: np.random.Generator):
    """Without depth: ``n`` points uniform inside the workspace box, grey with noise."""
    lo, hi = np.asarray(obs.workspace.lower, float), np.asarray(obs.workspace.upper, float)
    P = rng.uniform(lo, hi, size=(n, 3))
    mean_col = np.mean([np.asarray(f.rgb, dtype=np.float64).reshape(-1, 3).mean(0) for f in obs.frames], axis=0) / 255.0
    C = np.clip(mean_col + rng.normal(0, 0.1, size=(n, 3)), 0, 1)
    spacing = float(np.prod(np.maximum(hi - lo, 1e-3)) / n) ** (1 / 3)
    S = np.full(n, 0.5 * spacing)
    return P, C, S


# --------------------------------------------------------------------------- working resolution


def working_scale(obs: Observation, fit_pixels: int) -> int:
    """The smallest integer factor s >= 1 that brings the views' total pixel count, each view
    downscaled by s, to at most ``fit_pixels`` (0: always 1, the full resolution)."""
    if not fit_pixels or fit_pixels <= 0:
        return 1
    total = sum(int(f.camera.width) * int(f.camera.height) for f in obs.frames)
    s = max(1, math.ceil(math.sqrt(total / float(fit_pixels))))
    while s > 1 and total / float((s - 1) ** 2) <= fit_pixels:  # guard against rounding up one too many
        s -= 1
    return s


def _block(a: np.ndarray, s: int) -> np.ndarray:
    """(H//s, W//s, s*s, ...) blocks of an (H, W, ...) array (the last rows and columns that do
    not fill a block are dropped)."""
    H, W = a.shape[0] // s * s, a.shape[1] // s * s
    b = a[:H, :W].reshape(H // s, s, W // s, s, *a.shape[2:])
    return np.moveaxis(b, 2, 1).reshape(H // s, W // s, s * s, *a.shape[2:])


def downscale_depth(depth: np.ndarray, s: int) -> np.ndarray:
    """Depth downscaled by s: per block, the lower median of its valid samples (always one of
    them, so an edge keeps a depth of one side instead of one in between); 0 where fewer than
    half of the block's pixels have depth."""
    b = _block(np.where(np.isfinite(depth) & (depth > 0), depth, np.nan).astype(np.float64), s)
    n = np.sum(np.isfinite(b), axis=-1)
    srt = np.sort(b, axis=-1)  # NaN last
    pick = np.take_along_axis(srt, np.clip((n - 1) // 2, 0, s * s - 1)[..., None], axis=-1)[..., 0]
    return np.where(n * 2 >= s * s, pick, 0.0).astype(np.float32)


def downscale_frame(frame, s: int):
    """An ``RGBDFrame`` downscaled by the integer factor s: colour averaged per block, depth by
    ``downscale_depth``, each detection's mask where at least half the block is in it, and the
    intrinsics moved so that pixel centres stay where they were (u' = (u - (s-1)/2) / s)."""
    import dataclasses

    if s == 1:
        return frame
    cam = frame.camera
    K = np.asarray(cam.K, dtype=float).copy()
    K[0, 0] /= s
    K[1, 1] /= s
    K[0, 2] = (K[0, 2] - (s - 1) / 2.0) / s
    K[1, 2] = (K[1, 2] - (s - 1) / 2.0) / s
    rgb = np.round(_block(np.asarray(frame.rgb, dtype=np.float32), s).mean(axis=2)).astype(np.uint8)
    dets = tuple(dataclasses.replace(d, mask=_block(np.asarray(d.mask, dtype=bool), s).mean(axis=2) >= 0.5) for d in frame.detections)
    H, W = rgb.shape[:2]
    return dataclasses.replace(frame, rgb=rgb, depth=downscale_depth(np.asarray(frame.depth), s), detections=dets,
                               camera=dataclasses.replace(cam, K=K, width=W, height=H))


def downscale_features(fm: FeatureMap, s: int) -> FeatureMap:
    """A feature map downscaled by s: each block's centre pixel (features are not averaged:
    a mix of two objects' features would be neither)."""
    import dataclasses

    if s == 1:
        return fm
    f = np.asarray(fm.features)
    H, W = f.shape[0] // s * s, f.shape[1] // s * s
    return dataclasses.replace(fm, features=np.ascontiguousarray(f[s // 2:H:s, s // 2:W:s]))


# --------------------------------------------------------------------------- features


def _feature_space(features: Sequence[FeatureMap], dim: int, rng: np.random.Generator):
    """An orthonormal basis (F,D) spanning the text embeddings and the pixel features."""
    rows = [np.asarray(fm.text_embeddings, dtype=np.float64) for fm in features]
    for fm in features:
        f = np.asarray(fm.features).reshape(-1, fm.features.shape[-1])
        nz = _feature_rows(fm.features, as_float64=True)
        if len(nz):
            rows.append(f[rng.choice(nz, size=min(len(nz), 1500), replace=False)].astype(np.float64))
    A = np.concatenate(rows)
    A = A[np.all(np.isfinite(A), axis=1)]  # a pixel with a NaN feature must not poison the basis
    try:
        _, s, Vt = np.linalg.svd(A, full_matrices=False)
    except np.linalg.LinAlgError:
        # LAPACK's divide-and-conquer SVD can fail to converge; the Gram matrix's eigenvectors
        # span the same space (rows of Vt, by decreasing singular value)
        w, V = np.linalg.eigh(A.T @ A)
        order = np.argsort(w)[::-1]
        s, Vt = np.sqrt(np.clip(w[order], 0.0, None)), V[:, order].T
    rank = int(np.sum(s > 1e-6 * s[0])) if len(s) else 0
    F = max(1, min(dim, rank))
    return Vt[:F].astype(np.float32)


def _merge_vocabulary(features: Sequence[FeatureMap]):
    vocab: list[str] = []
    emb: list[np.ndarray] = []
    for fm in features:
        for lab, e in zip(fm.vocabulary, np.asarray(fm.text_embeddings)):
            if lab not in vocab:
                vocab.append(lab)
                emb.append(np.asarray(e, dtype=np.float32))
    return tuple(vocab), np.stack(emb)


def features_from_detections(obs: Observation) -> list[FeatureMap] | None:
    """One-hot label features from the frames' detections (used when no feature extractor is
    configured); None when no frame has detections."""
    labels: list[str] = []
    for f in obs.frames:
        for d in f.detections:
            if d.label not in labels:
                labels.append(d.label)
    if not labels:
        return None
    eye = np.eye(len(labels), dtype=np.float32)
    out = []
    for f in obs.frames:
        H, W = np.asarray(f.rgb).shape[:2]
        feats = np.zeros((H, W, len(labels)), dtype=np.float32)
        for d in sorted(f.detections, key=lambda d: d.confidence):
            feats[np.asarray(d.mask, dtype=bool)] = eye[labels.index(d.label)]
        out.append(FeatureMap(features=feats, vocabulary=tuple(labels), text_embeddings=eye))
    return out


def distill_features(rasterizer, params, views, features: Sequence[FeatureMap], basis: np.ndarray) -> np.ndarray:
    """The minimiser of L_feat = sum_j sum_views w_j ||f_j - phi(I, x_j)||^2: for each Gaussian,
    the mean of the (compressed) pixel features weighted by its blending weight in every pixel
    of every view (so occluded Gaussians take no feature from pixels they do not reach).
    The weighted sums come from one backward pass of the rasterizer per view."""
    import torch

    means, quats, scales, opac = params
    N, F = len(means), basis.shape[0]
    acc = torch.zeros(N, F + 1)
    Bt = torch.from_numpy(basis.T.copy())
    for vi, (v, fm) in enumerate(zip(views, features)):
        phi = torch.from_numpy(np.asarray(fm.features, dtype=np.float32)) @ Bt  # (H,W,F)
        g = torch.cat([phi, torch.ones(phi.shape[:2] + (1,))], dim=-1).contiguous()
        view = rasterizer.view(("distill", vi))
        cam = v.cam
        view.forward(means, quats, scales, opac, torch.zeros(N, F + 1), cam.viewmat_tensor(), cam.fx, cam.fy, cam.cx, cam.cy,
                     cam.width, cam.height, rasterizer.near)
        H, W = phi.shape[:2]
        out = view.backward(g, torch.zeros(H, W), torch.zeros(H, W))
        acc += out[4]
    w = acc[:, F:]
    feats = torch.where(w > 1e-3, acc[:, :F] / w.clamp_min(1e-3), torch.zeros_like(acc[:, :F]))
    return feats.numpy().astype(np.float32)


# --------------------------------------------------------------------------- fitting


def fit(obs: Observation, features: Sequence[FeatureMap] | None, cfg) -> GaussianModel:
    """Fit the field; ``cfg`` has the fields of ``GaussianConfig``. Returns the model with
    ``info`` holding timings, losses, the number of Gaussians and the final PSNR per view.
    Denormals are flushed to zero during the fit only: the calling thread's floating-point
    mode is the same after it (``fgs_gaussian._fpu``)."""
    from fgs_gaussian._fpu import flushed_denormals

    with flushed_denormals():
        return _fit(obs, features, cfg)


def _floaters(means, log_scales, obs: Observation, cfg) -> np.ndarray:
    """(N,) bool: the floaters to prune (``fgs_gaussian.floaters``); none when ``prune_floaters``
    is off or the fit had no depth."""
    if not cfg.prune_floaters or not cfg.depth_supervision:
        return np.zeros(len(means), dtype=bool)
    from fgs_gaussian.floaters import floater_mask

    max_scales = np.exp(log_scales.numpy().astype(np.float64)).max(axis=1)
    return floater_mask(means.numpy(), max_scales, obs.frames, obs.workspace, float(cfg.floater_margin_m),
                        float(cfg.floater_tolerance_m))


_ENV_MIN_TRANSPARENCY = 0.1  # a pixel the Gaussians leave more transparent than this shows the environment's colour


def _environment(renders, views, obs: Observation, bg_rgb):
    """The environment map (``fgs_gaussian.environment``) of what the fitted Gaussians leave
    at least half transparent in the input views (fit resolution)."""
    dirs, cols, wts, backs = [np.zeros((0, 3))], [np.zeros((0, 3))], [np.zeros(0)], []
    for (out_c, out_a), v, f in zip(renders, views, obs.frames):
        tr = (1.0 - out_a).numpy().astype(np.float64)
        m = tr > _ENV_MIN_TRANSPARENCY
        residual = np.clip((v.rgb.numpy() - out_c.numpy()) / np.maximum(tr, _ENV_MIN_TRANSPARENCY)[..., None], 0.0, 1.0)
        backs.append(ViewBackground(camera=f.camera, colors=residual.astype(np.float32), valid=m))
        dirs.append(pixel_directions(f.camera)[m])
        cols.append(residual[m])
        wts.append(tr[m])
    return EnvironmentMap.from_samples(np.concatenate(dirs), np.concatenate(cols), np.concatenate(wts), bg_rgb, views=tuple(backs))


def _optimizer(cfg, means, log_scales, quats, opac_logits, f_dc):
    """The fit's Adam over the five parameter tensors, each at its configured learning rate."""
    from fgs_gaussian.adam import Adam

    return Adam([([means], cfg.lr_means), ([log_scales], cfg.lr_scales), ([quats], cfg.lr_quats), ([opac_logits], cfg.lr_opacity),
                 ([f_dc], cfg.lr_colors)], eps=1e-15)


def _activated(means, log_scales, quats, opac_logits, f_dc):
    """What the rasterizer takes from the raw parameters: means, unit quaternions, scales,
    opacities and colours (the DC term, not below 0)."""
    import torch

    return (means, torch.nn.functional.normalize(quats, dim=-1), torch.exp(log_scales), torch.sigmoid(opac_logits),
            torch.clamp(0.5 + SH_C0 * f_dc, min=0.0))


def _views_loss(rast, view_loss, params, views, bg, cfg, need_depth: bool, stats: list | None):
    """The mean over ``views`` of the colour (with SSIM) and depth loss of the Gaussians
    ``params`` (means, unit quaternions, scales, opacities, colours); ``stats`` collects the
    densification's gradient statistics when given."""
    means, qn, sc, op, col = params
    loss = 0.0
    for vi, v in enumerate(views):
        out_c, out_d, out_a = rast.render(means, qn, sc, op, col, v.cam, slot=vi, grad_stats=stats)
        lv = view_loss(out_c, out_d, out_a, v, bg, float(cfg.ssim_weight), float(cfg.depth_weight) if need_depth else None)
        loss = loss + lv / len(views)
    return loss


def refit(model: GaussianModel, obs: Observation, cfg, iterations: int) -> GaussianModel:
    """``model`` fitted ``iterations`` more steps to the views of ``obs`` (a scene updated after
    a step, re-observed): the same loss, learning rates and working resolution as ``fit``,
    started from the model's Gaussians, none added or removed (so an object's indices still
    hold), features, higher SH and the environment kept. ``info["refit"]`` holds its seconds,
    iterations and the PSNR per view before and after (fit resolution, over all pixels, the
    environment map behind the Gaussians as ``fit`` measures it)."""
    from fgs_gaussian._fpu import flushed_denormals

    with flushed_denormals():
        return _refit(model, obs, cfg, int(iterations))


def _refit(model: GaussianModel, obs: Observation, cfg, iterations: int) -> GaussianModel:
    import dataclasses

    import torch

    from fgs_gaussian.rasterizer import make_rasterizer

    t0 = time.perf_counter()
    need_depth = bool(cfg.depth_supervision)
    validate(obs, None, need_depth=need_depth)
    if cfg.num_threads and cfg.num_threads > 0:
        torch.set_num_threads(int(cfg.num_threads))
    scale = working_scale(obs, int(getattr(cfg, "fit_pixels", 0) or 0))
    if scale > 1:
        obs = dataclasses.replace(obs, frames=tuple(downscale_frame(f, scale) for f in obs.frames))
    views = _prepare_views(obs)
    rast = make_rasterizer(cfg.backend)
    bg = torch.tensor(model.info.get("background") or estimate_background(obs), dtype=torch.float32)
    view_loss = _ViewLoss.make()
    means = torch.tensor(np.asarray(model.means, np.float32), requires_grad=True)
    log_scales = torch.tensor(np.asarray(model.log_scales, np.float32), requires_grad=True)
    quats = torch.tensor(np.asarray(model.quats, np.float32), requires_grad=True)
    opac_logits = torch.tensor(np.asarray(model.opacity_logits, np.float32), requires_grad=True)
    f_dc = torch.tensor(np.asarray(model.f_dc, np.float32), requires_grad=True)
    opt = _optimizer(cfg, means, log_scales, quats, opac_logits, f_dc)

    def params():
        return _activated(means, log_scales, quats, opac_logits, f_dc)

    backs = [bg if model.environment is None else torch.from_numpy(model.environment.render(f.camera)) for f in obs.frames]

    def psnr_views() -> list[float]:
        """As ``fit`` measures it: behind the Gaussians the environment map (or the constant background)."""
        with torch.no_grad():
            m, qn, sc, op, col = params()
            out = []
            for vi, v in enumerate(views):
                out_c, _, out_a = rast.render(m, qn, sc, op, torch.clamp(col, 0.0, 1.0), v.cam, slot=vi)
                rgb = torch.clamp(out_c + (1.0 - out_a)[..., None] * backs[vi], 0, 1)
                out.append(10 * math.log10(1.0 / max(float(((rgb - v.rgb) ** 2).mean()), 1e-12)))
            return out

    before = psnr_views()
    for _ in range(iterations):
        loss = _views_loss(rast, view_loss, params(), views, bg, cfg, need_depth, None)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    after = psnr_views()
    with torch.no_grad():
        q = torch.nn.functional.normalize(quats, dim=-1)
    info = dict(model.info)
    info["refit"] = {"seconds": time.perf_counter() - t0, "iterations": iterations, "psnr_views_before": before, "psnr_views_after": after}
    return dataclasses.replace(model, means=means.detach().numpy().astype(np.float32), log_scales=log_scales.detach().numpy().astype(np.float32),
                               quats=q.numpy().astype(np.float32), opacity_logits=opac_logits.detach().numpy().astype(np.float32),
                               f_dc=f_dc.detach().numpy().astype(np.float32), info=info)


def _fit(obs: Observation, features: Sequence[FeatureMap] | None, cfg) -> GaussianModel:
    import torch

    from fgs_gaussian import _ext
    from fgs_gaussian.rasterizer import make_rasterizer

    need_depth = bool(cfg.depth_supervision)
    validate(obs, features, need_depth=need_depth)
    t_start = time.perf_counter()
    if cfg.num_threads and cfg.num_threads > 0:
        torch.set_num_threads(int(cfg.num_threads))
    if cfg.backend == "cpu":
        _ext.load().retain_freed_memory()
    rng = np.random.default_rng(cfg.seed)
    torch.manual_seed(cfg.seed)
    # fit at a working resolution (the renders of the scene keep any camera's full size)
    scale = working_scale(obs, int(getattr(cfg, "fit_pixels", 0) or 0))
    if scale > 1:
        import dataclasses

        obs = dataclasses.replace(obs, frames=tuple(downscale_frame(f, scale) for f in obs.frames))
        features = None if features is None else [downscale_features(fm, scale) for fm in features]
    views = _prepare_views(obs)
    init_budget: dict = {}
    rast = make_rasterizer(cfg.backend)

    if need_depth:
        P, C, S, _, NRM = init_from_depth(obs, cfg.init_stride, cfg.init_voxel, cfg.max_gaussians, rng, obs.workspace,
                                          backdrop=True, object_masks=_object_masks(obs, features), budget=init_budget)
        op0 = 0.8
        # surfels: flat discs on the observed surface (a thick blob would pull depth forward)
        q0 = quats_from_normals(NRM)
        s0 = np.stack([S, S, 0.25 * S], axis=1)
    else:
        P, C, S = init_random(obs, cfg.random_init_points, rng)
        op0 = 0.3
        q0 = np.tile([1.0, 0, 0, 0], (len(P), 1)) + rng.normal(0, 0.01, size=(len(P), 4))
        s0 = np.stack([S, S, S], axis=1)
    if len(P) == 0:
        raise ObservationError("no Gaussians could be initialised: the depth images have no valid pixel")
    n = len(P)
    means = torch.tensor(P, dtype=torch.float32, requires_grad=True)
    log_scales = torch.tensor(np.log(np.maximum(s0, 1e-4)), dtype=torch.float32, requires_grad=True)
    quats = torch.tensor(q0, dtype=torch.float32, requires_grad=True)
    opac_logits = torch.full((n,), math.log(op0 / (1 - op0)), dtype=torch.float32, requires_grad=True)
    f_dc = torch.tensor((np.clip(C, 0.02, 0.98) - 0.5) / SH_C0, dtype=torch.float32, requires_grad=True)
    bg_rgb = estimate_background(obs) if cfg.background is None else np.asarray(cfg.background, dtype=float)
    bg = torch.tensor(bg_rgb, dtype=torch.float32)
    view_loss = _ViewLoss.make()

    def make_opt():
        return _optimizer(cfg, means, log_scales, quats, opac_logits, f_dc)

    opt = make_opt()
    grad_accum = torch.zeros(n)
    grad_count = torch.zeros(n)
    losses = []
    ndens = 0
    grad_pct: list = []
    for it in progress_bar(range(int(cfg.iterations)), "Gaussian fit"):
        _, qn, sc, op, col = _activated(means, log_scales, quats, opac_logits, f_dc)
        densifying = cfg.densify and cfg.densify_from <= it < cfg.densify_until
        stats: list = []
        loss = _views_loss(rast, view_loss, (means, qn, sc, op, col), views, bg, cfg, need_depth, stats if densifying else None)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        if densifying:
            for g2, v in zip(stats, views):
                # resolution- and view-count-independent: per-pixel loss units
                norm = g2.norm(dim=1) * (v.cam.width * v.cam.height * len(views))
                grad_accum += norm
                grad_count += (norm > 0).float()
        if cfg.densify and cfg.densify_from < it <= cfg.densify_until and (it - cfg.densify_from) % cfg.densify_every == 0:
            with torch.no_grad():
                avg = grad_accum / grad_count.clamp_min(1)
                grad_pct = [float(x) for x in torch.quantile(avg[grad_count > 0], torch.tensor([0.5, 0.9, 0.99]))] if (grad_count > 0).any() else []
                op_now = torch.sigmoid(opac_logits)
                keep = op_now > cfg.prune_opacity
                budget = max(0, int(cfg.max_gaussians * 1.25) - int(keep.sum()))
                cand = torch.nonzero((avg > cfg.densify_grad_threshold) & keep).flatten()
                if len(cand) > budget:
                    cand = cand[torch.argsort(avg[cand], descending=True)[:budget]]
                # clone: a copy shifted along a random direction within the Gaussian, both shrunk
                scale_now = torch.exp(log_scales[cand])
                shift = torch.randn(len(cand), 3) * scale_now * 0.5
                new = {
                    "means": means[cand] + shift,
                    "log_scales": log_scales[cand] - math.log(1.3),
                    "quats": quats[cand],
                    "opac": opac_logits[cand],
                    "f_dc": f_dc[cand],
                }
                ls = log_scales.detach().clone()
                ls[cand] -= math.log(1.3)
                means = torch.cat([means.detach()[keep], new["means"]]).requires_grad_(True)
                log_scales = torch.cat([ls[keep], new["log_scales"]]).requires_grad_(True)
                quats = torch.cat([quats.detach()[keep], new["quats"]]).requires_grad_(True)
                opac_logits = torch.cat([opac_logits.detach()[keep], new["opac"]]).requires_grad_(True)
                f_dc = torch.cat([f_dc.detach()[keep], new["f_dc"]]).requires_grad_(True)
                n = len(means)
                grad_accum = torch.zeros(n)
                grad_count = torch.zeros(n)
                ndens += len(cand)
                opt = make_opt()
    # final prune: transparent Gaussians, then floaters outside the workspace (fgs_gaussian.floaters)
    with torch.no_grad():
        keep = torch.sigmoid(opac_logits) > cfg.prune_opacity
        floaters = _floaters(means.detach(), log_scales.detach(), obs, cfg) & keep.numpy()
        keep &= torch.from_numpy(~floaters)
        means, log_scales, quats, opac_logits, f_dc = (t.detach()[keep].contiguous() for t in (means, log_scales, quats, opac_logits, f_dc))
        quats = torch.nn.functional.normalize(quats, dim=-1)
    t_fit = time.perf_counter() - t_start

    # quality on the input views (behind the Gaussians: the environment map, or the constant background)
    psnr = []
    with torch.no_grad():
        sc, op = torch.exp(log_scales), torch.sigmoid(opac_logits)
        col = torch.clamp(0.5 + SH_C0 * f_dc, 0.0, 1.0)
        renders = [rast.render(means, quats, sc, op, col, v.cam, slot=vi)[::2] for vi, v in enumerate(views)]
        environment = _environment(renders, views, obs, bg_rgb) if cfg.prune_floaters and need_depth else None
        for vi, (v, (out_c, out_a)) in enumerate(zip(views, renders)):
            back = bg if environment is None else torch.from_numpy(environment.render(obs.frames[vi].camera))
            rgb = torch.clamp(out_c + (1.0 - out_a)[..., None] * back, 0, 1)
            mse = float(((rgb - v.rgb) ** 2).mean())
            psnr.append(10 * math.log10(1.0 / max(mse, 1e-12)))

    # semantic features
    t0 = time.perf_counter()
    fmaps = list(features) if features is not None else features_from_detections(obs)
    feats = basis = emb = None
    vocab: tuple[str, ...] = ()
    if fmaps:
        basis = _feature_space(fmaps, int(cfg.feature_dim), rng)
        vocab, emb = _merge_vocabulary(fmaps)
        if cfg.backend == "cpu":
            feats = distill_features(rast, (means, quats, sc, op), views, fmaps, basis)
        else:  # distillation uses the CPU kernel's backward
            from fgs_gaussian.rasterizer import CPURasterizer

            feats = distill_features(CPURasterizer(), (means, quats, sc, op), views, fmaps, basis)
    t_feat = time.perf_counter() - t0
    info = {
        "fit_s": t_fit,
        "features_s": t_feat,
        "iterations": int(cfg.iterations),
        "num_gaussians": int(len(means)),
        "densified": int(ndens),
        "densify_grad_quantiles": grad_pct,
        "loss_first": losses[0] if losses else None,
        "loss_last": losses[-1] if losses else None,
        "psnr_views": psnr,
        "depth_supervision": need_depth,
        "backend": cfg.backend,
        "background": [float(c) for c in bg_rgb],
        "fit_scale": int(scale),
        "fit_size": [int(obs.frames[0].camera.width), int(obs.frames[0].camera.height)],
        "budget": init_budget,
        "floaters_pruned": int(floaters.sum()),
    }
    return GaussianModel(
        means=means.numpy().astype(np.float32),
        quats=quats.numpy().astype(np.float32),
        log_scales=log_scales.numpy().astype(np.float32),
        opacity_logits=opac_logits.numpy().astype(np.float32),
        f_dc=f_dc.numpy().astype(np.float32),
        features=feats,
        feature_basis=basis,
        vocabulary=vocab,
        text_embeddings=emb,
        info=info,
        environment=environment,
    )
