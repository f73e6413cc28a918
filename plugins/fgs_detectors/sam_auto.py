"""``detector=sam_auto``: SAM's automatic masks in every frame, lifted to 3D and merged across
views into class-agnostic instances (see ``fgs_detectors.config.SamAutoConfig`` for every step
and option).

1. **Masks per frame** (``frame_masks``): SAM is prompted with a grid of single points; each
   point gives three masks (whole, part, sub-part), kept when SAM's predicted IoU and the
   mask's stability are high enough, duplicates suppressed by box IoU. transformers'
   "mask-generation" pipeline does the same but needs torchvision for its last step (which
   ``forecast-gs[vision]`` does not install), so the grid is run here with ``SamModel`` and
   ``SamProcessor`` directly: the image is embedded once, the point prompts are decoded in
   batches.
2. **Lifted and filtered** (``segment_masks``): each mask's pixels are back-projected with the
   frame's depth and camera and measured against the table plane (fitted as
   ``detector=geometric`` fits it). Pixels outside the workspace are cut from the mask; masks
   that are tiny, cover much of the image, or are mostly table or background are dropped. An
   instance's points are its masks' pixels with depth in the workspace (its floor, a tray's
   bed, included).
3. **Objects, not parts**, in each frame (``objects_not_parts``): of two nested masks the inner
   one is a separate object when the depth steps along its border with the rest of the outer
   one (it stands in or on it) and is cut out of it; otherwise it is a part, and dropped.
4. **Across views** (``merge_views``): masks of different frames whose object points overlap
   in 3D, or whose centroids are close, are one instance (never two masks of one frame).
   Instances that run into the workspace's sides or top (the arm, a wall) are dropped.

The instances are named as ``detector=geometric``'s are (``label_instances``: the labeller's
best label, else ``object_<k>``, k in order of x, then y). torch and transformers are imported
on first use only; the model is loaded once per process from a local directory saved by
transformers (``save_pretrained``, with its processor).
"""

from __future__ import annotations

import time
from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ConfigError, DetectionError
from fgs_core.geometry.points import backproject, depth_edge_mask
from fgs_core.geometry.workspace_edge import beyond_sides, reach_past_sides
from fgs_core.models import resolve_model_dir
from fgs_core.types import ObjectInstance, Observation
from fgs_core.validation import validate_observation

from .config import SamAutoConfig
from .geometric import GeometricDetector, Segmentation, label_instances
from .prompted import box_nms, group_across_views, load_model_pair

__all__ = ["SamAutoDetector", "objects_not_parts", "separate_from", "merge_views", "point_grid"]

_REFERENCE_PIXELS = 320 * 240  # pixel counts of the options are for this image size


def point_grid(n: int, height: int, width: int) -> np.ndarray:
    """(n*n, 2) pixel coordinates (x, y) of an n x n grid of points at the centres of equal
    cells over an image, row by row."""
    g = (np.arange(n) + 0.5) / n
    xs, ys = np.meshgrid(g * width, g * height)
    return np.stack([xs.ravel(), ys.ravel()], axis=1)


