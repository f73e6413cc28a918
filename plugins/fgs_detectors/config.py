"""Configs of the detectors and labellers (dataclasses only; no heavy imports)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional


@dataclass
class GeometricDetectorConfig:
    """``detector=geometric``: class-agnostic instances from the fused RGB-D views, weight-free.

    Lengths in metres. The views are fused in the world frame and cropped to the workspace; the
    support surface is found in each view (``fgs_core.support_plane``: several RANSAC planes, the
    horizontal one that holds clusters of points standing on it chosen, ``obs.table_height`` only
    a weak prior; ``support`` overrides fields of ``SupportPlaneOptions``, e.g. its
    ``max_tilt_deg``); within ``table_prior_snap`` of ``obs.table_height`` the plane is taken at
    that height. Points whose footprint lies more than ``table_edge_margin`` outside the table's
    extent (the convex hull of the chosen plane's inliers) are dropped: beyond the table's edge,
    not objects. The table plane is then refitted per view near it and points more than
    ``table_margin`` above it (widened to 4 sigma of the table's noise, up to
    ``max_table_margin``) are objects. They are voxelised (``voxel_size``) and split into
    instances along colour edges: neighbouring voxels join when their colours (shading-invariant
    chromaticity plus a little brightness) differ by less than ``color_threshold`` and neither
    voxel mixes two colours (spread above ``mixed_threshold``, a voxel on a boundary between
    touching objects); mixed and small pieces then go to the neighbouring instance of the
    nearest colour. Neighbouring pieces merge when their mean colours differ by less than
    ``merge_threshold``, or when they meet without a concave crease (one object of two colours:
    a printed box, a two-tone sponge); touching objects meet in a crease, where each surface
    turns towards the other: at least ``concave_share`` of the voxel pairs along the junction
    bend inwards (the normals' difference along the pair's direction below ``-concave_min``).
    Pieces of about one colour (``fragment_color_threshold``) whose footprints come within
    ``fragment_gap`` of each other join (a tray's walls when its bed is unseen, a bowl's outside
    and inside seen apart from one camera). So objects that touch come apart by colour and
    crease, but objects of one colour closer than ``fragment_gap`` come out as one.

    Instances smaller than ``min_object_voxels``, and those with at least ``fixture_voxels`` voxels within ``boundary_margin`` of the workspace's sides or top
    (a robot mount, a wall, the arm: they continue outside it) are dropped. Each instance is
    projected into every view as a mask; pixels without depth next to it are filled
    (``fill_px``, scaled with the image size); masks under ``min_mask_px`` pixels (at 320x240,
    scaled too) are left out. ``edge_jump`` drops flying pixels (relative depth jump).

    Names come from the configured labeller (``labeller=...``): the best label scoring at least
    ``min_label_score``; the rest are ``object_<k>`` with confidence ``unnamed_confidence``.
    """

    _target_: str = "fgs_detectors.geometric.GeometricDetector"
    voxel_size: float = 0.004
    table_margin: float = 0.006
    max_table_margin: float = 0.015
    edge_jump: float = 0.04
    color_threshold: float = 0.15
    mixed_threshold: float = 0.12
    merge_threshold: float = 0.12
    concave_min: float = 0.15
    concave_share: float = 0.5
    fragment_gap: float = 0.025
    fragment_color_threshold: float = 0.15
    table_color_distance: float = 0.15
    min_object_voxels: int = 25
    boundary_margin: float = 0.01
    fixture_voxels: int = 5
    fill_px: int = 2
    min_mask_px: int = 20
    min_label_score: float = 0.3
    unnamed_confidence: float = 0.5
    seed: int = 0
    table_edge_margin: float = 0.02
    table_prior_snap: float = 0.015
    support: Optional[dict] = None


@dataclass
class ClipLabellerConfig:
    """``labeller=clip``: names class-agnostic instances by zero-shot CLIP classification.

    For each instance, the ``max_views`` views where its mask is largest (at least
    ``min_pixels`` pixels) are cropped to the mask's bounding box (widened by ``crop_margin`` of
    its size, pixels outside the mask greyed) and embedded by CLIP's image tower; the embeddings
    are averaged and a softmax over the vocabulary's text embeddings (``prompt`` with ``{}`` for
    the label) gives the scores (those under ``min_score`` dropped, the best always kept).

    ``model_path``: a local directory with a CLIP model and tokenizer saved by transformers
    (needs ``pip install 'forecast-gs[vision]'``); with ``local_files_only=false`` it may be a
    hub id that transformers downloads.
    """

    _target_: str = "fgs_detectors.clip_labeller.ClipLabeller"
    model_path: Optional[str] = None
    prompt: str = "a photo of a {}."
    min_pixels: int = 50
    crop_margin: float = 0.1
    device: str = "cpu"
    local_files_only: bool = True
    max_views: int = 4
    min_score: float = 0.01


@dataclass
class Owlv2SamConfig:
    """``detector=owlv2_sam``: text-prompted OWLv2 boxes, SAM masks, instances associated in 3D.

    In every frame OWLv2 (``detector_path``) scores boxes for each vocabulary word (``prompt``
    with ``{}`` for it); boxes above ``box_threshold`` are kept (per label, overlapping ones,
    IoU above ``nms_iou``, suppressed; at most ``max_detections`` per frame) and SAM
    (``sam_path``) turns each into a mask (logits above ``mask_threshold``; masks under
    ``min_mask_px`` pixels dropped). Detections of different frames with the same label whose
    back-projected 3D centroids are within ``association_distance`` metres share an
    ``instance_id``. Both paths are local directories with a model and its processor saved by
    transformers (``pip install 'forecast-gs[vision]'``); ``local_files_only=false`` allows hub
    ids that transformers downloads.
    """

    _target_: str = "fgs_detectors.prompted.Owlv2SamDetector"
    detector_path: Optional[str] = None
    sam_path: Optional[str] = None
    box_threshold: float = 0.2
    mask_threshold: float = 0.0
    device: str = "cpu"
    local_files_only: bool = True
    prompt: str = "a photo of a {}"
    association_distance: float = 0.06
    nms_iou: float = 0.5
    max_detections: int = 20
    min_mask_px: int = 10


@dataclass
class GroundingDinoSamConfig(Owlv2SamConfig):
    """``detector=grounding_dino_sam``: like ``owlv2_sam`` with Grounding DINO
    (``detector_path``) proposing the boxes for the whole vocabulary at once, as the text
    "apple. bowl. sponge." (each word through ``prompt``, lower-cased); a box's label is the
    word whose tokens score best. SAM, thresholds and 3D association as in ``owlv2_sam`` (the
    same fields; only the defaults below differ)."""

    _target_: str = "fgs_detectors.prompted.GroundingDinoSamDetector"
    box_threshold: float = 0.3
    prompt: str = "{}"
