"""Text-prompted detectors: ``detector=owlv2_sam`` and ``detector=grounding_dino_sam``.

In every frame a box proposer (OWLv2 or Grounding DINO, from transformers) finds boxes for the
vocabulary's words; per label, overlapping boxes are suppressed (IoU above ``nms_iou``) and at
most ``max_detections`` of the best are kept. SAM turns each box into a mask. The detections
are then associated across views in 3D: each mask's depth pixels are back-projected into the
world and two detections of different frames with the same label whose centroids are within
``association_distance`` metres get the same ``instance_id`` (greedy, closest pairs first; a
group never holds two detections of one frame).

torch and transformers are imported on first use only; models are loaded once per process from
local directories saved by transformers (``save_pretrained``, with their processors).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence

import numpy as np

from fgs_core.config import component_options
from fgs_core.errors import ConfigError, DetectionError
from fgs_core.geometry.points import backproject
from fgs_core.models import load_cached, require_vision, resolve_model_dir
from fgs_core.types import Detection, Observation
from fgs_core.validation import validate_observation

from .config import GroundingDinoSamConfig, Owlv2SamConfig

__all__ = ["Owlv2SamDetector", "GroundingDinoSamDetector", "associate", "box_nms", "group_across_views", "load_model_pair"]



# --------------------------------------------------------------------------- helpers
def load_model_pair(model_cls_name: str, path: str, device: str, local_files_only: bool, component: str):
    """(model, processor) from ``path``, once per process."""
    require_vision(component)

    def load():
        import transformers
        from transformers import AutoProcessor

        try:
            model = getattr(transformers, model_cls_name).from_pretrained(path, local_files_only=local_files_only).to(device).eval()
            proc = AutoProcessor.from_pretrained(path, local_files_only=local_files_only)
        except (OSError, ValueError) as e:
            raise DetectionError(f"{component} could not load {model_cls_name} and its processor from {path!r}: {e}") from e
        return model, proc

    return load_cached((model_cls_name, path, device), load)


def box_nms(boxes: np.ndarray, scores: np.ndarray, iou: float) -> np.ndarray:
    """Indices of the boxes (N,4 x0,y0,x1,y1) kept by greedy non-maximum suppression, best first."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    order = np.argsort(-np.asarray(scores, dtype=np.float64), kind="stable")
    area = np.clip(boxes[:, 2] - boxes[:, 0], 0, None) * np.clip(boxes[:, 3] - boxes[:, 1], 0, None)
    keep: list[int] = []
    for i in order:
        ok = True
        for j in keep:
            w = min(boxes[i, 2], boxes[j, 2]) - max(boxes[i, 0], boxes[j, 0])
            h = min(boxes[i, 3], boxes[j, 3]) - max(boxes[i, 1], boxes[j, 1])
            inter = max(w, 0.0) * max(h, 0.0)
            union = area[i] + area[j] - inter
            if union > 0 and inter / union > iou:
                ok = False
                break
        if ok:
            keep.append(int(i))
    return np.asarray(keep, dtype=np.int64)


def associate(obs: Observation, detections: Sequence[Sequence[Detection]], distance: float) -> list[list[int]]:
    """Instance ids (>= 0) for ``detections[frame][k]``, associating detections across views.

    Each mask's valid depth pixels are back-projected into the world frame; detections of
    different frames with the same label whose 3D centroids are within ``distance`` metres are
    joined, closest pairs first, unless that would put two detections of one frame in the same
    group. A detection without depth is its own instance. Ids are numbered by first appearance
    (frame order, then detection order).
    """
    items: list[tuple[int, int]] = []
    cents: list[np.ndarray | None] = []
    labels: list[str] = []
    for fi, dets in enumerate(detections):
        frame = obs.frames[fi]
        for k, d in enumerate(dets):
            pts, _ = backproject(frame.depth, frame.camera, np.asarray(d.mask, dtype=bool))
            items.append((fi, k))
            cents.append(pts.mean(axis=0) if len(pts) else None)
            labels.append(d.label)
    n = len(items)
    pairs = []
    for a in range(n):
        if cents[a] is None:
            continue
        for b in range(a + 1, n):
            if cents[b] is None or items[a][0] == items[b][0] or labels[a] != labels[b]:
                continue
            dist = float(np.linalg.norm(cents[a] - cents[b]))
            if dist <= distance:
                pairs.append((dist, a, b))
    return group_across_views([fi for fi, _ in items], pairs, [len(d) for d in detections])


