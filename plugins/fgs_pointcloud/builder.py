"""``representation=pointcloud``: fuse RGB-D views into a segmented point cloud.

Steps of ``build(obs, features)``:

1. check the observation (``geometry.validate_observation``);
2. back-project every valid depth pixel (depth 0/NaN is missing, never zero), dropping
   flying pixels at depth edges; crop to the workspace;
3. split off the table: points within ``table_margin`` of the table plane (its height refined
   from the data around ``obs.table_height``, the margin widened to the measured depth noise)
   become the background;
4. give every foreground point label votes: from the feature maps (``features @
   text_embeddings.T`` through a softmax) when given, else from the frame's detections
   (label one-hot times confidence), down-weighted near mask edges; and the id of the 2D
   detection it fell in;
5. fuse into voxels of ``voxel_size``, drop isolated voxels, and find connected components
   on a sparse voxel adjacency;
6. split a component holding a second label seen away from mask edges in two views (an apple
   in a bowl) along the voxels' labels, merge same-label components that the same 2D
   detection covers (one object seen in pieces), remove unlabelled parts reaching the
   workspace border (the robot arm), drop tiny ones;
7. make ``SceneObject``s (id ``<label>_<k>``; an unnamed object's label is made unique,
   ``object_<k>``, and is its id (``fgs_core.app.detection.distinct_unnamed``); label scores with one vote per view, so a
   missed mask or a wrong label in one view is outvoted; support surfaces; the floor and base
   points that fell in the table band given back) and the ``PointCloudScene``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from fgs_core.app.detection import distinct_unnamed, is_unnamed
from fgs_core.config import component_options
from fgs_core.geometry.polygons import share_within_hull
from fgs_core.geometry.supports import estimate_supports
from fgs_core.types import Bounds, FeatureMap, Observation, SceneObject
from fgs_pointcloud.config import PointCloudConfig
from fgs_pointcloud.geometry import backproject, depth_edge_mask, validate_observation, voxel_ids
from fgs_pointcloud.scene import PointCloudScene

__all__ = ["PointCloudRepresentation"]

log = logging.getLogger(__name__)

UNKNOWN = "object"


def _safe_id(label: str) -> str:
    s = "".join(ch if ch.isalnum() else "_" for ch in label.strip().lower())
    return "_".join(p for p in s.split("_") if p) or UNKNOWN


def _open_floor(obj_pts: np.ndarray, table_pts: np.ndarray, free: np.ndarray, cell: float) -> np.ndarray:
    """Indices of table-band points that are the floor of an open object: inside the
    object's xy hull (shrunk by a cell) with nothing of the object above them (a bowl's
    bottom, a tray's bed), as opposed to table seen under a round object's bulge."""
    from fgs_pointcloud.geometry import convex_hull_2d, points_in_polygon, pull_towards_centroid

    cand = np.flatnonzero(free)
    if len(cand) == 0 or len(obj_pts) < 20:
        return cand[:0]
    # shrunk by 1 cm: mask bleed widens an object's footprint by a few millimetres
    hull = pull_towards_centroid(convex_hull_2d(obj_pts[:, :2]), max(cell, 0.01))
    lo, hi = hull.min(axis=0), hull.max(axis=0)
    tp = table_pts[cand]
    box = np.all((tp[:, :2] >= lo) & (tp[:, :2] <= hi), axis=1)
    cand, tp = cand[box], tp[box]
    if len(cand) == 0:
        return cand
    inside = points_in_polygon(tp[:, :2], hull)
    cand, tp = cand[inside], tp[inside]
    if len(cand) == 0:
        return cand
    ij = np.floor((obj_pts[:, :2] - lo) / cell).astype(np.int64)
    nx, ny = (np.floor((hi - lo) / cell).astype(np.int64) + 1).tolist()
    ok = np.all((ij >= 0) & (ij < [nx, ny]), axis=1)
    hm = np.full((nx, ny), -np.inf)
    np.maximum.at(hm, (ij[ok, 0], ij[ok, 1]), obj_pts[ok, 2])
    tij = np.clip(np.floor((tp[:, :2] - lo) / cell).astype(np.int64), 0, [nx - 1, ny - 1])
    above = hm[tij[:, 0], tij[:, 1]]
    return cand[above < tp[:, 2] + 0.01]


def _own_base(obj_pts, obj_cols, table_pts, table_cols, candidates, table_rgb, reach: float = 0.012) -> np.ndarray:
    """Indices of table-band points that are the bottom of an object: voted for its label,
    within ``reach`` (xy) of its points, and coloured more like the object than like the
    table (a mask bleeding onto the table is table-coloured)."""
    from scipy.spatial import cKDTree

    cand = np.flatnonzero(candidates)
    if len(cand) == 0 or len(obj_pts) == 0:
        return cand
    d, _ = cKDTree(obj_pts[:, :2]).query(table_pts[cand, :2], distance_upper_bound=reach)
    cand = cand[np.isfinite(d)]
    if len(cand) == 0:
        return cand
    c_obj = np.median(obj_cols, axis=0)
    c = table_cols[cand]
    return cand[np.linalg.norm(c - c_obj, axis=1) < np.linalg.norm(c - table_rgb, axis=1)]


def _voxel_pairs(coords: np.ndarray, radius: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All pairs (i < j by offset order) of occupied voxels within Chebyshev distance
    ``radius``: returns ``(i, j, distance)``. Sparse: sorted integer keys and binary search,
    so the cost follows the number of occupied voxels, not the size of the box they span."""
    c = np.asarray(coords, dtype=np.int64) + radius
    S = c.max(axis=0) + radius + 1 if len(c) else np.ones(3, np.int64)
    key = (c[:, 0] * S[1] + c[:, 1]) * S[2] + c[:, 2]
    order = np.argsort(key)
    sk = key[order]
    rows, cols, dist = [], [], []
    rng = range(-radius, radius + 1)
    for di in rng:
        for dj in rng:
            for dk in rng:
                if (di, dj, dk) <= (0, 0, 0):  # each unordered pair once
                    continue
                q = key + (di * S[1] + dj) * S[2] + dk
                pos = np.minimum(np.searchsorted(sk, q), len(sk) - 1)
                hit = sk[pos] == q
                i = np.flatnonzero(hit)
                rows.append(i)
                cols.append(order[pos[hit]])
                dist.append(np.full(len(i), max(abs(di), abs(dj), abs(dk)), dtype=np.int8))
    if not rows:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int8)
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(dist)


