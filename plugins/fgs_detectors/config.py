"""Configs of the detectors and labellers (dataclasses only; no heavy imports)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from fgs_core.options import finite, in_range, non_negative, positive


@dataclass
class DepthInstanceOptions:
    """What the weight-free ``geometric`` and SAM's ``sam_auto`` detectors share, declared once.

    Lengths in metres. ``edge_jump`` drops flying pixels (a relative depth jump). The table
    plane is fitted near ``obs.table_height`` and points more than ``table_margin`` above it
    (widened to 4 sigma of the table's noise, up to ``max_table_margin``) are objects. Fixtures
    (the arm, its mount, a wall) are the instances that reach within ``boundary_margin`` of the
    workspace's top, or of its sides when they go on at least ``fixture_reach`` past them
    (``fgs_core.geometry.workspace_edge``). Masks under ``min_mask_px`` pixels (at 320x240,
    scaled with the image) are left out. Names come from the configured labeller
    (``labeller=...``): the best label scoring at least ``min_label_score``; the rest are
    ``object_<k>`` with confidence ``unnamed_confidence``. ``seed`` seeds the random draws.
    """

    edge_jump: float = non_negative(0.04)
    table_margin: float = non_negative(0.006)
    max_table_margin: float = non_negative(0.015)
    boundary_margin: float = non_negative(0.01)
    fixture_reach: float = non_negative(0.1)
    min_mask_px: int = non_negative(20)
    min_label_score: float = in_range(0.3, 0.0, 1.0)
    unnamed_confidence: float = in_range(0.5, 0.0, 1.0)
    seed: int = non_negative(0)


@dataclass
class GeometricDetectorConfig(DepthInstanceOptions):
    """``detector=geometric``: class-agnostic instances from the fused RGB-D views, weight-free.

    Lengths in metres. The views are fused in the world frame and cropped to the workspace; the
    support surface is found in each view (``fgs_core.geometry.support_plane``: several RANSAC planes, the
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
    A piece of another colour that lies within the other's footprint and meets it without a
    crease is part of it (a sponge's top layer, a label on a box's side), unless it stands on
    it: it starts at the other's top and rises more than ``stack_height`` above it (a jar on a
    tin; 0 turns the test off).
    Pieces of about one colour (``fragment_color_threshold``) whose footprints come within
    ``fragment_gap`` of each other join (a tray's walls when its bed is unseen, a bowl's outside
    and inside seen apart from one camera). So objects that touch come apart by colour and
    crease, but objects of one colour closer than ``fragment_gap`` come out as one.

    ``height_split`` (on by default) then splits each instance where colour could not: along
    the steps of its height map seen from above (``fgs_detectors.footprint_split.height_parts``:
    neighbouring ``voxel_size`` cells whose tops differ by more than ``height_step``; parts need
    a disc of ``height_split_radius`` inside them; a container's floor, and what a hole in the
    depth cut off, stay with it): a block beside a taller mug of its colour, a block on a book,
    a can on a wider tin. With ``height_levels`` (on by default) a region whose tops fall into
    two levels at least three quarters of a step apart, with few cells between them, is cut
    between the levels first (a tin 1.5 cm taller than the book it stands against, joined to the
    book's top through its edge, where neighbouring cells differ by less than a step). With ``waist_ratio`` > 0 each part is also split at a waist of its
    footprint (``waist_parts``: two peaks of the distance to the footprint's border, each at
    least ``waist_radius`` inside it, joined by a saddle below ``waist_ratio`` of the lower
    peak; each part filling at least ``waist_solidity`` of its convex hull, so a basket's floor
    seen in patches stays one; only for parts at least ``waist_min_height`` tall, so a flat box
    cutter's handle and blade stay one): two mugs or cans of one height side by side. Both cut down through the column, so
    they part objects beside or on each other, not one in front of the other at one height.
    With ``stack_drop`` > 0 each part is also cut horizontally where it narrows by that much
    at one height (``stack_parts``: 1 cm slabs, at least ``stack_height`` of object below and
    above, the upper at least ``stack_radius`` wide): a jar on a tin a little wider.
    With ``strip_tol`` > 0, last, a strip of one instance that continues a neighbour's flat
    top within ``strip_tol`` of its height, and lies within ``strip_reach`` of it, goes to that
    neighbour (``coplanar_strip``: a book's red spine that colour gave to the red apple against
    the book).

    ``crease_split`` (off by default; the presets' results stay as they were) adds geometric
    cues beside colour, for touching, stacked and same-coloured objects (docs/perception.md):

    - **Concave creases.** Every voxel has a surface normal (the least-variance direction of
      its neighbours within two voxels, turned towards the cameras). A voxel lies in a concave
      crease (two surfaces meeting, each turning towards the other) when its neighbours' mean
      rises more than ``crease_depth`` metres above it along that normal (averaged over the
      voxel and its 26-neighbours, so depth noise is not read as a crease); on a plane or a
      smooth bowl's inside it is about zero, on a convex edge negative. The crease band is
      grown by ``crease_grow`` voxels (no diagonal step or corner leaks across it). Its voxels,
      and links between voxels whose normals' dot product is below ``bend_cos`` (a sharp
      bend), join no one at first; they go to the nearest piece afterwards.
    - **Crease junctions.** Pieces of close colour merge (and same-coloured fragments join)
      only when less than ``crease_share`` of the voxel pairs along their junction touch the
      crease band; pieces of different colours part there too when the smaller one's lowest
      point is above ``floor_height`` (it stands on the other: a can on a tin). Never parted:
      a smaller piece that is a floor (its top within ``floor_height`` metres of the table),
      smaller than ``crease_min_voxels`` (a sliver of a tray's wall), lying within the other's
      footprint and below its top (a bowl's or a cup's inside), or meeting the other along a
      convex edge too (at least ``convex_share`` of the junction's pairs: a box's walls).
    - **Depth steps.** Pieces of close colour that neighbour in the images (4-neighbour pixel
      pairs, at least 10) mostly across a depth jump of more than ``depth_step`` metres are one
      in front of the other and stay apart (not when one lies within the other's footprint and
      below its top: a bowl's inside behind its front rim).
    - **Nothing lost.** Object voxels that no coloured piece reached (a low-contrast or
      noisy-coloured object whose voxels all mix colours) form pieces of their own by geometry
      (at least ``min_object_voxels``).

    Instances smaller than ``min_object_voxels`` are dropped, and so are fixtures (the arm, its
    mount, a wall): instances with at least ``fixture_voxels`` voxels within ``boundary_margin``
    of the workspace's top, or of its sides when they go on at least ``fixture_reach`` past them
    (``fgs_core.geometry.workspace_edge``; an object at the table's edge, where the workspace
    ends too, stays). Each instance is
    projected into every view as a mask; pixels without depth next to it are filled
    (``fill_px``, scaled with the image size); masks under ``min_mask_px`` pixels (at 320x240,
    scaled too) are left out. ``edge_jump`` drops flying pixels (relative depth jump).

    Names come from the configured labeller (``labeller=...``): the best label scoring at least
    ``min_label_score``; the rest are ``object_<k>`` with confidence ``unnamed_confidence``.
    """

    _target_: str = "fgs_detectors.geometric.GeometricDetector"
    voxel_size: float = positive(0.004)
    color_threshold: float = non_negative(0.15)
    mixed_threshold: float = non_negative(0.12)
    merge_threshold: float = non_negative(0.12)
    concave_min: float = non_negative(0.15)
    concave_share: float = in_range(0.5, 0.0, 1.0)
    fragment_gap: float = non_negative(0.025)
    fragment_color_threshold: float = non_negative(0.15)
    table_color_distance: float = non_negative(0.15)
    crease_split: bool = False
    crease_depth: float = non_negative(0.0012)
    crease_grow: int = non_negative(2)
    bend_cos: float = in_range(0.5, -1.0, 1.0)
    convex_share: float = in_range(0.1, 0.0, 1.0)
    crease_share: float = in_range(0.5, 0.0, 1.0)
    crease_min_voxels: int = positive(150)
    depth_step: float = positive(0.012)
    floor_height: float = finite(0.015)
    min_object_voxels: int = positive(25)
    fixture_voxels: int = positive(5)
    stack_height: float = non_negative(0.025)
    height_split: bool = True
    height_step: float = positive(0.015)
    height_split_radius: float = positive(0.012)
    height_levels: bool = True
    waist_radius: float = positive(0.015)
    waist_ratio: float = in_range(0.7, 0.0, 1.0)
    waist_min_height: float = non_negative(0.03)
    waist_solidity: float = in_range(0.8, 0.0, 1.0)
    stack_drop: float = non_negative(0.006)
    stack_radius: float = positive(0.02)
    strip_tol: float = non_negative(0.005)
    strip_reach: float = non_negative(0.025)
    fill_px: int = non_negative(2)
    table_edge_margin: float = non_negative(0.02)
    table_prior_snap: float = non_negative(0.015)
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
    min_pixels: int = non_negative(50)
    crop_margin: float = non_negative(0.1)
    device: str = "cpu"
    local_files_only: bool = True
    max_views: int = positive(4)
    min_score: float = in_range(0.01, 0.0, 1.0)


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
    box_threshold: float = in_range(0.2, None, 1.0)  # a score; below 0 keeps every box
    mask_threshold: float = finite(0.0)
    device: str = "cpu"
    local_files_only: bool = True
    prompt: str = "a photo of a {}"
    association_distance: float = non_negative(0.06)
    nms_iou: float = in_range(0.5, 0.0, 1.0)
    max_detections: int = positive(20)
    min_mask_px: int = non_negative(10)


@dataclass
class GroundingDinoSamConfig(Owlv2SamConfig):
    """``detector=grounding_dino_sam``: like ``owlv2_sam`` with Grounding DINO
    (``detector_path``) proposing the boxes for the whole vocabulary at once, as the text
    "apple. bowl. sponge." (each word through ``prompt``, lower-cased); a box's label is the
    word whose tokens score best. SAM, thresholds and 3D association as in ``owlv2_sam`` (the
    same fields; only the defaults below differ)."""

    _target_: str = "fgs_detectors.prompted.GroundingDinoSamDetector"
    box_threshold: float = in_range(0.3, None, 1.0)  # a score; below 0 keeps every box
    prompt: str = "{}"


@dataclass
class SamAutoConfig(DepthInstanceOptions):
    """``detector=sam_auto``: SAM's automatic masks in every frame, lifted to 3D and merged
    across views into class-agnostic instances, named by the labeller like ``geometric``'s.

    **Masks.** SAM (``model_path``) is prompted with a ``points_per_side`` x ``points_per_side``
    grid of single points over the image (``points_per_batch`` prompts per decoder call), three
    masks per point (whole, part, sub-part). A mask is kept when SAM's predicted IoU exceeds
    ``pred_iou_thresh`` and its stability score (the IoU of the mask thresholded at
    ``mask_threshold`` -/+ ``stability_offset`` logits, on SAM's low-resolution output)
    exceeds ``stability_score_thresh``;
    masks whose boxes overlap a better one by an IoU above ``box_nms_iou`` are suppressed.

    **Filters** (each frame; lengths in metres). Every pixel with depth is back-projected to the
    world (flying pixels at relative depth jumps above ``edge_jump`` left out) and measured
    against the table plane, fitted near ``obs.table_height`` as ``detector=geometric`` does
    (``table_margin``, widened to 4 sigma of the table's noise up to ``max_table_margin``). A
    mask's object pixels are those above the plane by the margin and inside the workspace; its
    pixels outside the workspace are cut from it (those on the table, a bowl's floor, and
    those without depth stay, and its pixels with depth are the instance's points). Dropped:
    masks under ``min_mask_px`` pixels (at 320x240, scaled with the image), masks covering more
    than ``max_mask_share`` of the image (the table, the floor, a wall), masks of which less
    than ``min_object_share`` of the pixels with depth are object pixels (mostly table or
    background: a patch of table has almost none above the margin, a flat tray about a fifth) and masks with fewer than ``min_object_points`` object pixels.

    **Objects, not parts** (each frame). A mask B lies in a larger mask A when at least
    ``nest_share`` of B's pixels are in A. B is a separate object (an apple in a bowl, a can on
    a tin) when the depth steps by more than ``separate_jump`` across at least
    ``separate_share`` of the border between B and the rest of A, when B touches the rest of
    A nowhere, or when the rest of A is background (under ``min_object_share`` object pixels:
    a patch of table around an object); it is then cut out of A. Otherwise B is a part of A (a label on a box, a
    duplicate of A) and dropped. A mask left too small by the cuts is dropped (a mask of two
    objects), and so is one that no longer passes the filters above (a patch of table an
    object was cut from). Pixels that two remaining masks share go to neither.

    **Across views.** Masks of different frames join into one instance when at least
    ``overlap_share`` of the smaller one's points lie over the other's footprint (within
    ``overlap_radius`` in x, y of one of its points) and within its heights (widened by
    ``overlap_radius``; two views of one object see different sides of it over one footprint,
    a can stacked on a tin stands above the tin's heights), or when their points' centroids are within ``association_distance``; best pairs
    first (the most mutual overlap: one object's two views join before an object and the tray
    it lies in), never two masks of one frame in one instance. Instances with at least
    ``fixture_points`` points within ``boundary_margin`` of the workspace's top, or of its sides
    when they go on at least ``fixture_reach`` past them, are dropped (the arm, its mount, a
    wall), as ``geometric`` drops them.

    Names come from the labeller (``labeller=...``): the best label scoring at least
    ``min_label_score``; the rest are ``object_<k>`` with confidence ``unnamed_confidence``.
    ``model_path``: a local directory with a SamModel and its processor saved by transformers
    (``pip install 'forecast-gs[vision]'``); ``local_files_only=false`` allows a hub id.
    """

    _target_: str = "fgs_detectors.sam_auto.SamAutoDetector"
    model_path: Optional[str] = None
    device: str = "cpu"
    local_files_only: bool = True
    points_per_side: int = positive(32)
    points_per_batch: int = positive(64)
    pred_iou_thresh: float = in_range(0.88, None, 1.0)  # a predicted IoU; below 0 keeps every mask
    stability_score_thresh: float = in_range(0.95, None, 1.0)  # an IoU; below 0 keeps every mask
    stability_offset: float = non_negative(1.0)
    mask_threshold: float = finite(0.0)
    box_nms_iou: float = in_range(0.7, 0.0, 1.0)
    max_mask_share: float = in_range(0.3, 0.0, 1.0)
    min_object_share: float = in_range(0.1, 0.0, 1.0)
    min_object_points: int = non_negative(20)
    nest_share: float = in_range(0.8, 0.0, 1.0)
    separate_jump: float = non_negative(0.015)
    separate_share: float = in_range(0.5, 0.0, 1.0)
    overlap_radius: float = non_negative(0.02)
    overlap_share: float = in_range(0.3, 0.0, 1.0)
    association_distance: float = non_negative(0.03)
    fixture_points: int = non_negative(5)