def separate_from(inner: np.ndarray, rest: np.ndarray, depth: np.ndarray, jump: float, share: float, focal: float | None = None,
                  reach: int = 3) -> bool:
    """Whether the mask ``inner`` is an object of its own rather than a part of ``inner | rest``:
    it touches ``rest`` (8-neighbours) nowhere, or the depth steps by more than ``jump`` metres
    between the pixels of ``rest`` within ``reach`` pixels of ``inner`` and the nearest pixels
    of ``inner`` with depth (within twice that: depth is often missing right at an edge), for
    at least ``share`` of those pixels. With ``focal`` (pixels) a surface may also slope by up
    to 45 degrees between the two pixels (the step is measured beyond their lateral distance),
    so a steep face seen at a grazing angle stays one surface. A border without any depth is
    read as a part."""
    from scipy import ndimage

    inner = np.asarray(inner, dtype=bool)
    rest = np.asarray(rest, dtype=bool) & ~inner
    if not inner.any():
        return False
    # work in the box around the inner mask only
    rows = np.flatnonzero(inner.any(axis=1))
    cols = np.flatnonzero(inner.any(axis=0))
    m = 3 * reach
    y0, y1 = max(rows[0] - m, 0), rows[-1] + m + 1
    x0, x1 = max(cols[0] - m, 0), cols[-1] + m + 1
    inner, rest = inner[y0:y1, x0:x1], rest[y0:y1, x0:x1]
    grown = ndimage.binary_dilation(inner, structure=np.ones((3, 3), bool))
    if not (grown & rest).any():
        return True
    d = np.asarray(depth, dtype=np.float64)[y0:y1, x0:x1]
    ok = np.isfinite(d) & (d > 0)
    near_inner = ndimage.distance_transform_edt(~inner) <= reach
    ring = rest & ok & near_inner
    valid_inner = inner & ok
    if not ring.any() or not valid_inner.any():
        return False
    dist, (iy, ix) = ndimage.distance_transform_edt(~valid_inner, return_indices=True)
    pairs = ring & (dist <= 2 * reach)
    n = int(np.count_nonzero(pairs))
    if n == 0:
        return False
    dr, di = d[pairs], d[iy[pairs], ix[pairs]]
    allow = jump + (dist[pairs] * np.minimum(dr, di) / focal if focal else 0.0)
    steps = int(np.count_nonzero(np.abs(dr - di) > allow))
    return steps >= share * n


def objects_not_parts(
    masks: Sequence[np.ndarray], depth: np.ndarray, nest_share: float, jump: float, share: float, min_px: int,
    state: np.ndarray | None = None, min_object_share: float = 0.0, focal: float | None = None,
) -> list[tuple[int, np.ndarray]]:
    """The objects among one frame's candidate ``masks`` (H,W bool): ``[(index, mask), ...]``.

    The rule, larger masks first: a mask B lies in a larger mask A when at least
    ``nest_share`` of B's pixels are in A. If B is ``separate_from`` the rest of A (a depth
    step along most of their border, or no border: an apple in a bowl, a can on a tin, a mask
    of two objects), or the rest of A is background (with ``state``, the per-pixel 1 object,
    0 table, -2 outside the workspace, -1 unknown: under ``min_object_share`` of its pixels
    with depth are object pixels; a patch of table around an object), B is kept and cut out of
    A; otherwise B is a part of A (a label, a handle's highlight, a near-duplicate of A) and
    dropped. A mask left with fewer than
    ``min_px`` pixels by the cuts is dropped (it held the objects cut out of it and little
    else). Pixels two kept masks share go to neither, so the masks of one frame are disjoint.
    """
    n = len(masks)
    masks = [np.asarray(m, dtype=bool) for m in masks]
    area = np.array([int(np.count_nonzero(m)) for m in masks])
    box = np.array([_box(m) if area[i] else (0, 0, 0, 0) for i, m in enumerate(masks)], dtype=np.int64).reshape(-1, 4)
    order = sorted(range(n), key=lambda i: (-area[i], i))
    out = {i: masks[i].copy() for i in range(n)}
    dropped: set[int] = set()
    for pos, b in enumerate(order):
        if area[b] == 0:
            dropped.add(b)
            continue
        x0, y0, x1, y1 = box[b]
        for a in order[:pos]:
            if area[a] <= area[b]:
                continue
            # the boxes' overlap bounds the masks' (cheap rejection of most pairs)
            w = min(x1, box[a, 2]) - max(x0, box[a, 0])
            h = min(y1, box[a, 3]) - max(y0, box[a, 1])
            if w <= 0 or h <= 0 or w * h < nest_share * area[b]:
                continue
            inter = int(np.count_nonzero(masks[a][y0:y1, x0:x1] & masks[b][y0:y1, x0:x1]))
            if inter < nest_share * area[b]:
                continue
            rest = masks[a] & ~masks[b]
            background = False
            if state is not None:
                known = int(np.count_nonzero(rest & ((state >= 0) | (state == -2))))
                background = known > 0 and int(np.count_nonzero(rest & (state == 1))) < min_object_share * known
            if background or separate_from(masks[b], rest, depth, jump, share, focal):
                out[a] &= ~masks[b]
            else:
                dropped.add(b)
                break
    kept = [i for i in order if i not in dropped and int(np.count_nonzero(out[i])) >= min_px]
    if len(kept) > 1:
        count = np.sum([out[i] for i in kept], axis=0)
        shared = count > 1
        for i in kept:
            out[i] &= ~shared
        kept = [i for i in kept if int(np.count_nonzero(out[i])) >= min_px]
    return [(i, out[i]) for i in sorted(kept)]