def _give_unclaimed_labels(records: list, vocabulary: list[str], min_score: float = 0.2) -> list:
    """Labels are exclusive unless the evidence says otherwise: when a detected label ended
    up on no object while two objects share another label, the weaker holder of the shared
    label whose scores give the unclaimed one at least ``min_score`` takes it (a mislabelled
    view that tied with the right one). ``records`` are (label, x, y, members, scores)."""
    records = list(records)
    claimed = {r[0] for r in records}
    for missing in [lab for lab in vocabulary if lab not in claimed]:
        best = None
        for i, (label, _, _, _, scores) in enumerate(records):
            holders = [j for j, r in enumerate(records) if r[0] == label]
            if len(holders) < 2 or scores.get(missing, 0.0) < min_score:
                continue
            top = max(holders, key=lambda j: records[j][4].get(label, 0.0))
            if i == top:
                continue  # the most convincing holder keeps its label
            if best is None or scores[missing] > records[best][4][missing]:
                best = i
        if best is not None:
            label, x, y, members, scores = records[best]
            records[best] = (missing, x, y, members, scores)
    return records


def _edge_weights(label_img: np.ndarray) -> np.ndarray:
    """(H,W) vote weights from a label image (-1 = none): 1 where the 5x5 neighbourhood has
    one label, 0.6 where only the 3x3 one has, 0.2 at label changes (mask edges)."""
    from scipy import ndimage

    L = np.asarray(label_img, dtype=np.int64)
    w = np.full(L.shape, 0.2, dtype=np.float32)
    for size, val in ((3, 0.6), (5, 1.0)):
        same = ndimage.minimum_filter(L, size=size, mode="nearest") == ndimage.maximum_filter(L, size=size, mode="nearest")
        w[same] = val
    return w


