"""``detector=geometric``: class-agnostic object instances from fused RGB-D, no model weights.

The views are fused in the world frame, the table plane is found and removed, and what stands
on it is split into instances along colour edges in a voxel graph (see
``fgs_detectors.config.GeometricDetectorConfig`` for every step and option). Each instance is
one physical object seen from every view at once (so it has the same ``instance_id`` in each
frame's detections), projected back into each view as a mask. A labeller names the instances;
without one they are ``object_0``, ``object_1``, ... in order of x, then y.

Numpy and scipy only; the frames' cameras (``T_world_cam``) must be calibrated to the world.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from fgs_core.app.detection import GEOMETRY_KEY
from fgs_core.errors import ConfigError, DetectionError
from fgs_core.geometry.grouping import merge_pairs
from fgs_core.geometry.points import backproject, depth_edge_mask, fit_plane, voxel_ids
from fgs_core.geometry.polygons import share_within_hull
from fgs_core.geometry.support_plane import (
    SupportPlane,
    SupportPlaneError,
    SupportPlaneOptions,
    check_scene_below_camera,
    choose_support_plane,
    outside_polygon,
)
from fgs_core.geometry.workspace_edge import beyond_sides, reach_past_sides
from fgs_core.types import UNNAMED_PREFIX, Detection, ObjectInstance, Observation
from fgs_core.validation import validate_observation
from fgs_detectors.config import GeometricDetectorConfig
from fgs_detectors.footprint_split import coplanar_strip, height_parts, stack_parts, waist_parts

__all__ = ["GeometricDetector", "Segmentation", "color_features", "detection_geometry", "label_instances", "merge_named_fragments"]

_REFERENCE_PIXELS = 320 * 240  # the sizes in pixels of the options are for this image size


def color_features(rgb01: np.ndarray) -> np.ndarray:
    """(N,4) colour features of (N,3) RGB in [0, 1]: the chromaticity (RGB minus its mean, over
    the mean plus 0.1, so a shaded face of an object keeps its value) and 0.3 times the mean
    brightness."""
    rgb01 = np.asarray(rgb01, dtype=np.float32)
    lum = rgb01.mean(axis=1, keepdims=True)
    chroma = (rgb01 - lum) / (lum + 0.1)
    return np.concatenate([chroma, 0.3 * lum], axis=1)


def _neighbour_pairs(coords: np.ndarray, radius: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j), i != j, of voxels whose coordinates differ by at most ``radius`` on
    each axis (1: the 26-neighbours); each pair once."""
    c = np.asarray(coords, dtype=np.int64) + radius
    dims = c.max(axis=0) + radius + 1 if len(c) else np.ones(3, np.int64)
    key = (c[:, 0] * dims[1] + c[:, 1]) * dims[2] + c[:, 2]
    order = np.argsort(key)
    skey = key[order]
    ii, jj = [], []
    r = range(-radius, radius + 1)
    for off in [(dx, dy, dz) for dx in r for dy in r for dz in r]:
        if off <= (0, 0, 0):  # half of the 26 offsets: every pair once
            continue
        k2 = ((c[:, 0] + off[0]) * dims[1] + (c[:, 1] + off[1])) * dims[2] + (c[:, 2] + off[2])
        pos = np.searchsorted(skey, k2)
        pos = np.minimum(pos, len(skey) - 1)
        hit = skey[pos] == k2
        ii.append(np.flatnonzero(hit))
        jj.append(order[pos[hit]])
    if not ii:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(ii), np.concatenate(jj)