def group_across_views(frame_of: Sequence[int], pairs: Sequence[tuple], counts: Sequence[int]) -> list[list[int]]:
    """Instance ids for items seen in frames ``frame_of[i]`` (items ordered by frame, then by
    their index in it; ``counts[f]`` items in frame f), joining the ``pairs`` (sort key, a, b)
    in key order (best first) unless that would put two items of one frame in one group. Ids
    are numbered by first appearance; returns ``ids[frame][k]``. ``associate`` and
    ``detector=sam_auto`` share it."""
    n = len(frame_of)
    parent = list(range(n))
    frames_of = [{frame_of[i]} for i in range(n)]

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for pair in sorted(pairs, key=lambda p: p[0]):
        a, b = pair[1], pair[2]
        ra, rb = find(a), find(b)
        if ra == rb or frames_of[ra] & frames_of[rb]:
            continue
        if rb < ra:
            ra, rb = rb, ra
        parent[rb] = ra
        frames_of[ra] |= frames_of[rb]
    ids: dict[int, int] = {}
    out: list[list[int]] = [[] for _ in counts]
    for i, fi in enumerate(frame_of):
        r = find(i)
        if r not in ids:
            ids[r] = len(ids)
        out[fi].append(ids[r])
    return out


# --------------------------------------------------------------------------- detectors
class _BoxSamDetector:
    """Shared part of the prompted detectors: SAM masks from boxes, 3D association. A subclass
    implements ``_propose(rgb, vocab) -> (boxes (N,4) pixels x0,y0,x1,y1, scores (N,), label
    indices (N,))``."""

    component = "detector"
    detector_class = ""
    config_class: type = Owlv2SamConfig

    def __init__(self, labeller: Any = None, **options: Any) -> None:
        """``options``: the fields of ``config_class``, declared there once."""
        opt = self.options = component_options(self.config_class, options, self.component)
        if "{}" not in opt.prompt:
            raise ConfigError(f"detector.prompt must contain '{{}}' for the label, got {opt.prompt!r}")
        if not opt.association_distance > 0:
            raise ConfigError(f"detector.association_distance must be > 0 (metres), got {opt.association_distance}")
        if opt.max_detections < 1:
            raise ConfigError(f"detector.max_detections must be >= 1, got {opt.max_detections}")
        self.labeller = labeller  # accepted for the pipeline's sake; the box proposer names the instances
        self.detector_path = resolve_model_dir(opt.detector_path, self.component, "detector.detector_path", self.options.local_files_only)
        self.sam_path = resolve_model_dir(opt.sam_path, self.component, "detector.sam_path", self.options.local_files_only)

    # ------------------------------------------------------------------ models
    def _box_model(self):
        return load_model_pair(self.detector_class, self.detector_path, self.options.device, self.options.local_files_only, self.component)

    def _sam(self):
        return load_model_pair("SamModel", self.sam_path, self.options.device, self.options.local_files_only, self.component)

    def _propose(self, rgb: np.ndarray, vocab: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def sam_masks(self, rgb: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """(N,H,W) bool SAM masks of the (N,4) pixel boxes in an (H,W,3) uint8 image."""
        import torch

        H, W = rgb.shape[:2]
        if len(boxes) == 0:
            return np.zeros((0, H, W), dtype=bool)
        model, proc = self._sam()
        inp = proc(images=[rgb], input_boxes=[[[float(v) for v in b] for b in boxes]], return_tensors="pt")
        with torch.inference_mode():
            out = model(
                pixel_values=inp["pixel_values"].to(self.options.device),
                input_boxes=inp["input_boxes"].to(self.options.device),
                multimask_output=False,
            )
        ip = getattr(proc, "image_processor", proc)
        masks = ip.post_process_masks(
            out.pred_masks.cpu(), inp["original_sizes"], inp["reshaped_input_sizes"], mask_threshold=self.options.mask_threshold
        )[0]  # (N, 1, H, W)
        return np.asarray(masks[:, 0].numpy(), dtype=bool)

    # ------------------------------------------------------------------ detector contract
    def detect(self, obs: Observation, vocabulary: Sequence[str]) -> Observation:
        vocab = [str(v).strip() for v in dict.fromkeys(vocabulary) if str(v).strip()]
        if not vocab:
            raise DetectionError(f"{self.component} needs a vocabulary to prompt with and was given none")
        validate_observation(obs)
        per_frame: list[list[Detection]] = []
        for frame in obs.frames:
            rgb = np.ascontiguousarray(np.asarray(frame.rgb, dtype=np.uint8))
            H, W = rgb.shape[:2]
            boxes, scores, labs = self._propose(rgb, vocab)
            boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
            scores = np.clip(np.asarray(scores, dtype=np.float64).reshape(-1), 0.0, 1.0)
            labs = np.asarray(labs, dtype=np.int64).reshape(-1)
            boxes[:, [0, 2]] = np.clip(boxes[:, [0, 2]], 0, W)
            boxes[:, [1, 3]] = np.clip(boxes[:, [1, 3]], 0, H)
            ok = (boxes[:, 2] - boxes[:, 0] >= 1) & (boxes[:, 3] - boxes[:, 1] >= 1) & (labs >= 0) & (labs < len(vocab))
            boxes, scores, labs = boxes[ok], scores[ok], labs[ok]
            keep: list[int] = []
            for li in np.unique(labs):
                idx = np.flatnonzero(labs == li)
                keep.extend(idx[box_nms(boxes[idx], scores[idx], self.options.nms_iou)].tolist())
            keep = sorted(keep, key=lambda i: (-scores[i], i))[: self.options.max_detections]
            boxes, scores, labs = boxes[keep], scores[keep], labs[keep]
            masks = self.sam_masks(rgb, boxes)
            dets = [
                Detection(mask=m, label=vocab[int(li)], confidence=float(s))
                for m, s, li in zip(masks, scores, labs)
                if int(np.count_nonzero(m)) >= self.options.min_mask_px
            ]
            per_frame.append(dets)
        if not any(per_frame):
            raise DetectionError(
                f"{self.component} found no {', '.join(repr(v) for v in vocab)} in {len(obs.frames)} frame(s) "
                f"(searched those words with box_threshold={self.options.box_threshold}); lower detector.box_threshold "
                "or check the vocabulary"
            )
        ids = associate(obs, per_frame, self.options.association_distance)
        frames = []
        for frame, dets, fids in zip(obs.frames, per_frame, ids):
            frames.append(dataclasses.replace(frame, detections=tuple(dataclasses.replace(d, instance_id=i) for d, i in zip(dets, fids))))
        return dataclasses.replace(obs, frames=tuple(frames))


class Owlv2SamDetector(_BoxSamDetector):
    """``detector=owlv2_sam``: OWLv2 boxes for the prompted vocabulary, SAM masks, 3D
    association (options: ``fgs_detectors.config.Owlv2SamConfig``)."""

    component = "detector=owlv2_sam"
    detector_class = "Owlv2ForObjectDetection"

    def _propose(self, rgb, vocab):
        import torch

        model, proc = self._box_model()
        H, W = rgb.shape[:2]
        texts = [self.options.prompt.format(v) for v in vocab]
        inp = proc(text=[texts], images=[rgb], return_tensors="pt", truncation=True)
        inp = {k: v.to(self.options.device) for k, v in inp.items()}
        with torch.inference_mode():
            out = model(**inp)
        # OWLv2 pads the image to a square: the processor scales boxes by the longer side
        res = proc.image_processor.post_process_object_detection(outputs=out, threshold=self.options.box_threshold, target_sizes=[(H, W)])[0]
        return res["boxes"].cpu().numpy(), res["scores"].cpu().numpy(), res["labels"].cpu().numpy()


class GroundingDinoSamDetector(_BoxSamDetector):
    """``detector=grounding_dino_sam``: Grounding DINO boxes for the vocabulary as one text
    ("apple. bowl. sponge."), SAM masks, 3D association (options:
    ``fgs_detectors.config.GroundingDinoSamConfig``). A box's score for a word is the best
    sigmoid over the word's tokens; its label is the word scoring best."""

    component = "detector=grounding_dino_sam"
    detector_class = "GroundingDinoForObjectDetection"
    config_class = GroundingDinoSamConfig

    def _text(self, vocab: list[str]) -> tuple[str, list[tuple[int, int]]]:
        parts, spans, pos = [], [], 0
        for v in vocab:
            word = self.options.prompt.format(v).lower()
            spans.append((pos, pos + len(word)))
            parts.append(word + ".")
            pos += len(word) + 2  # the word, ".", " "
        return " ".join(parts), spans

    def _propose(self, rgb, vocab):
        import torch

        model, proc = self._box_model()
        H, W = rgb.shape[:2]
        text, spans = self._text(vocab)
        enc = proc.tokenizer(text, return_offsets_mapping=True)
        offsets = enc["offset_mapping"]
        token_sets = []
        for a, b in spans:
            toks = [i for i, (s, e) in enumerate(offsets) if e > s and s < b and e > a]
            token_sets.append(toks)
        inp = proc(images=[rgb], text=text, return_tensors="pt")
        inp = {k: v.to(self.options.device) for k, v in inp.items()}
        with torch.inference_mode():
            out = model(**inp)
        prob = torch.sigmoid(out.logits[0].float()).cpu().numpy()  # (Q, max_text_len)
        T = prob.shape[1]
        word = np.zeros((prob.shape[0], len(vocab)), dtype=np.float64)
        for wi, toks in enumerate(token_sets):
            toks = [t for t in toks if t < T]
            if toks:
                word[:, wi] = prob[:, toks].max(axis=1)
        labs = word.argmax(axis=1)
        scores = word[np.arange(len(word)), labs]
        cx, cy, bw, bh = out.pred_boxes[0].float().cpu().numpy().T
        boxes = np.stack([(cx - bw / 2) * W, (cy - bh / 2) * H, (cx + bw / 2) * W, (cy + bh / 2) * H], axis=1)
        keep = scores > self.options.box_threshold
        return boxes[keep], scores[keep], labs[keep]