def _unique_rows(cols: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(np.stack(cols, 1), axis=0, return_counts=True)`` for non-negative integer
    columns, through one integer key (much faster than a row-wise unique)."""
    cols = [np.asarray(c, dtype=np.int64) for c in cols]
    if len(cols[0]) == 0:
        return np.zeros((0, len(cols)), np.int64), np.zeros(0, np.int64)
    sizes = [int(c.max()) + 1 for c in cols]
    key = np.zeros(len(cols[0]), dtype=np.int64)
    for c, n in zip(cols, sizes):
        key = key * n + c
    uk, counts = np.unique(key, return_counts=True)
    rows = np.empty((len(uk), len(cols)), dtype=np.int64)
    for j in range(len(cols) - 1, -1, -1):
        uk, rows[:, j] = np.divmod(uk, sizes[j])
    return rows, counts


def _view_label_scores(pseg: np.ndarray, pview: np.ndarray, votes: np.ndarray, min_points: int) -> dict[int, np.ndarray]:
    """Per segment, the label distribution with one vote per view: each view that sees the
    segment with at least ``min_points`` points gives its mean per-point votes, and the views
    are averaged (a view that missed or mislabelled the object is outvoted by the others)."""
    ok = pseg >= 0
    if not ok.any() or votes.shape[1] == 0:
        return {}
    nseg = int(pseg[ok].max()) + 1
    nview = int(pview.max()) + 1
    key = pseg[ok] * nview + pview[ok]
    n = np.bincount(key, minlength=nseg * nview).reshape(nseg, nview).astype(np.float64)
    sums = np.stack([np.bincount(key, weights=votes[ok, d], minlength=nseg * nview) for d in range(votes.shape[1])], 1)
    sums = sums.reshape(nseg, nview, -1)
    out: dict[int, np.ndarray] = {}
    for s in range(nseg):
        views = np.flatnonzero(n[s] >= min_points)
        if len(views):
            out[s] = (sums[s, views] / n[s, views, None]).mean(axis=0)
    return out


def _merge_within_footprint(records: list, centers: np.ndarray, share: float) -> list:
    """Pieces of one object that the segmentation left apart join: a record (label, x, y, voxel
    indices, scores) of the same named label as a larger one, lying within its footprint
    (``share`` of its voxels within 1 cm of the larger's x,y hull) and not above its top (a
    tray's bed that rose above the table margin apart from its rim, a box's inside apart from
    its walls). The rule of the detectors' ``merge_named_fragments``; two objects of one label
    side by side stay two, and unnamed clusters never join."""
    if share <= 0 or len(records) < 2:
        return records
    out = list(records)
    order = sorted(range(len(out)), key=lambda i: len(out[i][3]))
    gone: set[int] = set()
    for i in order:
        label, _, _, mine, _ = out[i]
        if label == UNKNOWN or is_unnamed(label):
            continue
        for j in sorted(range(len(out)), key=lambda k: -len(out[k][3])):
            if j == i or j in gone or out[j][0] != label or len(out[j][3]) <= len(mine):
                continue
            big = out[j][3]
            if centers[mine, 2].max() <= centers[big, 2].max() + 0.01 and share_within_hull(centers[mine, :2], centers[big, :2], 0.01) >= share:
                joined = np.concatenate([big, mine])
                c = centers[joined].mean(axis=0)
                out[j] = (label, float(c[0]), float(c[1]), joined, out[j][4])
                gone.add(i)
                break
    return [r for k, r in enumerate(out) if k not in gone]


@dataclass
class _Fused:
    """Every frame's points fused: positions (N,3), colours, label votes (N,V), detection ids,
    views, mask-interior flags; the vocabulary (label -> column, and in column order); the
    workspace's lower corner (the voxel grid's origin)."""

    P: np.ndarray
    C: np.ndarray
    VOT: np.ndarray
    INST: np.ndarray
    VIEW: np.ndarray
    INTERIOR: np.ndarray
    vocab: dict
    vocabulary: list
    lo: np.ndarray


@dataclass
class _Table:
    """The table's voxels: points, colours, whether no object took it as its base yet, its
    voted label (-1: none) and the median colour of the unlabelled ones."""

    points: np.ndarray
    colors: np.ndarray
    free: np.ndarray
    label: np.ndarray
    rgb: np.ndarray | None


class PointCloudRepresentation:
    """Builds a ``PointCloudScene`` from multi-view RGB-D (see the module docstring).

    Lengths are metres. ``voxel_size``: spacing of the fused points; ``table_margin``: the
    least height above the table plane that counts as an object (widened to 4 sigma of the
    measured table noise, up to ``max_table_margin``); ``edge_jump``: relative depth jump
    that marks a flying pixel (0 disables); ``min_object_voxels``: smaller clusters are
    dropped; ``split_min_fraction``: the share of the votes, or of the voxels, a second label needs to split a cluster;
    ``merge_min_share``: two same-label clusters merge when, in some view, at least this
    share of each one's points falls in the same 2D detection; ``feature_temperature``:
    softmax temperature turning feature similarities into votes; ``min_feature_score``: pixels whose best similarity is lower do not vote;
    ``keep_unlabelled``: keep clusters no detection saw, labelled ``"object_<k>"`` (unlabelled
    parts reaching the workspace's sides or top, such as the robot arm, always go);
    ``min_view_points``: a view takes part in a cluster's vote when it sees at least this many
    of its points; splitting a cluster by label needs the label in two views;
    ``text_encoder``: for ``scene.query``.
    """

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_pointcloud.config.PointCloudConfig``, declared there once."""
        opt = self.options = component_options(PointCloudConfig, options, "representation=pointcloud")
        # voxel_size > 0 and table_margin >= 0 are the options' domains (fgs_pointcloud.config)
        if opt.max_table_margin < opt.table_margin:
            raise ValueError(f"representation.table_margin={opt.table_margin} must be at most max_table_margin={opt.max_table_margin}")
        self.last_timings: dict[str, float] = {}

    # ------------------------------------------------------------------ per frame
    def _frame_votes(self, frame, fm: FeatureMap | None, pix: np.ndarray, vocab: dict[str, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Label votes of the pixels ``pix`` of one frame: ``(votes (N, Vf), columns (Vf,),
        interior (N,) bool)``; the columns are the labels' indices in ``vocab`` (which grows as
        labels appear). Votes near a change of the per-pixel label (mask edges, where masks
        bleed onto neighbours) are down-weighted; ``interior`` marks the pixels away from one."""
        H, W = np.asarray(frame.depth).shape
        if fm is not None:
            for lab in fm.vocabulary:
                vocab.setdefault(lab, len(vocab))
            Fa = np.asarray(fm.features)
            E = np.asarray(fm.text_embeddings, dtype=np.float32)
            Fp = Fa.reshape(-1, Fa.shape[-1])[pix].astype(np.float32, copy=False)  # the points' pixels only
            S = Fp @ E.T  # (n, Vf)
            best = S.max(axis=1) if S.shape[1] else np.zeros(len(pix), np.float32)
            norm = np.sqrt(np.einsum("ij,ij->i", Fp, Fp))
            ok = (norm > 1e-6) & (best >= self.options.min_feature_score * np.maximum(norm, 1e-12))
            # label image for the mask-edge weights; pixels without a point count as unlabelled
            lab_img = np.full(H * W, -1, dtype=np.int64)
            if S.shape[1]:
                lab_img[pix[ok]] = S[ok].argmax(axis=1)
            wb = _edge_weights(lab_img.reshape(H, W)).reshape(-1)[pix]
            z = (S - best[:, None]) / max(self.options.feature_temperature, 1e-6)
            P = np.exp(z)
            P /= P.sum(axis=1, keepdims=True)
            w = ok.astype(np.float32) * wb
            cols = np.array([vocab[lab] for lab in fm.vocabulary], dtype=np.int64)
            return (P * w[:, None]).astype(np.float32), cols, wb >= 0.6
        dets = tuple(frame.detections or ())
        for d in dets:
            vocab.setdefault(d.label, len(vocab))
        labs = sorted({d.label for d in dets}, key=lambda s: vocab[s])
        col_of = {lab: i for i, lab in enumerate(labs)}
        n = len(pix)
        V = np.zeros((n, len(labs)), dtype=np.float32)
        best = np.full(H * W, -np.inf, dtype=np.float32)
        lab_img = np.full(H * W, -1, dtype=np.int64)
        for d in dets:
            m = np.asarray(d.mask, dtype=bool).reshape(-1) & (float(d.confidence) > best)
            lab_img[m] = col_of[d.label]
            best[m] = float(d.confidence)
        wb = _edge_weights(lab_img.reshape(H, W)).reshape(-1)[pix]
        li = lab_img[pix]
        has = li >= 0
        V[np.flatnonzero(has), li[has]] = best[pix][has] * wb[has]
        return V, np.array([vocab[lab] for lab in labs], dtype=np.int64), wb >= 0.6

    @staticmethod
    def _frame_instances(frame, pix: np.ndarray, offset: int) -> np.ndarray:
        """(N,) global 2D-instance id of each pixel (most confident mask), -1 outside masks."""
        dets = tuple(frame.detections or ())
        H, W = np.asarray(frame.depth).shape
        inst = np.full(H * W, -1, dtype=np.int64)
        best = np.full(H * W, -np.inf, dtype=np.float32)
        for j, d in enumerate(dets):
            m = np.asarray(d.mask, dtype=bool).reshape(-1) & (float(d.confidence) > best)
            inst[m] = offset + j
            best[m] = float(d.confidence)
        return inst[pix]

    # ------------------------------------------------------------------ build
    def build(self, obs: Observation, features: Sequence[FeatureMap] | None = None) -> PointCloudScene:
        """Fuse ``obs`` (and the per-frame ``features``, in frame order) into a scene: the frames'
        points with their label votes and detection ids (``_fuse_frames``), the table plane
        (``_table_plane``), the table's voxels (``_background_voxels``), the objects segmented
        from the rest (``_objects``), then the scene (``_assemble``)."""
        t0 = time.perf_counter()
        validate_observation(obs, features)
        feats = tuple(features) if features is not None else (None,) * len(obs.frames)
        fused = self._fuse_frames(obs, feats)
        t_proj = time.perf_counter()
        th, margin = self._table_plane(fused.P, float(obs.table_height))
        P = fused.P
        is_bg = P[:, 2] < th + margin
        fg = np.flatnonzero(~is_bg)
        bg = np.flatnonzero(is_bg & (P[:, 2] > th - 3 * margin))
        table = self._background_voxels(fused, bg)
        t_seg = time.perf_counter()
        objects, obj_pts, obj_cols, t_seg = self._objects(fused, fg, table, th, obs.workspace, t_seg)
        return self._assemble(obs, fused, objects, obj_pts, obj_cols, table, th, margin, (t0, t_proj, t_seg))

    def _fuse_frames(self, obs: Observation, feats) -> "_Fused":
        """Every frame's points in the workspace (world frame) with their colours, label votes,
        detection ids, views and mask-interior flags, concatenated."""
        ws: Bounds = obs.workspace
        lo, hi = np.asarray(ws.lower, float), np.asarray(ws.upper, float)
        vocab: dict[str, int] = {}
        P_all, C_all, V_all, I_all, view_all, IN_all = [], [], [], [], [], []
        inst_offset = 0
        for fi, (frame, fm) in enumerate(zip(obs.frames, feats)):
            depth = np.asarray(frame.depth)
            keep = None
            if self.options.edge_jump > 0:
                keep = ~depth_edge_mask(depth, self.options.edge_jump)
            pts, pix = backproject(depth, frame.camera, keep)
            inside = np.all((pts >= lo) & (pts <= hi), axis=1)
            pts, pix = pts[inside], pix[inside]
            rgb = np.asarray(frame.rgb).reshape(-1, 3)[pix].astype(np.float32) / 255.0
            votes, cols, interior = self._frame_votes(frame, fm, pix, vocab)
            inst = self._frame_instances(frame, pix, inst_offset)
            inst_offset += len(frame.detections or ())
            P_all.append(pts)
            C_all.append(rgb)
            V_all.append((votes, cols))
            IN_all.append(interior)
            I_all.append(inst)
            view_all.append(np.full(len(pts), fi, dtype=np.int32))
        if self.options.hull_max_depth_share > 0:
            for pts, rgb, label, fi in self._hulls(obs):
                vocab.setdefault(label, len(vocab))
                P_all.append(pts)
                C_all.append(np.repeat(rgb[None].astype(np.float32), len(pts), axis=0))
                V_all.append((np.ones((len(pts), 1), np.float32), np.array([vocab[label]], dtype=np.int64)))
                IN_all.append(np.ones(len(pts), bool))
                I_all.append(np.full(len(pts), -1, np.int64))
                view_all.append(np.full(len(pts), fi, dtype=np.int32))
        P = np.concatenate(P_all) if P_all else np.zeros((0, 3))
        C = np.concatenate(C_all) if C_all else np.zeros((0, 3), np.float32)
        nV = len(vocab)
        VOT = np.zeros((len(P), nV), dtype=np.float32)
        start = 0
        for votes, cols in V_all:
            if len(cols):
                VOT[start : start + len(votes)][:, cols] = votes
            start += len(votes)
        INST = np.concatenate(I_all) if I_all else np.zeros(0, np.int64)
        VIEW = np.concatenate(view_all) if view_all else np.zeros(0, np.int32)
        INTERIOR = np.concatenate(IN_all) if IN_all else np.zeros(0, bool)
        vocabulary = sorted(vocab, key=lambda s: vocab[s])
        return _Fused(P, C, VOT, INST, VIEW, INTERIOR, vocab, vocabulary, lo)

    def _hulls(self, obs: Observation) -> list[tuple[np.ndarray, np.ndarray, str, int]]:
        """For each label with masks in two views or more that each have depth on fewer than
        ``hull_max_depth_share`` of their pixels (a clear bottle, a black bag; at least
        ``hull_min_pixels`` of them in all): the visual hull of those masks
        (``fgs_pointcloud.hull``) as (points, the masks' median colour, the label, the view
        with the largest of them), above the table in the workspace and not where another
        object was seen. A mask of the label with its depth whole (the cup, where one view
        called the bottle a cup too) does not carve: that view then carves by depth alone."""
        from fgs_pointcloud.hull import visual_hull

        masks: dict[str, list] = {}
        for fi, frame in enumerate(obs.frames):
            depth = np.asarray(frame.depth)
            has_depth = np.isfinite(depth) & (depth > 0)
            for d in tuple(frame.detections or ()):
                m = np.asarray(d.mask, dtype=bool)
                n = int(m.sum())
                if n == 0 or int((m & has_depth).sum()) >= self.options.hull_max_depth_share * n:
                    continue
                per = masks.setdefault(d.label, [None] * len(obs.frames))
                per[fi] = m if per[fi] is None else (per[fi] | m)
        out = []
        lo, hi = np.asarray(obs.workspace.lower, float), np.asarray(obs.workspace.upper, float)
        lo = np.array([lo[0], lo[1], max(lo[2], float(obs.table_height) + self.options.table_margin)])
        seen = None  # each frame's depth points above the table, back-projected once
        for label, per in masks.items():
            sizes = [0 if m is None else int(m.sum()) for m in per]
            if sum(1 for n in sizes if n) < 2 or sum(sizes) < self.options.hull_min_pixels:
                continue
            views = [(f.camera, np.asarray(f.depth, dtype=np.float64), m) for f, m in zip(obs.frames, per)]
            pts = visual_hull(views, lo, hi, self.options.voxel_size)
            if len(pts):
                seen = self._seen_above_table(obs) if seen is None else seen
                others = np.concatenate([p if m is None else p[~m.reshape(-1)[px]] for (p, px), m in zip(seen, per)])
            if len(pts) and len(others):
                # not where another object was seen: the hull is larger than the object and
                # would take a neighbour's voxels
                from scipy.spatial import cKDTree

                pts = pts[cKDTree(others).query(pts, distance_upper_bound=1.5 * self.options.voxel_size)[0] == np.inf]
            if len(pts) == 0:
                continue
            rgb = np.median(np.concatenate([np.asarray(f.rgb)[m] for f, m in zip(obs.frames, per) if m is not None]), axis=0) / 255.0
            out.append((pts, rgb, label, int(np.argmax(sizes))))
        return out

    def _seen_above_table(self, obs: Observation) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per frame, its depth points within the workspace and above the table margin, (N,3)
        world, with their flat pixel indices."""
        lo, hi = np.asarray(obs.workspace.lower, float), np.asarray(obs.workspace.upper, float)
        out = []
        for frame in obs.frames:
            pts, pix = backproject(np.asarray(frame.depth), frame.camera)
            keep = np.all((pts >= lo) & (pts <= hi), axis=1) & (pts[:, 2] > float(obs.table_height) + self.options.table_margin)
            out.append((pts[keep], pix[keep]))
        return out

    def _table_plane(self, P: np.ndarray, th: float) -> tuple[float, float]:
        """The table's height (refined from the points near the given one when
        ``refine_table``) and the margin above it below which points are the table (m)."""
        near = np.abs(P[:, 2] - th) < 0.02
        margin = self.options.table_margin
        if self.options.refine_table and near.sum() > 100:
            z = P[near, 2]
            # the table dominates the band: its height is the mode, its noise the MAD
            hist, edges = np.histogram(z, bins=80, range=(th - 0.02, th + 0.02))
            k = int(hist.argmax())
            mode = 0.5 * (edges[k] + edges[k + 1])
            zz = z[np.abs(z - mode) < 0.006]
            if len(zz) > 50:
                th = float(np.median(zz))
                sigma = 1.4826 * float(np.median(np.abs(zz - th)))
                margin = float(np.clip(4.0 * sigma, self.options.table_margin, self.options.max_table_margin))
        return th, margin

    def _background_voxels(self, fused: "_Fused", bg: np.ndarray) -> "_Table":
        """The table's points averaged per voxel like the objects', with their label votes."""
        P, C, VOT, nV = fused.P, fused.C, fused.VOT, len(fused.vocab)
        vs = self.options.voxel_size
        bpts = np.zeros((0, 3))
        bcol = np.zeros((0, 3))
        if len(bg):
            binv, bcoords, _ = voxel_ids(P[bg], vs, fused.lo)
            Mb = len(bcoords)
            bcnt = np.bincount(binv, minlength=Mb).astype(np.float64)
            bpts = np.stack([np.bincount(binv, weights=P[bg, d], minlength=Mb) for d in range(3)], 1) / bcnt[:, None]
            bcol = np.stack([np.bincount(binv, weights=C[bg, d], minlength=Mb) for d in range(3)], 1) / bcnt[:, None]
            bvotes = np.stack([np.bincount(binv, weights=VOT[bg, d], minlength=Mb) for d in range(nV)], 1) if nV else np.zeros((Mb, 0))
        else:
            bvotes = np.zeros((0, nV))
        bg_free = np.ones(len(bpts), dtype=bool)
        bg_label = np.where(bvotes.sum(axis=1) > 0, bvotes.argmax(axis=1), -1) if nV else np.full(len(bpts), -1)
        table_rgb = np.median(bcol[bg_label < 0], axis=0) if (bg_label < 0).any() else None
        return _Table(bpts, bcol, bg_free, bg_label, table_rgb)

    def _objects(self, fused: "_Fused", fg: np.ndarray, table: "_Table", th: float, ws: Bounds, t_seg: float):
        """Segment the points above the table into objects, label them by the views' votes and
        give each its base from the table band and its support surfaces. Returns the objects,
        their points and colours, and the time the segmentation ended."""
        P, C, VOT, INST, VIEW, INTERIOR = fused.P, fused.C, fused.VOT, fused.INST, fused.VIEW, fused.INTERIOR
        vocab, vocabulary, nV = fused.vocab, fused.vocabulary, len(fused.vocab)
        bpts, bcol, bg_free, bg_label, table_rgb = table.points, table.colors, table.free, table.label, table.rgb
        vs = self.options.voxel_size
        Pf = P[fg]
        objects: list[SceneObject] = []
        obj_pts: list[np.ndarray] = []
        obj_cols: list[np.ndarray] = []
        if len(fg):
            inv, coords, shape = voxel_ids(Pf, vs, fused.lo)
            M = len(coords)
            cnt = np.bincount(inv, minlength=M).astype(np.float64)
            vx = np.stack([np.bincount(inv, weights=Pf[:, d], minlength=M) for d in range(3)], 1) / cnt[:, None]
            vc = np.stack([np.bincount(inv, weights=C[fg, d], minlength=M) for d in range(3)], 1) / cnt[:, None]
            vvotes = np.zeros((M, nV), dtype=np.float64)
            for d in range(nV):
                vvotes[:, d] = np.bincount(inv, weights=VOT[fg, d], minlength=M)
            seg = self._segment(coords, shape, vvotes, inv, INST[fg], VIEW[fg], VOT[fg], INTERIOR[fg], vx, ws)
            t_seg = time.perf_counter()
            # -- objects
            records = []
            view_scores = _view_label_scores(seg[inv], VIEW[fg], VOT[fg], self.options.min_view_points)
            for s in (s for s in np.unique(seg) if s >= 0):
                members = np.flatnonzero(seg == s)
                tv = view_scores.get(int(s))
                if tv is None:  # seen by no view well enough: fall back to the summed votes
                    tv = vvotes[members].sum(axis=0)
                    voted = float(tv.sum()) / max(float(cnt[members].sum()), 1.0)
                else:
                    voted = float(tv.sum())  # the views' mean share of the points that carry a label
                total = float(tv.sum())
                if total > 0 and voted < self.options.min_label_share:
                    total = 0.0  # mostly outside every mask: a fringe of flying pixels, not the labelled object
                if total > 0:
                    order = np.argsort(-tv)
                    label = vocabulary[int(order[0])]
                    scores = {vocabulary[int(i)]: float(tv[i] / total) for i in order if tv[i] / total > 0.01}
                else:
                    if not self.options.keep_unlabelled:
                        continue
                    label, scores = UNKNOWN, {}
                c = vx[members].mean(axis=0)
                records.append((label, float(c[0]), float(c[1]), members, scores))
            records = _give_unclaimed_labels(records, vocabulary)
            records = _merge_within_footprint(records, vx, self.options.footprint_share)
            records.sort(key=lambda r: (r[0], r[1], r[2]))
            # unnamed objects get distinct labels (two pieces of one detection, clusters no detection saw)
            labels = distinct_unnamed([r[0] for r in records], [len(r[3]) for r in records], bare=UNKNOWN)
            records = [(new, x, y, m, sc if new == old else {new: max(sc.values(), default=1.0)})
                       for new, (old, x, y, m, sc) in zip(labels, records)]
            counts: dict[str, int] = {}
            offset = 0
            for label, _, _, members, scores in records:
                k = counts.get(label, 0)
                counts[label] = k + 1
                pts, cols = vx[members], vc[members]
                floor = _open_floor(pts, bpts, bg_free, cell=2 * vs)
                if label in vocab and table_rgb is not None:  # its own base, cut with the table
                    floor = np.union1d(floor, _own_base(pts, cols, bpts, bcol, bg_free & (bg_label == vocab[label]), table_rgb))
                if len(floor):  # a container's floor, a tray's bed, an object's base, within the table band
                    bg_free[floor] = False
                    pts = np.concatenate([pts, bpts[floor]])
                    cols = np.concatenate([cols, bcol[floor]])
                supports, evidence = (), "unknown"
                if self.options.estimate_supports:
                    est = estimate_supports(pts, th, container_min_wall=self.options.container_min_wall)
                    supports, evidence = est.supports, est.evidence
                idx = np.arange(offset, offset + len(pts), dtype=np.int64)
                offset += len(pts)
                objects.append(
                    SceneObject(
                        id=label if is_unnamed(label) else f"{_safe_id(label)}_{k}",  # unnamed labels are unique
                        label=label,
                        points=pts,
                        colors=cols.astype(np.float32),
                        indices=idx,
                        label_scores=scores,
                        supports=supports,
                        support_evidence=evidence,
                    )
                )
                obj_pts.append(pts)
                obj_cols.append(cols)
        return objects, obj_pts, obj_cols, t_seg

    def _assemble(self, obs, fused, objects, obj_pts, obj_cols, table, th, margin, times) -> PointCloudScene:
        """The scene: the objects, the table's voxels no object took as its base, the timings."""
        t0, t_proj, t_seg = times
        n_obj = sum(len(p) for p in obj_pts)
        background = None
        bpts, bcol = table.points[table.free], table.colors[table.free]
        if len(bpts):
            background = SceneObject(
                id="background",
                label="table",
                points=bpts,
                colors=bcol.astype(np.float32),
                indices=np.arange(n_obj, n_obj + len(bpts), dtype=np.int64),
                label_scores={"table": 1.0},
                supports=(),
            )
        points = np.concatenate(obj_pts + [bpts]) if obj_pts else bpts
        colors = np.concatenate(obj_cols + [bcol]) if obj_cols else bcol
        point_object = np.concatenate(
            [np.full(len(p), i, dtype=np.int32) for i, p in enumerate(obj_pts)] + [np.full(len(bpts), -1, dtype=np.int32)]
        )
        for o in objects:  # objects hold read-only views of their own arrays
            o.points.setflags(write=False)
            o.colors.setflags(write=False)
        table_color = np.median(bcol, axis=0) if len(bcol) else None
        t1 = time.perf_counter()
        self.last_timings = {
            "backproject_s": t_proj - t0,
            "segment_s": t_seg - t_proj,
            "total_s": t1 - t0,
        }
        return PointCloudScene(
            objects,
            background,
            obs.workspace,
            th,
            points,
            colors,
            point_object,
            voxel_size=self.options.voxel_size,
            text_encoder=self.options.text_encoder,
            table_color=table_color,
            metadata={
                **dict(obs.metadata or {}),
                "vocabulary": fused.vocabulary,
                "table_margin": margin,
                "num_input_points": int(len(fused.P)),
                "timings_s": dict(self.last_timings),
            },
        )

    # ------------------------------------------------------------------ segmentation
    def _segment(
        self,
        coords: np.ndarray,
        shape: np.ndarray,
        votes: np.ndarray,
        inv: np.ndarray,
        point_inst: np.ndarray,
        point_view: np.ndarray,
        point_votes: np.ndarray,
        point_interior: np.ndarray,
        centers: np.ndarray,
        workspace: Bounds,
    ) -> np.ndarray:
        """Segment id (>= 0) per voxel, -1 for dropped voxels."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        M = len(coords)
        a, b, cheb = _voxel_pairs(coords, radius=2)
        # isolated voxels (noise) go: fewer than min_neighbors of their 26 neighbours occupied
        near = cheb == 1
        nb = np.bincount(a[near], minlength=M) + np.bincount(b[near], minlength=M)
        keep = nb >= self.options.min_neighbors
        # connected components of the rest, bridging one-voxel gaps (Chebyshev distance <= 2)
        both = keep[a] & keep[b]
        g = coo_matrix((np.ones(int(both.sum())), (a[both], b[both])), shape=(M, M))
        ncomp, comp = connected_components(g, directed=False)
        comp = comp.astype(np.int64)
        comp[~keep] = -1
        _, comp = np.unique(comp, return_inverse=True)  # renumber densely, -1 first
        comp = comp.reshape(-1) - (1 if (~keep).any() else 0)
        ncomp = int(comp.max()) + 1 if len(comp) else 0

        # voxels at the workspace's sides or top: what touches them continues outside (the arm)
        tol = 1.5 * self.options.voxel_size
        lo, hi = np.asarray(workspace.lower, float), np.asarray(workspace.upper, float)
        at_border = (
            np.any(centers[:, :2] < lo[:2] + tol, axis=1) | np.any(centers[:, :2] > hi[:2] - tol, axis=1) | (centers[:, 2] > hi[2] - tol)
        )

        vlabel = np.where(votes.sum(axis=1) > 0, votes.argmax(axis=1), -1) if votes.shape[1] else np.full(M, -1)
        presence = self._label_presence(comp[inv], point_view, point_votes, point_interior)
        seg = np.full(M, -1, dtype=np.int64)
        nseg = 0
        for k in range(ncomp):
            members = np.flatnonzero(comp == k)
            if len(members) == 0:
                continue
            members = self._drop_unlabelled_outside(members, coords, vlabel, at_border)
            if len(members) == 0:
                continue
            tv = votes[members].sum(axis=0)
            total = tv.sum()
            sig = []
            if total > 0:
                nviews, present = presence.get(k, (0, {}))
                need_views = min(2, max(nviews, 1))  # a label one view alone claims is a mislabel, not an object
                # a label's share: of the votes, or of the voxels it wins, whichever is larger (a
                # thin object, a marker beside an apple, is mostly mask edge, whose votes count less)
                won = np.bincount(vlabel[members][vlabel[members] >= 0], minlength=len(tv))
                for lab in np.argsort(-tv):
                    if (
                        max(tv[lab] / total, won[lab] / len(members)) >= self.options.split_min_fraction
                        and won[lab] >= self.options.min_object_voxels
                        and present.get(int(lab), 0) >= need_views
                    ):
                        sig.append(int(lab))
            if len(sig) < 2:
                seg[members] = nseg
                nseg += 1
                continue
            nseg = self._split(members, coords, vlabel, sig, seg, nseg)

        # merge same-label segments that lie mostly inside one 2D detection (an object seen in pieces)
        if nseg > 1:
            seg = self._merge_by_detections(seg, nseg, votes, inv, point_inst, point_view)

        # drop tiny segments
        ids, sizes = np.unique(seg[seg >= 0], return_counts=True)
        small = set(ids[sizes < self.options.min_object_voxels].tolist())
        if small:
            seg = np.where(np.isin(seg, list(small)), -1, seg)
        return seg

    def _label_presence(self, pcomp, pview, pvotes, pinterior) -> dict[int, tuple[int, dict[int, int]]]:
        """Per component: (number of views that see it with ``min_view_points`` points,
        {label: number of views in which at least ``min_view_points`` of the component's
        points away from mask edges carry that label})."""
        ok = pcomp >= 0
        if not ok.any() or pvotes.shape[1] == 0:
            return {}
        plab = np.where(pvotes.sum(axis=1) > 0, pvotes.argmax(axis=1), -1)
        out: dict[int, tuple[int, dict[int, int]]] = {}
        cv, n_cv = _unique_rows([pcomp[ok], pview[ok]])
        for (c, _v), n in zip(cv, n_cv):
            if n >= self.options.min_view_points:
                views, present = out.get(int(c), (0, {}))
                out[int(c)] = (views + 1, present)
        sel = ok & (plab >= 0) & pinterior
        trip, n_t = _unique_rows([pcomp[sel], pview[sel], plab[sel]])
        for (c, _v, lab), n in zip(trip, n_t):
            if n >= self.options.min_view_points:
                views, present = out.get(int(c), (0, {}))
                present[int(lab)] = present.get(int(lab), 0) + 1
                out[int(c)] = (views, present)
        return out

    def _drop_unlabelled_outside(self, members, coords, vlabel, at_border) -> np.ndarray:
        """Remove from a component the unlabelled parts (no detection voted for them, farther
        than 3 cm from labelled voxels) that reach the workspace's sides or top: the robot arm
        or clutter outside, not an object on the table. Fully unlabelled components that
        reach the border go entirely."""
        from scipy.spatial import cKDTree

        unl = vlabel[members] < 0
        if not unl.any():
            return members
        if unl.all():
            return members[:0] if at_border[members].any() else members
        far_r = 0.03 / self.options.voxel_size
        xyz = coords[members].astype(np.float64)
        d, _ = cKDTree(xyz[~unl]).query(xyz[unl], distance_upper_bound=far_r)
        far = np.flatnonzero(unl)[~np.isfinite(d) | (d > far_r)]
        if len(far) == 0 or not at_border[members[far]].any():
            return members
        # the connected pieces of the far unlabelled voxels, and which of them reach the border
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        pairs = cKDTree(xyz[far]).query_pairs(r=1.75, output_type="ndarray")
        g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(far), len(far)))
        n, cc = connected_components(g, directed=False)
        border_piece = np.zeros(n, dtype=bool)
        np.logical_or.at(border_piece, cc, at_border[members[far]])
        drop = np.zeros(len(members), dtype=bool)
        drop[far[border_piece[cc]]] = True
        return members[~drop]

    def _merge_by_detections(self, seg, nseg, votes, inv, point_inst, point_view) -> np.ndarray:
        """Union segments of the same label when, in some view, one detection mask holds at
        least ``merge_min_share`` of each one's points there (``fgs_core.geometry.coverage``)."""
        from fgs_core.geometry.coverage import DetectionCoverage, union_within_detections

        pseg = seg[inv]
        valid = pseg >= 0
        if not (valid & (point_inst >= 0)).any():
            return seg
        nviews = int(point_view.max()) + 1 if len(point_view) else 1
        coverage = DetectionCoverage.from_points(pseg[valid], point_view[valid], point_inst[valid], nseg, nviews, int(point_inst.max()) + 1)
        seg_label = np.full(nseg, -1)
        for s in range(nseg):
            m = seg == s
            tv = votes[m].sum(axis=0) if m.any() and votes.shape[1] else np.zeros(1)
            seg_label[s] = int(tv.argmax()) if tv.sum() > 0 else -1
        roots = union_within_detections(coverage, seg_label, self.options.merge_min_share, min_count=5)
        return np.where(seg >= 0, roots[np.maximum(seg, 0)], -1)

    def _split(self, members, coords, vlabel, sig, seg, nseg) -> int:
        """Split one component along its voxels' labels; returns the next free segment id."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
        from scipy.spatial import cKDTree

        lab = vlabel[members].copy()
        labelled = np.isin(lab, sig)
        xyz = coords[members].astype(np.float64)
        if (~labelled).any():
            tree = cKDTree(xyz[labelled])
            _, nn = tree.query(xyz[~labelled])
            lab[~labelled] = lab[labelled][nn]
        pieces: list[np.ndarray] = []
        piece_label: list[int] = []
        for L in sig:
            sel = np.flatnonzero(lab == L)
            if len(sel) == 0:
                continue
            tree = cKDTree(xyz[sel])
            pairs = tree.query_pairs(r=1.75, output_type="ndarray")
            g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(sel), len(sel))) if len(pairs) else coo_matrix((len(sel), len(sel)))
            n, cc = connected_components(g, directed=False)
            for j in range(n):
                pieces.append(sel[cc == j])
                piece_label.append(L)
        big = [i for i, p in enumerate(pieces) if len(p) >= self.options.min_object_voxels]
        if not big:
            seg[members] = nseg
            return nseg + 1
        # small pieces join the nearest big piece of their own label (islands of a container's
        # floor poking above the table margin belong to the container, not to what lies in it),
        # or the nearest big piece when their label has none
        local = np.full(len(members), -1, dtype=np.int64)
        for j, i in enumerate(big):
            local[pieces[i]] = j
        big_label = np.array([piece_label[i] for i in big])
        for L in set(piece_label) | {-1}:
            rest = np.flatnonzero((local < 0) & (lab == L)) if L >= 0 else np.flatnonzero(local < 0)
            if len(rest) == 0:
                continue
            cand = np.flatnonzero(big_label == L) if L >= 0 else np.arange(len(big))
            if len(cand) == 0:
                continue
            idx = np.concatenate([pieces[big[j]] for j in cand])
            owner = np.concatenate([np.full(len(pieces[big[j]]), j) for j in cand])
            _, nn = cKDTree(xyz[idx]).query(xyz[rest])
            local[rest] = owner[nn]
        seg[members] = nseg + local
        return nseg + len(big)