def merge_views(points: Sequence[np.ndarray], frame_of: Sequence[int], n_frames: int, radius: float, share: float,
                distance: float) -> list[list[int]]:
    """Instance ids of masks seen in several frames from their points (world frame, metres,
    z up; items ordered by frame): two masks of different frames join when at least ``share``
    of the smaller one's points lie over the other's footprint (within ``radius`` in x, y of
    one of its points) and within its heights (its lowest to highest point, widened by
    ``radius``: two views of one object see different sides of it, but over one footprint;
    a can stacked on a tin stands over the tin's footprint, above its heights), or when their
    centroids are within ``distance``; best pairs first (the most mutual overlap: the lesser
    of the two shares, so a sponge's two views join before the sponge and the tray it lies
    in), never two masks of one frame in one instance. Returns ``ids[frame][k]`` numbered by first appearance."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    sub = [np.asarray(p, float).reshape(-1, 3) for p in points]
    sub = [p if len(p) <= 2000 else p[rng.choice(len(p), 2000, replace=False)] for p in sub]
    trees = [cKDTree(p[:, :2]) if len(p) else None for p in sub]
    zr = [(p[:, 2].min(), p[:, 2].max()) if len(p) else None for p in sub]
    cents = [p.mean(axis=0) if len(p) else None for p in sub]

    def over(a: int, b: int) -> float:  # share of a's points over b's footprint, within b's heights
        near = np.isfinite(trees[b].query(sub[a][:, :2], distance_upper_bound=radius)[0])
        z = sub[a][:, 2]
        return float(np.mean(near & (z >= zr[b][0] - radius) & (z <= zr[b][1] + radius)))

    pairs = []
    for a in range(len(sub)):
        for b in range(a + 1, len(sub)):
            if frame_of[a] == frame_of[b] or trees[a] is None or trees[b] is None:
                continue
            ab, ba = over(a, b), over(b, a)
            small = ab if len(sub[a]) <= len(sub[b]) else ba
            dist = float(np.linalg.norm(cents[a] - cents[b]))
            if small >= share or dist <= distance:
                # mutual overlap first: one object's two views before an object and what it lies in
                pairs.append(((-min(ab, ba), -small, dist), a, b))
    counts = np.bincount(np.asarray(frame_of, dtype=np.int64), minlength=n_frames).tolist() if len(frame_of) else [0] * n_frames
    return group_across_views(list(frame_of), pairs, counts)


class SamAutoDetector:
    """Implements ``fgs_core.interfaces.Detector``. ``options`` are the fields of
    ``fgs_detectors.config.SamAutoConfig`` (declared there only; ``self.cfg`` holds them);
    ``labeller`` (any ``fgs_core.interfaces.Labeller``, or None) names the instances."""

    component = "detector=sam_auto"

    def __init__(self, labeller: Any = None, **options: Any) -> None:
        cfg = self.cfg = component_options(SamAutoConfig, options, self.component)
        for name in ("points_per_side", "points_per_batch"):
            if int(getattr(cfg, name)) < 1:
                raise ConfigError(f"detector.{name} must be >= 1, got {getattr(cfg, name)}")
        for name in ("max_mask_share", "min_object_share", "nest_share", "separate_share", "overlap_share"):
            if not 0.0 <= float(getattr(cfg, name)) <= 1.0:
                raise ConfigError(f"detector.{name} must be in [0, 1], got {getattr(cfg, name)}")
        for name in ("overlap_radius", "separate_jump"):
            if not float(getattr(cfg, name)) > 0:
                raise ConfigError(f"detector.{name} must be > 0 (metres), got {getattr(cfg, name)}")
        if not 0.0 <= float(cfg.unnamed_confidence) <= 1.0:
            raise ConfigError(f"detector.unnamed_confidence must be in [0, 1], got {cfg.unnamed_confidence}")
        self.model_path = resolve_model_dir(cfg.model_path, self.component, "detector.model_path", cfg.local_files_only)
        self.labeller = labeller
        # the table plane as detector=geometric finds it (one finder for both)
        self._plane = GeometricDetector(table_margin=cfg.table_margin, max_table_margin=cfg.max_table_margin, seed=cfg.seed)
        self.last_segmentation: Segmentation | None = None
        self.last_counts = {"filtered": 0, "objects": 0}

    # ------------------------------------------------------------------ SAM
    def _sam(self):
        return load_model_pair("SamModel", self.model_path, self.cfg.device, self.cfg.local_files_only, self.component)

    def frame_masks(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """SAM's automatic masks of an (H,W,3) uint8 image: ((N,H,W) bool, (N,) scores in [0, 1],
        SAM's predicted IoU), best first."""
        import torch

        cfg = self.cfg
        rgb = np.ascontiguousarray(np.asarray(rgb, dtype=np.uint8))
        H, W = rgb.shape[:2]
        model, proc = self._sam()
        ip = getattr(proc, "image_processor", proc)
        inp = proc(images=[rgb], return_tensors="pt")
        rh, rw = [int(v) for v in inp["reshaped_input_sizes"][0]]
        grid = point_grid(cfg.points_per_side, H, W) * np.array([rw / W, rh / H])  # the model's input frame
        masks, scores = [], []
        with torch.inference_mode():
            emb = model.get_image_embeddings(inp["pixel_values"].to(cfg.device))
            for b in range(0, len(grid), cfg.points_per_batch):
                pts = torch.as_tensor(grid[b : b + cfg.points_per_batch], dtype=torch.float32)
                out = model(
                    image_embeddings=emb,
                    input_points=pts[None, :, None, :].to(cfg.device),
                    input_labels=torch.ones((1, len(pts), 1), dtype=torch.long, device=cfg.device),
                    multimask_output=True,
                )
                iou = out.iou_scores[0].flatten().float().cpu()  # (P*3,)
                low = out.pred_masks[0].flatten(0, 1).float().cpu()  # (P*3, h, w) logits
                # stability on SAM's low-resolution logits (cheap), then only the survivors upsampled
                hi = (low > cfg.mask_threshold + cfg.stability_offset).flatten(1).sum(1).float()
                lo = (low > cfg.mask_threshold - cfg.stability_offset).flatten(1).sum(1).float()
                keep = (iou > cfg.pred_iou_thresh) & (lo > 0) & (hi / lo.clamp(min=1.0) > cfg.stability_score_thresh)
                if not keep.any():
                    continue
                logits = ip.post_process_masks([low[keep][:, None]], inp["original_sizes"], inp["reshaped_input_sizes"], binarize=False)[0][:, 0]
                masks.append((logits > cfg.mask_threshold).numpy())
                scores.append(iou[keep].numpy())
        if not masks:
            return np.zeros((0, H, W), dtype=bool), np.zeros(0)
        masks_a = np.concatenate(masks)
        scores_a = np.clip(np.concatenate(scores).astype(np.float64), 0.0, 1.0)
        nonempty = masks_a.reshape(len(masks_a), -1).any(axis=1)
        masks_a, scores_a = masks_a[nonempty], scores_a[nonempty]
        boxes = np.array([_box(m) for m in masks_a], dtype=np.float64).reshape(-1, 4)
        keep = box_nms(boxes, scores_a, cfg.box_nms_iou)
        return masks_a[keep], scores_a[keep]

    # ------------------------------------------------------------------ detector contract
    def detect(self, obs: Observation, vocabulary: Sequence[str]) -> Observation:
        """Every frame's detections: one per instance visible in it (see the module doc)."""
        validate_observation(obs)
        t0 = time.perf_counter()
        per_frame = [self.frame_masks(f.rgb)[0] for f in obs.frames]
        t_sam = time.perf_counter() - t0
        seg = self.segment_masks(obs, per_frame)
        seg.timings_s["sam_s"] = t_sam
        seg.timings_s["total_s"] = time.perf_counter() - t0
        self.last_segmentation = seg
        if not seg.instances:
            n = sum(len(m) for m in per_frame)
            c = self.last_counts
            why = (
                f"SAM gave no mask above pred_iou_thresh={self.cfg.pred_iou_thresh} and stability_score_thresh="
                f"{self.cfg.stability_score_thresh}; lower those, or check detector.model_path"
                if n == 0
                else f"of SAM's {n} masks {c['filtered']} passed the size, image-share and above-the-table filters and "
                f"{c['objects']} the objects-not-parts rule, and no instance stayed inside the workspace; check the table "
                "height, the depth units and the workspace, or lower detector.min_object_share"
            )
            raise DetectionError(f"{self.component} found no object in {len(obs.frames)} frame(s): {why}")
        return label_instances(obs, seg.instances, vocabulary, self.labeller, self.cfg.min_label_score, self.cfg.unnamed_confidence)

    # ------------------------------------------------------------------ 3D
    def segment_masks(self, obs: Observation, per_frame: Sequence[Sequence[np.ndarray]]) -> Segmentation:
        """Class-agnostic instances from each frame's candidate masks (any source; SAM's in
        ``detect``): lifted, filtered, objects kept over parts, merged across views."""
        cfg = self.cfg
        t0 = time.perf_counter()
        self.last_counts = {"filtered": 0, "objects": 0}  # masks past the filters, past the parts rule
        lo, hi = np.asarray(obs.workspace.lower, float), np.asarray(obs.workspace.upper, float)
        P, VIEW, PIX = [], [], []
        for fi, frame in enumerate(obs.frames):
            depth = np.asarray(frame.depth)
            keep = ~depth_edge_mask(depth, cfg.edge_jump) if cfg.edge_jump > 0 else None
            pts, px = backproject(depth, frame.camera, keep)
            P.append(pts)
            VIEW.append(np.full(len(pts), fi, np.int32))
            PIX.append(px)
        P_all, V_all = np.concatenate(P), np.concatenate(VIEW)
        # inside the workspace's footprint and under its top; not cut at its floor: with a
        # camera's tilt a little off, the table's far side dips under a floor at the table's height
        inside = np.all((P_all[:, :2] >= lo[:2]) & (P_all[:, :2] <= hi[:2]), axis=1) & (P_all[:, 2] <= hi[2])
        if inside.sum() < 100:
            raise DetectionError(
                f"the views hold {int(inside.sum())} depth points inside the workspace {lo.round(3).tolist()}..{hi.round(3).tolist()}; "
                "check the depth units (metres), the cameras' T_world_cam and the workspace bounds"
            )
        eyes = [np.asarray(f.camera.T_world_cam, float)[:3, 3] for f in obs.frames]
        cams = [f.camera.name for f in obs.frames]
        # the support surface chosen as detector=geometric chooses it (fgs_core.geometry.support_plane)
        centre, normal, height_in, margin, *_ = self._plane._table(P_all[inside], float(obs.table_height), V_all[inside], eyes, cams)
        height = np.full(len(P_all), -np.inf)
        height[inside] = height_in
        t_table = time.perf_counter()

        items_pts, items_col, items_mask, frame_of = [], [], [], []
        start = 0
        for fi, frame in enumerate(obs.frames):
            H, W = np.asarray(frame.depth).shape
            n = len(P[fi])
            # per pixel: 1 object, 0 table, -2 outside the workspace, -1 no depth (or flying)
            state = np.full(H * W, -1, np.int8)
            h = height[start : start + n]
            state[PIX[fi]] = np.where(np.isfinite(h), (h > margin).astype(np.int8), -2)
            state = state.reshape(H, W)
            depth = np.asarray(frame.depth, dtype=np.float64)
            scale = (H * W) / _REFERENCE_PIXELS
            min_px = max(1, int(round(cfg.min_mask_px * scale)))
            cands = []
            for m in per_frame[fi]:
                m = np.asarray(m, dtype=bool)
                if m.shape != (H, W):
                    raise DetectionError(f"{self.component}: a mask of frame {fi} is {m.shape}, the frame's depth {(H, W)}")
                area = int(np.count_nonzero(m))
                if area < min_px or area > cfg.max_mask_share * H * W:
                    continue
                obj = int(np.count_nonzero(m & (state == 1)))
                with_depth = int(np.count_nonzero(m & ((state >= 0) | (state == -2))))
                if obj < cfg.min_object_points or obj < cfg.min_object_share * with_depth:
                    continue
                cands.append(m & (state != -2))
            self.last_counts["filtered"] += len(cands)
            kept = objects_not_parts(cands, depth, cfg.nest_share, cfg.separate_jump, cfg.separate_share, min_px, state,
                                     cfg.min_object_share, float(np.asarray(frame.camera.K)[0, 0]))
            pix_to_point = np.full(H * W, -1, np.int64)
            pix_to_point[PIX[fi]] = np.arange(n)
            rgb = np.asarray(frame.rgb).reshape(-1, 3)
            for _, m in kept:
                obj = int(np.count_nonzero(m & (state == 1)))
                # what the cuts left must pass the filters again (a table patch an object was cut from)
                if obj < cfg.min_object_points or obj < cfg.min_object_share * int(np.count_nonzero(m & (state >= 0))):
                    continue
                px = np.flatnonzero((m & (state >= 0)).reshape(-1))  # its floor too (a tray's bed, a bowl's)
                self.last_counts["objects"] += 1
                items_pts.append(P[fi][pix_to_point[px]])
                items_col.append(rgb[px].astype(np.float64) / 255.0)
                items_mask.append(m)
                frame_of.append(fi)
            start += n
        t_lift = time.perf_counter()

        ids = merge_views(items_pts, frame_of, len(obs.frames), cfg.overlap_radius, cfg.overlap_share, cfg.association_distance)
        flat = [i for f in ids for i in f]
        groups: dict[int, list[int]] = {}
        for item, gid in enumerate(flat):
            groups.setdefault(gid, []).append(item)
        built = []
        for members in groups.values():
            masks: list[np.ndarray | None] = [None] * len(obs.frames)
            for it in members:
                masks[frame_of[it]] = items_mask[it]
            pts = np.concatenate([items_pts[it] for it in members])
            cols = np.concatenate([items_col[it] for it in members])
            built.append((masks, pts, cols))
        # fixtures: what runs into the workspace's top (the arm), or into its sides and goes on
        # past them (its mount, a wall), as detector=geometric drops them
        bm = cfg.boundary_margin
        voxel = self._plane.cfg.voxel_size
        ring = P_all[beyond_sides(P_all, lo, hi, cfg.fixture_reach + 2.0 * voxel)]
        ring = ring[(ring - centre) @ normal > margin]
        at_top = [int(np.count_nonzero(b[1][:, 2] > hi[2] - bm)) >= cfg.fixture_points for b in built]
        sides = [b[1][np.any(b[1][:, :2] < lo[:2] + bm, axis=1) | np.any(b[1][:, :2] > hi[:2] - bm, axis=1)] for b in built]
        cut = [len(s_) >= cfg.fixture_points for s_ in sides]
        past = np.zeros(len(built), bool)
        past[np.flatnonzero(cut)] = reach_past_sides([s_ for s_, c in zip(sides, cut) if c], ring, lo, hi, voxel) >= cfg.fixture_reach
        built = [b for b, top, gone in zip(built, at_top, past) if not top and not gone]
        # deterministic order: by x, then y of the instance's centroid (as detector=geometric)
        built.sort(key=lambda b: (round(float(b[1][:, 0].mean()), 4), round(float(b[1][:, 1].mean()), 4)))
        instances = [ObjectInstance(id=k, masks=tuple(m), points=p, colors=c) for k, (m, p, c) in enumerate(built)]
        t_merge = time.perf_counter()
        return Segmentation(
            instances=instances,
            table_point=centre,
            table_normal=normal,
            timings_s={"table_s": t_table - t0, "lift_s": t_lift - t_table, "merge_s": t_merge - t_lift},
        )


def _box(mask: np.ndarray) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) pixel box of a non-empty mask (x1, y1 exclusive)."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    return int(cols[0]), int(rows[0]), int(cols[-1] + 1), int(rows[-1] + 1)