def _components(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    g = coo_matrix((np.ones(len(i), np.int8), (i, j)), shape=(n, n))
    return connected_components(g, directed=False)[1]


def _voxel_normals(M: int, i: np.ndarray, j: np.ndarray, centres: np.ndarray, view_dir: np.ndarray) -> np.ndarray:
    """(M,3) unit surface normals of voxels: the least-variance direction of each voxel's
    centre and its 26 neighbours' centres, turned towards the cameras that saw it."""
    a = np.concatenate([i, j, np.arange(M)])
    b = np.concatenate([j, i, np.arange(M)])
    n = np.bincount(a, minlength=M).astype(np.float64)
    c = centres[b]
    mu = np.stack([np.bincount(a, weights=c[:, k], minlength=M) for k in range(3)], 1) / n[:, None]
    cov = np.zeros((M, 3, 3))
    for r in range(3):
        for q in range(r, 3):
            cov[:, r, q] = np.bincount(a, weights=c[:, r] * c[:, q], minlength=M) / n - mu[:, r] * mu[:, q]
            cov[:, q, r] = cov[:, r, q]
    normals = np.linalg.eigh(cov)[1][:, :, 0]
    flip = np.einsum("ij,ij->i", normals, view_dir) < 0
    normals[flip] *= -1
    return normals


def _valley_depth(M: int, coords: np.ndarray, centres: np.ndarray, view_dir: np.ndarray, radius: int = 2) -> np.ndarray:
    """(M,) how far each voxel's neighbourhood (its neighbours within ``radius`` voxels) rises
    above it along its normal (metres): about zero on a plane, a smooth bowl or a sphere's side,
    positive in a concave crease (a valley: two surfaces meeting, each turning towards the
    other), negative on a convex edge."""
    i, j = _neighbour_pairs(coords, radius)
    normals = _voxel_normals(M, i, j, centres, view_dir)
    a = np.concatenate([i, j])
    b = np.concatenate([j, i])
    n = np.maximum(np.bincount(a, minlength=M), 1).astype(np.float64)
    mu = np.stack([np.bincount(a, weights=centres[b, k], minlength=M) for k in range(3)], 1) / n[:, None]
    rise = np.einsum("ij,ij->i", mu - centres, normals)
    # averaged over the voxel and its 26-neighbours: a voxel's own depth noise is not a crease
    near = (np.abs(coords[i] - coords[j]).max(axis=1) <= 1) if len(i) else np.zeros(0, bool)
    a1 = np.concatenate([i[near], j[near], np.arange(M)])
    b1 = np.concatenate([j[near], i[near], np.arange(M)])
    return np.bincount(a1, weights=rise[b1], minlength=M) / np.bincount(a1, minlength=M)


def _image_voxel_pairs(obs: Observation, inv: np.ndarray, view: np.ndarray, pix: np.ndarray, M: int, step_m: float):
    """The voxel pairs that neighbour in some image: (a, b, pixel pairs, of which across a depth
    step of more than ``step_m``), a < b, summed over the views' 4-neighbour pixel pairs."""
    keys, steps = [], []
    for fi, frame in enumerate(obs.frames):
        depth = np.asarray(frame.depth, dtype=np.float32)
        H, W = depth.shape
        sel = view == fi
        img = np.full(H * W, -1, np.int64)
        img[pix[sel]] = inv[sel]
        img = img.reshape(H, W)
        for p, q, dp, dq in ((img[:, :-1], img[:, 1:], depth[:, :-1], depth[:, 1:]), (img[:-1], img[1:], depth[:-1], depth[1:])):
            m = (p >= 0) & (q >= 0) & (p != q)
            a, b = p[m], q[m]
            keys.append(np.minimum(a, b) * M + np.maximum(a, b))
            steps.append(np.abs(dp[m] - dq[m]) > step_m)
    if not keys:
        z = np.zeros(0, np.int64)
        return z, z, z.astype(float), z.astype(float)
    uk, k = np.unique(np.concatenate(keys), return_inverse=True)
    n_all = np.bincount(k).astype(np.float64)
    n_step = np.bincount(k, weights=np.concatenate(steps).astype(np.float64))
    return uk // M, uk % M, n_all, n_step


def merge_named_fragments(
    instances: Sequence[ObjectInstance], labels: Sequence[tuple[str, float]], share: float = 0.5, grow: float = 0.01
) -> tuple[list[ObjectInstance], list[tuple[str, float]]]:
    """Merge instances given the same name when one lies within the other's footprint (at
    least ``share`` of its points within ``grow`` metres of the other's xy hull): the pieces of
    one object that the segmentation left apart (an open box seen from one camera), which would
    make its name ambiguous. Two objects of one name side by side stay two. Unnamed instances
    are never merged. Returns the instances (masks and points joined, the first one's id) and
    their labels (the higher confidence)."""
    def join(x: tuple[ObjectInstance, tuple[str, float]], y: tuple[ObjectInstance, tuple[str, float]]):
        (p, lp), (q, lq) = x, y
        if lp[0] != lq[0] or lp[0].startswith(UNNAMED_PREFIX):
            return None
        a, b = (p, q) if len(p.points) <= len(q.points) else (q, p)
        if share_within_hull(np.asarray(a.points)[:, :2], np.asarray(b.points)[:, :2], grow) < share:
            return None
        masks = tuple(None if ma is None and mb is None else (ma if mb is None else mb if ma is None else ma | mb)
                      for ma, mb in zip(p.masks, q.masks))
        joined = ObjectInstance(id=p.id, masks=masks, points=np.concatenate([p.points, q.points]), colors=np.concatenate([p.colors, q.colors]))
        return joined, (lp[0], max(lp[1], lq[1]))

    pairs = merge_pairs(list(zip(instances, labels)), join)
    return [p for p, _ in pairs], [lab for _, lab in pairs]


def label_instances(
    obs: Observation,
    instances: Sequence[ObjectInstance],
    vocabulary: Sequence[str],
    labeller: Any,
    min_label_score: float,
    unnamed_confidence: float,
) -> Observation:
    """``obs`` with every frame's detections from class-agnostic ``instances`` (one per instance
    whose mask in that frame is not None, ``instance_id`` its id), named by ``labeller`` (any
    ``fgs_core.interfaces.Labeller``, or None): an instance's best label scoring at least
    ``min_label_score``, else ``object_<id>`` with confidence ``unnamed_confidence``. Instances
    given one name that lie within each other's footprint are merged first
    (``merge_named_fragments``). The class-agnostic detectors (``geometric``, ``sam_auto``)
    share it."""
    names: list[dict[str, float]] = [{} for _ in instances]
    if labeller is not None and instances:
        names = list(labeller.label(obs, list(instances), list(vocabulary)))
        if len(names) != len(instances):
            raise DetectionError(f"the labeller named {len(names)} of {len(instances)} instances; it must return one mapping each")
    labels: list[tuple[str, float]] = []
    for inst, scores in zip(instances, names):
        best = max(scores.items(), key=lambda kv: kv[1]) if scores else None
        if best is not None and float(best[1]) >= min_label_score:
            labels.append((str(best[0]), float(min(1.0, best[1]))))
        else:  # numbered by the instance, as the viewer shows it, whatever else is named
            labels.append((f"{UNNAMED_PREFIX}{inst.id}", unnamed_confidence))
    merged, labels = merge_named_fragments(instances, labels)
    frames = []
    for fi, frame in enumerate(obs.frames):
        dets = tuple(
            Detection(mask=inst.masks[fi], label=lab, confidence=conf, instance_id=inst.id)
            for inst, (lab, conf) in zip(merged, labels)
            if inst.masks[fi] is not None
        )
        frames.append(dataclasses.replace(frame, detections=dets))
    return dataclasses.replace(obs, frames=tuple(frames))


@dataclass
class Segmentation:
    """The class-agnostic result of ``GeometricDetector.segment``: the instances (masks per
    frame, fused points) and the table plane (a point on it and its unit normal, world frame).

    The support surface found (``fgs_core.geometry.support_plane``): ``table_height`` (its z, metres),
    ``table_polygon`` (K,2 world x, y, counter-clockwise: the convex hull of the chosen plane's
    inliers in every view), ``support_planes`` (per frame index, the chooser's record: chosen
    plane and every candidate, with why; frames without one are missing), ``dropped_points``
    (N,3 world) and ``dropped_frames`` (N, the frame index of each) the workspace points above
    the table's band whose footprint lies beyond the table's edge (more than
    ``table_edge_margin`` outside ``table_polygon``), which are not objects."""

    instances: list[ObjectInstance]
    table_point: np.ndarray
    table_normal: np.ndarray
    timings_s: dict[str, float]
    table_height: float = 0.0
    table_polygon: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    support_planes: dict[int, SupportPlane] = dataclasses.field(default_factory=dict)
    dropped_points: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
    dropped_frames: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int32))


def detection_geometry(seg: Segmentation) -> dict:
    """What ``detections.png`` draws besides the masks (``fgs_core.app.detection.GEOMETRY_KEY``):
    the table plane (point, unit normal; its outline ``table_polygon``, (K,2) world xy, when
    the segmentation has one) and ``dropped_points`` ((N,3) world points dropped as outside
    the table), in plain lists and arrays."""
    polygon = getattr(seg, "table_polygon", None)
    dropped = getattr(seg, "dropped_points", None)
    return {
        "table": {
            "point": [float(v) for v in np.asarray(seg.table_point, float).reshape(3)],
            "normal": [float(v) for v in np.asarray(seg.table_normal, float).reshape(3)],
            "polygon": None if polygon is None else np.asarray(polygon, float).reshape(-1, 2).tolist(),
        },
        "dropped_points": None if dropped is None else np.asarray(dropped, np.float32).reshape(-1, 3),
    }


