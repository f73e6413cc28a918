"""Config of the point-cloud representation (dataclasses only; no heavy imports)."""

from __future__ import annotations

from dataclasses import dataclass

from fgs_core.options import in_range, non_negative, positive


@dataclass
class PointCloudConfig:
    """``representation=pointcloud``: fused RGB-D points, segmented into objects.

    Lengths in metres. See ``fgs_pointcloud.builder.PointCloudRepresentation`` for each field.
    """

    _target_: str = "fgs_pointcloud.builder.PointCloudRepresentation"
    voxel_size: float = positive(0.004)          # spacing of the fused points
    table_margin: float = non_negative(0.006)        # least height above the table that counts as an object
    max_table_margin: float = non_negative(0.015)    # the margin grows to 4 sigma of the table's depth noise, up to this
    refine_table: bool = True          # re-estimate the table height from the data near obs.table_height
    edge_jump: float = non_negative(0.04)            # relative depth jump marking flying pixels (0: keep them)
    min_neighbors: int = non_negative(2)             # voxels with fewer occupied neighbours are noise
    min_object_voxels: int = positive(30)        # smaller clusters are dropped
    split_min_fraction: float = in_range(0.02, 0.0, 1.0)   # share of the votes, or of the voxels it wins, a second label needs to split a cluster (it also needs two views)
    footprint_share: float = in_range(0.6, 0.0, 1.0)       # a same-label cluster with this share of its voxels within another's footprint, not above its top, joins it (0: never)
    merge_min_share: float = in_range(0.5, 0.0, 1.0)       # share of a cluster's points in a view that one 2D detection must cover to merge it with others of that detection
    feature_temperature: float = positive(0.05)  # softmax temperature from feature similarity to votes
    min_feature_score: float = in_range(0.0, 0.0, 1.0)     # pixels whose best similarity is lower do not vote
    keep_unlabelled: bool = True       # keep clusters no detection saw (labelled object_<k>, each its own)
    min_label_share: float = in_range(0.1, 0.0, 1.0)  # a cluster is named only when at least this share of its points carry a label (the views' mean); else unlabelled: a fringe of flying pixels at a mask's edge
    min_view_points: int = non_negative(15)          # points a view must see of a cluster to vote on its label
    hull_max_depth_share: float = in_range(0.5, 0.0, 1.0)  # a label whose masks have depth on fewer of their pixels than this (a clear bottle, a black bag) is filled in by the visual hull of its masks (0: never)
    hull_min_pixels: int = non_negative(200)  # ... when its masks hold at least this many pixels in all
    estimate_supports: bool = True     # container floors and flat tops
    container_min_wall: float = non_negative(0.012)  # least rim height above the floor for a container
    text_encoder: str = "minilm"       # for scene.query: minilm or hash