class GeometricDetector:
    """Implements ``fgs_core.interfaces.Detector``. ``options`` are the fields of
    ``GeometricDetectorConfig`` (declared there only; ``self.cfg`` holds them);
    ``labeller`` (any ``fgs_core.interfaces.Labeller``, or None) names the instances."""

    def __init__(self, labeller: Any = None, **options: Any) -> None:
        fields = {f.name for f in dataclasses.fields(GeometricDetectorConfig)} - {"_target_"}
        unknown = sorted(set(options) - fields - {"_target_"})
        if unknown:
            raise ConfigError(f"detector=geometric has no option {', '.join(unknown)}; options: {', '.join(sorted(fields))}")
        cfg = GeometricDetectorConfig(**{k: v for k, v in options.items() if k != "_target_"})
        for name in ("voxel_size", "color_threshold", "mixed_threshold", "fragment_gap", "crease_depth", "crease_share", "depth_step"):
            if not float(getattr(cfg, name)) > 0:
                raise ConfigError(f"detector.{name} must be > 0, got {getattr(cfg, name)}")
        if not -1.0 <= float(cfg.bend_cos) <= 1.0 or not 0.0 <= float(cfg.convex_share) <= 1.0:
            raise ConfigError(f"detector.bend_cos must be in [-1, 1] and detector.convex_share in [0, 1], got {cfg.bend_cos}, {cfg.convex_share}")
        if int(cfg.crease_grow) < 0:
            raise ConfigError(f"detector.crease_grow must be >= 0 (voxels), got {cfg.crease_grow}")
        if cfg.table_margin < 0 or cfg.max_table_margin < cfg.table_margin:
            raise ConfigError(f"detector.table_margin ({cfg.table_margin}) must be >= 0 and <= max_table_margin ({cfg.max_table_margin})")
        if not 0.0 <= float(cfg.unnamed_confidence) <= 1.0:
            raise ConfigError(f"detector.unnamed_confidence must be in [0, 1], got {cfg.unnamed_confidence}")
        support = dict(cfg.support or {})
        known = {f.name for f in dataclasses.fields(SupportPlaneOptions)}
        bad = sorted(set(support) - known)
        if bad:
            raise ConfigError(f"detector.support has no option {', '.join(bad)}; options (fgs_core.geometry.support_plane.SupportPlaneOptions): {', '.join(sorted(known))}")
        if cfg.table_edge_margin < 0 or cfg.table_prior_snap < 0:
            raise ConfigError(f"detector.table_edge_margin ({cfg.table_edge_margin}) and detector.table_prior_snap ({cfg.table_prior_snap}) must be >= 0")
        self.support_options = SupportPlaneOptions(**{"seed": cfg.seed, **support})
        self.cfg = cfg
        self.labeller = labeller
        self.last_segmentation: Segmentation | None = None

    # ------------------------------------------------------------------ detector contract
    def detect(self, obs: Observation, vocabulary: Sequence[str]) -> Observation:
        """Every frame's detections: one per instance visible in it (see the module doc)."""
        seg = self.segment(obs)
        self.last_segmentation = seg
        named = label_instances(obs, seg.instances, vocabulary, self.labeller, self.cfg.min_label_score, self.cfg.unnamed_confidence)
        meta = {**dict(named.metadata or {}), GEOMETRY_KEY: detection_geometry(seg)}
        return dataclasses.replace(named, metadata=meta)

    # ------------------------------------------------------------------ segmentation
    def segment(self, obs: Observation) -> Segmentation:
        """The class-agnostic instances of ``obs`` (no labeller involved)."""
        validate_observation(obs)
        t0 = time.perf_counter()
        lo, hi = np.asarray(obs.workspace.lower, float), np.asarray(obs.workspace.upper, float)
        P, C, view, pix, eyes = [], [], [], [], []
        ring = []  # points just outside the workspace's sides: where a fixture continues
        pad = self.cfg.fixture_reach + 2.0 * self.cfg.voxel_size
        unknown = []  # per frame: pixels without a usable depth (missing or flying)
        for fi, frame in enumerate(obs.frames):
            depth = np.asarray(frame.depth)
            keep = ~depth_edge_mask(depth, self.cfg.edge_jump) if self.cfg.edge_jump > 0 else None
            pts, px = backproject(depth, frame.camera, keep)
            check_scene_below_camera(pts, np.asarray(frame.camera.T_world_cam, float)[:3, 3], frame.camera.name)
            inside = np.all((pts >= lo) & (pts <= hi), axis=1)
            ring.append(pts[beyond_sides(pts, lo, hi, pad)])
            pts, px = pts[inside], px[inside]
            rgb = np.asarray(frame.rgb).reshape(-1, 3)[px].astype(np.float32) / 255.0
            P.append(pts)
            C.append(rgb)
            view.append(np.full(len(pts), fi, np.int32))
            pix.append(px)
            eyes.append(np.asarray(frame.camera.T_world_cam, float)[:3, 3])
            valid = np.isfinite(depth) & (depth > 0)
            if keep is not None:
                valid &= keep
            unknown.append(~valid)
        P = np.concatenate(P) if P else np.zeros((0, 3))
        C = np.concatenate(C) if C else np.zeros((0, 3), np.float32)
        VIEW = np.concatenate(view) if view else np.zeros(0, np.int32)
        PIX = np.concatenate(pix) if pix else np.zeros(0, np.int64)
        if len(P) < 100:
            raise DetectionError(
                f"the views hold {len(P)} depth points inside the workspace {lo.round(3).tolist()}..{hi.round(3).tolist()}; "
                "check the depth units (metres), the cameras' T_world_cam and the workspace bounds"
            )
        F = color_features(C)
        t_fuse = time.perf_counter()

        names = [f.camera.name for f in obs.frames]
        centre, normal, height, margin, table_h, poly, choices = self._table(P, float(obs.table_height), VIEW, eyes, names)
        outside = outside_polygon(P[:, :2], poly, self.cfg.table_edge_margin) if len(poly) >= 3 else np.zeros(len(P), bool)
        dropped = np.flatnonzero(outside & (height > margin))
        fg = (height > margin) & ~outside
        band = (height <= margin) & (height > -3.0 * margin) & ~outside
        # a tray's bed or a bowl's floor lies within the table band: its points join the
        # objects' when their colour is not the table's
        tf = np.median(F[band], axis=0) if band.any() else np.zeros(F.shape[1])
        dist = np.linalg.norm(F - tf, axis=1)
        table_spread = 1.4826 * float(np.median(dist[band])) if band.any() else 0.0
        not_table = band & (dist > max(self.cfg.table_color_distance, 3.0 * table_spread))
        fg = np.flatnonzero(fg | not_table)
        band = np.flatnonzero(band & ~not_table)
        ring = np.concatenate(ring) if ring else np.zeros((0, 3))
        ring = ring[(ring - centre) @ normal > margin]  # off the table (a bigger table goes on past the sides)
        t_table = time.perf_counter()

        point_inst = np.full(len(P), -1, dtype=np.int64)
        if len(fg):
            inv, coords, _ = voxel_ids(P[fg], self.cfg.voxel_size, lo)
            M = len(coords)
            cnt = np.bincount(inv, minlength=M).astype(np.float64)
            mean = np.stack([np.bincount(inv, weights=F[fg, d], minlength=M) for d in range(F.shape[1])], 1) / cnt[:, None]
            sq = np.bincount(inv, weights=np.einsum("ij,ij->i", F[fg], F[fg]), minlength=M) / cnt
            spread = np.sqrt(np.maximum(sq - np.einsum("ij,ij->i", mean, mean), 0.0))
            centres = np.stack([np.bincount(inv, weights=P[fg, d], minlength=M) for d in range(3)], 1) / cnt[:, None]
            to_eye = np.asarray(eyes)[VIEW[fg]] - P[fg]
            to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
            view_dir = np.stack([np.bincount(inv, weights=to_eye[:, d], minlength=M) for d in range(3)], 1)
            cues = None
            if self.cfg.crease_split:
                cues = {
                    "height": np.bincount(inv, weights=height[fg], minlength=M) / cnt,
                    "image_pairs": _image_voxel_pairs(obs, inv, VIEW[fg], PIX[fg], M, self.cfg.depth_step),
                }
            vlabel = self._split(coords, mean, spread, cnt, centres, view_dir, cues)
            if self.cfg.height_split:
                vlabel, origin = self._split_heights(vlabel, P[fg], inv, VIEW[fg])
                if self.cfg.strip_tol > 0:
                    vlabel = self._give_strips(vlabel, P[fg], inv, origin)
            vlabel = self._drop(vlabel, centres, lo, hi, ring)
            point_inst[fg] = vlabel[inv]
            self._claim_base(P, F, band, point_inst, centres, vlabel, mean)
        t_seg = time.perf_counter()

        ids = [int(k) for k in np.unique(point_inst) if k >= 0]
        # deterministic order: by x, then y of the instance's centroid
        cents = {k: P[point_inst == k].mean(axis=0) for k in ids}
        ids.sort(key=lambda k: (round(float(cents[k][0]), 4), round(float(cents[k][1]), 4)))
        masks = [[self._mask(PIX[(point_inst == k) & (VIEW == fi)], unknown[fi]) for fi in range(len(obs.frames))] for k in ids]
        # masks of one frame must not overlap: a pixel filled for two instances goes to neither
        for fi in range(len(obs.frames)):
            ms = [m[fi] for m in masks if m[fi] is not None]
            if len(ms) > 1:
                over = np.sum(ms, axis=0) > 1
                for m in masks:
                    if m[fi] is not None:
                        m[fi] = m[fi] & ~over
                        if not m[fi].any():
                            m[fi] = None
        instances = [
            ObjectInstance(id=new_id, masks=tuple(m), points=P[point_inst == k], colors=C[point_inst == k])
            for new_id, (k, m) in enumerate(zip(ids, masks))
        ]
        t_masks = time.perf_counter()
        return Segmentation(
            instances=instances,
            table_point=centre,
            table_normal=normal,
            table_height=table_h,
            table_polygon=poly,
            support_planes=choices,
            dropped_points=P[dropped],
            dropped_frames=VIEW[dropped],
            timings_s={
                "fuse_s": t_fuse - t0,
                "table_s": t_table - t_fuse,
                "segment_s": t_seg - t_table,
                "masks_s": t_masks - t_seg,
                "total_s": t_masks - t0,
            },
        )

    # ------------------------------------------------------------------ steps
    def _table(self, P: np.ndarray, table_height: float, view: np.ndarray, eyes: Sequence[np.ndarray], names: Sequence[str]):
        """The support surface: (point, unit normal of the plane fitted to all views, every
        point's height above the plane of its own view, the object margin, the table's z, its
        extent polygon (K,2 world x, y), the chooser's record per frame).

        Each view's support plane is chosen among its planes (``fgs_core.geometry.support_plane``: the
        horizontal one holding the objects; ``obs.table_height`` only a weak prior); the views
        agree on one (a view whose choice lies more than 3 cm from the others' median takes its
        candidate nearest that, or none; a view with no table patch of its own is cut in the
        fused band). Each view's height is measured from the plane fitted to
        that view alone, so a camera whose reported pose is tilted or raised by its calibration
        error still cuts its own table cleanly (the views then disagree only along the table).
        Within ``table_prior_snap`` of the prior, the prior's height is the table's (it is the
        known table top); a view whose chosen table lies mostly (90 %) within 3 cm of that level
        is cut as before, in that band, a view tilted out of it along its own plane."""
        rng = np.random.default_rng(self.cfg.seed)
        up = np.array([0.0, 0.0, 1.0])
        choices: dict[int, SupportPlane] = {}
        index: dict[int, np.ndarray] = {}
        errors: list[SupportPlaneError] = []
        for v in np.unique(view):
            idx = np.flatnonzero(view == v)
            if len(idx) < 200:
                continue
            try:
                sp = choose_support_plane(P[idx], self.support_options, up=up, eye=eyes[v], prior_height=table_height, camera=names[v])
            except SupportPlaneError as exc:
                if exc.kind != "none":
                    raise
                errors.append(exc)
                continue
            choices[int(v)], index[int(v)] = sp, idx
        if not choices:
            raise errors[0] if errors else DetectionError(f"found no table plane: {len(P)} depth points inside the workspace")
        med = float(np.median([sp.height for sp in choices.values()]))
        for v, sp in list(choices.items()):
            if abs(sp.height - med) > 0.03:
                near_med = [c for c in sp.candidates if not c.rejected and abs(c.height - med) <= 0.03]
                if near_med:
                    sp.chosen = near_med[0]
                else:
                    del choices[v], index[v]
        med = float(np.median([sp.height for sp in choices.values()]))
        snap = abs(med - table_height) <= self.cfg.table_prior_snap
        level = float(table_height) if snap else med
        near = np.abs(P[:, 2] - level) < 0.03
        if near.sum() < 200:
            raise DetectionError(
                f"found no table plane: {int(near.sum())} depth points within 3 cm of the table found at z {level:.3f} m; "
                "check the extrinsics and the workspace bounds")

        def plane(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
            sample = P[rng.choice(idx, min(len(idx), 6000), replace=False)]
            c, n, _ = fit_plane(sample, inlier_m=0.004, iterations=80, rng=rng)
            h = (P[idx] - c) @ n
            inl = np.abs(h) < 0.006
            sigma = 1.4826 * float(np.median(np.abs(h[inl]))) if inl.sum() > 50 else 0.0
            return c, n, sigma

        centre, normal, sigma = plane(np.flatnonzero(near))
        height = (P - centre) @ normal
        sigmas = [sigma]
        for v in np.unique(view):
            sp = choices.get(int(v))
            own = near
            if sp is not None:
                c = sp.chosen
                held = float(np.mean(np.abs(P[index[int(v)][c.index], 2] - level) < 0.03))
                if held < 0.9:  # a tilted view whose table leaves the level band: the band along its own plane
                    own = np.abs((P - c.point) @ c.normal) < 0.03
            idx = np.flatnonzero(own & (view == v))
            if len(idx) < 200:
                continue  # too little table in this view: the fused plane stands
            c, n, sg = plane(idx)
            sel = view == v
            height[sel] = (P[sel] - c) @ n
            sigmas.append(sg)
        margin = float(np.clip(4.0 * max(sigmas), self.cfg.table_margin, self.cfg.max_table_margin))
        inl = [index[v][sp.chosen.index] for v, sp in choices.items()]
        from fgs_core.geometry.polygons import convex_hull_2d

        xy = P[np.concatenate(inl), :2]
        poly = convex_hull_2d(xy[:: max(1, len(xy) // 40000)], degenerate="box", pad=1e-3)
        return centre, normal, height, margin, level, poly, choices

    def _split(self, coords, mean, spread, cnt, centres, view_dir, cues=None) -> np.ndarray:
        """Instance label per voxel (-1: none) by colour edges in the 26-neighbour voxel graph
        (with ``cues``, the ``crease_split`` cues: also at concave creases and depth steps),
        then pieces of different colours rejoined where they meet without a concave crease."""
        M = len(coords)
        i, j = _neighbour_pairs(coords)
        normals = _voxel_normals(len(coords), i, j, centres, view_dir)
        diff = np.linalg.norm(mean[i] - mean[j], axis=1)
        mixed = spread > self.cfg.mixed_threshold
        keep = (diff < self.cfg.color_threshold) & ~mixed[i] & ~mixed[j]
        crease = np.zeros(len(i), bool)
        valley = np.zeros(M, bool)
        if cues is not None:
            # voxels in a concave crease join no one at first: a band that parts the surfaces
            valley = _valley_depth(M, coords, centres, view_dir) > self.cfg.crease_depth
            # grown by ``crease_grow`` voxels, so no diagonal step leaks across the band, nor a
            # corner where the crease meets a convex edge
            for _ in range(self.cfg.crease_grow):
                grown = valley.copy()
                grown[i[valley[j]]] = True
                grown[j[valley[i]]] = True
                valley = grown
            cues["valley"] = valley
            crease = valley[i] | valley[j]
            # and no link across a sharp bend (where a crease meets a convex edge, say); the
            # faces of one object rejoin below, their junction is no crease
            keep &= ~crease & (np.einsum("ij,ij->i", normals[i], normals[j]) > self.cfg.bend_cos)
        comp = _components(M, i[keep], j[keep])
        sizes = np.bincount(comp, minlength=comp.max() + 1 if M else 0)
        label = np.where(sizes[comp] >= max(3, self.cfg.min_object_voxels // 3), comp, -1)
        # mixed voxels and small pieces join the neighbouring instance of the nearest colour
        # (across a crease only when nothing else is near)
        a_all = np.concatenate([i, j])
        b_all = np.concatenate([j, i])
        penalty = np.concatenate([crease, crease]) * 10.0
        for _ in range(64):
            todo = label < 0
            if not todo.any():
                break
            cand = todo[a_all] & (label[b_all] >= 0)
            if not cand.any():
                break
            a, b = a_all[cand], b_all[cand]
            lab = label[b]
            cost = np.linalg.norm(mean[a] - mean[b], axis=1) + penalty[cand]
            order = np.lexsort((cost, a))
            first = np.ones(len(order), bool)
            first[1:] = a[order][1:] != a[order][:-1]
            label[a[order][first]] = lab[order][first]
        if cues is not None and (label < 0).any():
            # what no coloured piece reached (an object whose voxels all mix colours: a
            # low-contrast or noisy one) is a piece of its own, by geometry alone
            rest = label < 0
            link = rest[i] & rest[j] & ~crease
            rc = _components(M, i[link], j[link])
            rs = np.bincount(rc[rest], minlength=M)
            big = rest & (rs[rc] >= self.cfg.min_object_voxels)
            label[big] = M + rc[big]
        return self._merge_pieces(label, i, j, mean, cnt, centres, normals, cues)

    def _merge_pieces(self, label, i, j, mean, cnt, centres, normals, cues=None) -> np.ndarray:
        """Merge neighbouring pieces that are one object: their point-weighted mean colours
        are within ``merge_threshold`` (a shading gradient), or they meet without a concave
        crease (a printed box, a two-tone sponge); touching objects meet in a crease, where
        each one's surface turns towards the other (at least ``concave_share`` of the voxel
        pairs along the junction bend inwards by ``concave_min``)."""
        ok = label >= 0
        if not ok.any():
            return label
        _, lab = np.unique(label[ok], return_inverse=True)
        dense = np.full(len(label), -1, np.int64)
        dense[ok] = lab
        K = int(lab.max()) + 1
        w = cnt[ok]
        seg_mean = np.stack([np.bincount(lab, weights=mean[ok, d] * w, minlength=K) for d in range(mean.shape[1])], 1)
        seg_mean /= np.bincount(lab, weights=w, minlength=K)[:, None]
        a, b = dense[i], dense[j]
        touch = (a >= 0) & (b >= 0) & (a != b)
        ii, jj = i[touch], j[touch]
        a, b = a[touch], b[touch]
        d = centres[ii] - centres[jj]
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        concave = np.einsum("ij,ij->i", normals[ii] - normals[jj], d) < -self.cfg.concave_min
        lo_, hi_ = np.minimum(a, b), np.maximum(a, b)
        key = lo_ * K + hi_
        uk, inv_k = np.unique(key, return_inverse=True)
        n_pairs = np.bincount(inv_k)
        n_concave = np.bincount(inv_k, weights=concave.astype(np.float64))
        pa, pb = uk // K, uk % K
        close = np.linalg.norm(seg_mean[pa] - seg_mean[pb], axis=1) < self.cfg.merge_threshold
        apart = np.zeros(len(pa), bool)
        sizes = np.bincount(lab, minlength=K)
        step_apart = np.zeros((0, 2), np.int64)
        if cues is not None:
            # a junction along a concave crease parts two objects, whatever their colours,
            # unless the smaller piece is a floor (a box's bottom inside its walls)
            valley = cues["valley"]
            n_valley = np.bincount(inv_k, weights=(valley[ii] | valley[jj]).astype(np.float64), minlength=len(uk))
            top = np.full(K, -np.inf)
            np.maximum.at(top, lab, cues["height"][ok])
            bottom = np.full(K, np.inf)
            np.minimum.at(bottom, lab, cues["height"][ok])
            smaller = np.where(sizes[pa] <= sizes[pb], pa, pb)
            # pieces of different colours only when the smaller stands on the other, not on
            # the table (a can on a tin; a knife's blade beside its handle stays with it)
            apart = (close | (bottom[smaller] > self.cfg.floor_height)) & (n_valley >= self.cfg.crease_share * n_pairs)
            # and not where they also meet along a convex edge (a box's walls at its outer
            # corner): objects that touch meet in the crease alone
            convex = np.einsum("ij,ij->i", normals[ii] - normals[jj], d) > self.cfg.concave_min
            n_convex = np.bincount(inv_k, weights=convex.astype(np.float64), minlength=len(uk))
            apart &= n_convex < self.cfg.convex_share * n_pairs
            # nor when the smaller is too small to be an object (a sliver of a tray's wall)
            apart &= (top[smaller] > self.cfg.floor_height) & (sizes[smaller] >= self.cfg.crease_min_voxels)
            # nor when the smaller lies within the bigger's footprint and below its top: the
            # inside of a bowl, a cup or a tray (a can in a bowl stands above its rim)
            for q in np.flatnonzero(apart):
                small = int(smaller[q])
                big = int(pb[q] if small == pa[q] else pa[q])
                apart[q] = not self._inside_below(small, big, dense, centres, top)
            # so do pieces that the images show apart: where they neighbour in a view, the
            # depth mostly jumps (one in front of the other), unless one stands within the
            # other's footprint (a bowl's inside behind its front rim)
            step_apart = self._step_apart(cues["image_pairs"], dense, K, sizes, centres, top)
            if len(step_apart):
                sk = set((step_apart[:, 0] * K + step_apart[:, 1]).tolist())
                apart |= close & np.isin(uk, np.fromiter(sk, np.int64, len(sk)))
            close &= ~apart
        # pieces of two colours are one object when one stands within the other's footprint
        # (a sponge's top layer on its body, a label on a box's side) and they do not meet in
        # a crease (an apple in a bowl)
        stacked = np.zeros(len(pa), bool)
        for q in np.flatnonzero(~close & ~apart & (n_concave < self.cfg.concave_share * n_pairs)):
            small, big = (pa[q], pb[q]) if sizes[pa[q]] <= sizes[pb[q]] else (pb[q], pa[q])
            xy_small = centres[dense == small, :2]
            stacked[q] = share_within_hull(xy_small, centres[dense == big, :2], grow=2.5 * self.cfg.voxel_size) >= 0.6
            if stacked[q] and self.cfg.stack_height > 0:
                # not an object standing on the other (a jar on a tin): it starts at the
                # other's top and rises more than stack_height above it; a sponge's layer or a
                # cap is lower, a label lies within the other's heights
                zs, zb = centres[dense == small, 2], centres[dense == big, 2]
                top_b = np.percentile(zb, 95)
                if np.percentile(zs, 5) >= top_b - self.cfg.voxel_size * 2.5 and np.percentile(zs, 95) >= top_b + self.cfg.stack_height:
                    stacked[q] = False
        join = close | stacked
        merged = _components(K, pa[join], pb[join])
        merged = self._join_fragments(merged, dense, centres, mean, cnt, np.concatenate([np.stack([pa[apart], pb[apart]], 1), step_apart]) if cues is not None else None)
        return np.where(dense >= 0, merged[np.maximum(dense, 0)], -1)

    def _step_apart(self, image_pairs, dense: np.ndarray, K: int, sizes: np.ndarray, centres: np.ndarray, top: np.ndarray) -> np.ndarray:
        """(n,2) piece pairs (lower label first) that neighbour in the images at least 10 times,
        at least half of them across a depth step, unless the smaller lies within the bigger's
        footprint and below its top (a bowl's inside behind its front rim; not a can in it)."""
        va, vb, n_all, n_step = image_pairs
        if not len(va):
            return np.zeros((0, 2), np.int64)
        a, b = dense[va], dense[vb]
        sel = (a >= 0) & (b >= 0) & (a != b)
        lo_, hi_ = np.minimum(a[sel], b[sel]), np.maximum(a[sel], b[sel])
        uk, inv = np.unique(lo_ * K + hi_, return_inverse=True)
        tot = np.bincount(inv, weights=n_all[sel])
        stp = np.bincount(inv, weights=n_step[sel])
        out = []
        for q in np.flatnonzero((tot >= 10) & (stp >= 0.5 * tot)):
            x, y = int(uk[q] // K), int(uk[q] % K)
            small, big = (x, y) if sizes[x] <= sizes[y] else (y, x)
            if sizes[small] < self.cfg.crease_min_voxels:
                continue
            if not self._inside_below(small, big, dense, centres, top):
                out.append((x, y))
        return np.asarray(out, np.int64).reshape(-1, 2)

    def _inside_below(self, small: int, big: int, dense: np.ndarray, centres: np.ndarray, top: np.ndarray) -> bool:
        """Piece ``small`` lies within piece ``big``'s footprint (60 % of its voxels within 2.5
        voxels of the hull) and its top is not above ``big``'s: a part of a container."""
        if top[small] > top[big] + self.cfg.voxel_size:
            return False
        return share_within_hull(centres[dense == small, :2], centres[dense == big, :2], grow=2.5 * self.cfg.voxel_size) >= 0.6

    def _join_fragments(
        self, merged: np.ndarray, dense: np.ndarray, centres: np.ndarray, mean: np.ndarray, cnt: np.ndarray, apart: np.ndarray | None = None
    ) -> np.ndarray:
        """Join pieces of about one colour (``fragment_color_threshold``) whose footprints come
        within ``fragment_gap`` of each other on the table, at heights within twice that: the walls of a tray whose bed one view missed, a bowl's outside and
        inside that a single view sees apart (its rim hides the inside next to it)."""
        from scipy.spatial import cKDTree

        ok = dense >= 0
        lab = merged[np.maximum(dense, 0)]
        lab = np.where(ok, lab, -1)
        K = int(lab.max()) + 1 if ok.any() else 0
        if K < 2:
            return merged
        w = cnt[ok]
        seg_mean = np.stack([np.bincount(lab[ok], weights=mean[ok, d] * w, minlength=K) for d in range(mean.shape[1])], 1)
        seg_mean /= np.maximum(np.bincount(lab[ok], weights=w, minlength=K), 1e-9)[:, None]
        # the pairs of pieces of about one colour (and not found apart) that need a look; then,
        # per pair, whether any of their voxels come within the gap on the table at about the
        # same height (not the arm above an object)
        close = np.linalg.norm(seg_mean[:, None, :] - seg_mean[None, :, :], axis=2) < self.cfg.fragment_color_threshold
        close[np.tril_indices(K)] = False
        if apart is not None and len(apart):
            # pieces found to meet along a crease or a depth step are never joined again
            pa, pb = merged[apart[:, 0]], merged[apart[:, 1]]
            close[np.minimum(pa, pb), np.maximum(pa, pb)] = False
        cand = np.argwhere(close)
        if not len(cand):
            return merged
        gap = self.cfg.fragment_gap
        members = {int(k): np.flatnonzero(lab == k) for k in np.unique(cand)}
        box = {k: (centres[v].min(axis=0), centres[v].max(axis=0)) for k, v in members.items()}
        trees: dict[int, Any] = {}
        a, b = [], []
        for x, y in cand.tolist():
            (lx, hx), (ly, hy) = box[x], box[y]
            if np.any(lx[:2] - gap > hy[:2]) or np.any(ly[:2] - gap > hx[:2]) or lx[2] - 2 * gap > hy[2] or ly[2] - 2 * gap > hx[2]:
                continue
            for k in (x, y):
                if k not in trees:
                    trees[k] = cKDTree(centres[members[k], :2])
            near = trees[x].sparse_distance_matrix(trees[y], gap, output_type="ndarray")
            if len(near) and np.any(np.abs(centres[members[x][near["i"]], 2] - centres[members[y][near["j"]], 2]) <= 2.0 * gap):
                a.append(x)
                b.append(y)
        a, b = np.asarray(a, np.int64), np.asarray(b, np.int64)
        same = np.ones(len(a), bool)
        joined = _components(K, a[same], b[same])
        return joined[merged]

    def _split_heights(self, label: np.ndarray, points: np.ndarray, inv: np.ndarray, views: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Each instance (``label`` per voxel; ``points`` the object points, ``inv`` their
        voxel) split along the steps of its height map (``height_parts``, on the points):
        objects side by side or stacked that colour left together; and each part at a waist
        of its footprint (``waist_parts``, when ``waist_ratio`` > 0): objects of one height side
        by side; and each part where it narrows at one height (``stack_parts``, when
        ``stack_drop`` > 0): a stack of about one footprint. A voxel goes to the part most of
        its points fall in. Returns the labels and, per label, the one it was cut from (itself
        when not cut)."""
        out = label.copy()
        nxt = int(label.max()) + 1 if len(label) else 0
        origin = list(range(nxt))
        point_label = label[inv]
        for k in np.unique(label[label >= 0]):
            if np.count_nonzero(label == k) < 2 * self.cfg.min_object_voxels:
                continue
            sel = np.flatnonzero(point_label == k)
            parts = height_parts(points[sel], self.cfg.voxel_size, self.cfg.height_step, self.cfg.height_split_radius, levels=self.cfg.height_levels,
                                 views=None if views is None else views[sel])
            for cut in self._part_cuts():  # then each part at a waist, then where it narrows
                for q in range(int(parts.max()) + 1):
                    inq = np.flatnonzero(parts == q)
                    sub = cut(points[sel[inq]])
                    parts[inq[sub > 0]] = parts.max() + sub[sub > 0]
            if parts.max() == 0:
                continue
            vox, at = np.unique(inv[sel], return_inverse=True)
            votes = np.zeros((len(vox), int(parts.max()) + 1))
            np.add.at(votes, (at, parts), 1.0)
            part_of_voxel = votes.argmax(axis=1)
            for q in range(1, votes.shape[1]):
                out[vox[part_of_voxel == q]] = nxt
                origin.append(int(k))
                nxt += 1
        return out, np.asarray(origin, np.int64)

    def _give_strips(self, label: np.ndarray, points: np.ndarray, inv: np.ndarray, origin: np.ndarray | None = None) -> np.ndarray:
        """Each instance's strip that continues a neighbour's flat top (``coplanar_strip``)
        handed to that neighbour: the voxels most of whose points lie in the strip. Neighbours:
        footprints' boxes within two voxels of each other; the larger instance gives first.
        ``origin``: per label, the instance the height split cut it from; a strip is measured
        against what colour left together (an apple and the book's red spine beside it that the
        height split already cut apart: the spine is all of its part, but not most of the two)."""
        out = label.copy()
        origin = np.arange(int(label.max()) + 1 if len(label) else 0) if origin is None else origin
        sizes = np.bincount(label[label >= 0]) if (label >= 0).any() else np.zeros(0, np.int64)
        ids = sorted((int(k) for k in np.flatnonzero(sizes >= self.cfg.min_object_voxels)), key=lambda k: -sizes[k])
        point_label = out[inv]
        members = {k: np.flatnonzero(point_label == k) for k in ids}
        gap = 2.0 * self.cfg.voxel_size

        def box(k: int) -> tuple[np.ndarray, np.ndarray]:
            xy = points[members[k], :2]
            return xy.min(axis=0), xy.max(axis=0)

        for b in ids:
            for a in ids:
                sa, sb = members[a], members[b]
                if a == b or len(sa) == 0 or len(sb) == 0:
                    continue
                (lo_a, hi_a), (lo_b, hi_b) = box(a), box(b)
                if np.any(lo_a > hi_b + gap) or np.any(lo_b > hi_a + gap):
                    continue
                cut = int(np.count_nonzero((point_label >= 0) & (origin[np.maximum(point_label, 0)] == origin[a])))
                cut = cut if cut > len(sa) else 0  # the points colour left with it, when the height split cut it off
                moved = coplanar_strip(points[sa], points[sb], self.cfg.voxel_size, self.cfg.strip_tol, self.cfg.strip_reach,
                                       max_share=1.0 if cut else 0.7)
                if not moved.any() or (cut and moved.sum() > 0.7 * cut):
                    continue
                vox, at = np.unique(inv[sa], return_inverse=True)
                share = np.bincount(at, weights=moved.astype(float), minlength=len(vox)) / np.bincount(at, minlength=len(vox))
                out[vox[share > 0.5]] = b
                point_label = out[inv]
                members[a], members[b] = np.flatnonzero(point_label == a), np.flatnonzero(point_label == b)
        return out

    def _part_cuts(self) -> list:
        """The cuts applied to each height part, in order, as functions of its (N,3) points
        returning a part index per point (0: stays): the footprint's waist (``waist_ratio`` >
        0; not for a flat part under ``waist_min_height``: a box cutter's handle and blade),
        then where a stack narrows (``stack_drop`` > 0)."""
        cfg = self.cfg
        cuts = []
        if cfg.waist_ratio > 0:

            def waist(p: np.ndarray) -> np.ndarray:
                if len(p) and np.percentile(p[:, 2], 95) - np.percentile(p[:, 2], 5) < cfg.waist_min_height:
                    return np.zeros(len(p), np.int64)
                return waist_parts(p[:, :2], cfg.voxel_size, cfg.waist_radius, cfg.waist_ratio, min_solidity=cfg.waist_solidity)

            cuts.append(waist)
        if cfg.stack_drop > 0:
            cuts.append(lambda p: stack_parts(p, 2.5 * cfg.voxel_size, cfg.stack_drop, cfg.stack_radius, cfg.stack_height))
        return cuts

    def _drop(self, label: np.ndarray, centres: np.ndarray, lo: np.ndarray, hi: np.ndarray, ring: np.ndarray | None = None) -> np.ndarray:
        """Drop instances that are too small, that run into the workspace's top (the arm), or
        that run into its sides and go on past them by ``fixture_reach`` (``ring``: the points
        just outside the sides, off the table; ``fgs_core.geometry.workspace_edge``). An object
        standing at the edge, where the workspace ends with the table, stays."""
        out = label.copy()
        bm = self.cfg.boundary_margin
        at_side = (centres[:, 0] < lo[0] + bm) | (centres[:, 0] > hi[0] - bm) | (centres[:, 1] < lo[1] + bm) | (centres[:, 1] > hi[1] - bm)
        at_top = centres[:, 2] > hi[2] - bm
        cut: list[int] = []
        for k in np.unique(label[label >= 0]):
            sel = label == k
            if sel.sum() < self.cfg.min_object_voxels or int(np.count_nonzero(at_top & sel)) >= self.cfg.fixture_voxels:
                out[sel] = -1
            elif int(np.count_nonzero(at_side & sel)) >= self.cfg.fixture_voxels:
                cut.append(int(k))
        if cut:
            reach = reach_past_sides([centres[(label == k) & at_side] for k in cut], np.zeros((0, 3)) if ring is None else ring, lo, hi, self.cfg.voxel_size)
            for k, r in zip(cut, reach):
                if r >= self.cfg.fixture_reach:
                    out[label == k] = -1
        return out

    def _claim_base(self, P, F, band, point_inst, centres, vlabel, vmean) -> None:
        """Give the points of the table band (an object's lowest centimetre) to the instance
        beside them when their colour is nearer that instance's than the table's."""
        have = vlabel >= 0
        if not len(band) or not have.any():
            return
        from scipy.spatial import cKDTree

        tree = cKDTree(centres[have])
        d, k = tree.query(P[band], distance_upper_bound=1.5 * self.cfg.voxel_size)
        near = np.isfinite(d)
        if not near.any():
            return
        table_f = np.median(F[band[~near]], axis=0) if (~near).sum() > 50 else np.median(F[band], axis=0)
        vox = np.flatnonzero(have)[k[near]]
        pts = band[near]
        own = np.linalg.norm(F[pts] - vmean[vox], axis=1) < np.linalg.norm(F[pts] - table_f, axis=1)
        point_inst[pts[own]] = vlabel[vox[own]]
        self._claim_floors(P, band, point_inst, centres, vlabel)

    def _claim_floors(self, P, band, point_inst, centres, vlabel) -> None:
        """Give an open object its floor (a box's bottom, a bowl's): the band points at least a
        centimetre inside its xy hull with nothing of it above them, whatever their colour."""
        from scipy.spatial import ConvexHull, QhullError

        free = band[point_inst[band] < 0]
        cell = 2.0 * self.cfg.voxel_size
        for k in np.unique(vlabel[vlabel >= 0]):
            c = centres[vlabel == k]
            if len(c) < 20:
                continue
            try:
                eq = ConvexHull(c[:, :2]).equations
            except QhullError:
                continue
            lo, hi = c[:, :2].min(axis=0), c[:, :2].max(axis=0)
            cand = free[np.all((P[free, :2] >= lo) & (P[free, :2] <= hi), axis=1)]
            if not len(cand):
                continue
            cand = cand[(P[cand, :2] @ eq[:, :2].T + eq[:, 2]).max(axis=1) <= -0.01]
            if not len(cand):
                continue
            # nothing of the object above: not the table under an apple's bulge
            n = (np.floor((hi - lo) / cell).astype(np.int64) + 1).tolist()
            top = np.full(n, -np.inf)
            ij = np.minimum(np.floor((c[:, :2] - lo) / cell).astype(np.int64), np.array(n) - 1)
            np.maximum.at(top, (ij[:, 0], ij[:, 1]), c[:, 2])
            tij = np.minimum(np.floor((P[cand, :2] - lo) / cell).astype(np.int64), np.array(n) - 1)
            floor = cand[top[tij[:, 0], tij[:, 1]] < P[cand, 2] + 0.01]
            point_inst[floor] = k
            free = np.setdiff1d(free, floor, assume_unique=True)

    def _mask(self, pix: np.ndarray, unknown: np.ndarray) -> np.ndarray | None:
        """An instance's mask in one frame from its points' pixels, with the pixels of missing
        depth beside and inside it filled; None when too small."""
        from scipy import ndimage

        H, W = unknown.shape
        scale = (H * W) / _REFERENCE_PIXELS
        if len(pix) < max(1, int(round(self.cfg.min_mask_px * scale))):
            return None
        mask = np.zeros(H * W, dtype=bool)
        mask[pix] = True
        mask = mask.reshape(H, W)
        r = max(1, int(round(self.cfg.fill_px * np.sqrt(scale)))) if self.cfg.fill_px > 0 else 0
        if r:
            v, u = np.divmod(pix, W)
            y0, y1 = max(int(v.min()) - 2 * r, 0), min(int(v.max()) + 2 * r + 1, H)
            x0, x1 = max(int(u.min()) - 2 * r, 0), min(int(u.max()) + 2 * r + 1, W)
            sub = mask[y0:y1, x0:x1]
            filled = ndimage.binary_fill_holes(ndimage.binary_closing(sub, structure=np.ones((2 * r + 1, 2 * r + 1), bool)))
            mask[y0:y1, x0:x1] = sub | (filled & unknown[y0:y1, x0:x1])
        return mask
